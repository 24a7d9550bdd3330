"""Numba compilation flags for every kernel of :mod:`simulate` (one place).

``cache=True`` keeps the compiled machine code next to the sources, so only
the first import on a machine pays the compile time. ``fastmath`` stays off:
the digitisation of a pellet must give the same voxels on every run.
``nogil`` lets the threads of one bed's sweep (:mod:`simulate._sweep`, on
Python threads) run the kernels at the same time.
"""

from __future__ import annotations

__all__ = ["JIT_FLAGS"]

JIT_FLAGS: dict[str, bool] = {"cache": True, "nogil": True, "fastmath": False}
"""Keyword arguments for ``numba.njit`` used by every kernel."""
