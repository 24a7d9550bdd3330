"""Numba compilation flags for every kernel of :mod:`simulate` (one place).

``cache=True`` keeps the compiled machine code next to the sources, so only
the first import on a machine pays the compile time. ``fastmath`` stays off:
the digitisation of a pellet must give the same voxels on every run.
"""

from __future__ import annotations

import os

# Threads that wait at the end of a parallel phase sleep instead of spinning:
# the sweep runs tens of thousands of short phases, and on a machine whose
# cores are busy with other work a spinning thread takes the core from the
# thread it waits for (a 2-thread TA1 bed on a loaded 2-core machine took 10x
# the CPU time spinning). Read by the OpenMP runtime when numba first starts
# its threads; a value set by the user wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__all__ = ["JIT_FLAGS", "PARALLEL_FLAGS"]

JIT_FLAGS: dict[str, bool] = {"cache": True, "nogil": True, "fastmath": False}
"""Keyword arguments for ``numba.njit`` used by every kernel."""

PARALLEL_FLAGS: dict[str, bool] = {**JIT_FLAGS, "parallel": True}
"""The same, for the one kernel that runs ``prange`` loops (the sweep's colour
phases, :func:`simulate._kernels.run_sweeps`); the thread count is
``numba.set_num_threads``, set by :func:`simulate.pack`."""
