"""Tapping of the packing engine: the lift of one tap (numba, private).

The experiment poured "a handful at a time, followed by gentle tapping".
One tap here is a short upward jolt of the column followed by resettling:

1. **Lift** (:func:`tap_lift`). The column's deceleration at the top of the
   jolt throws the pellets that merely rest on their supports upward; each
   rises straight up by its lift, ``amplitude * exp(-depth / decay)``
   (depth of its top below the mean surface: the jolt is absorbed by the
   pellets above, so its effect decays with depth), stopping at its first
   contact. Pellets are lifted from the top down, so an upper pellet makes
   room for the one beneath. With friction, a **wedged** pellet (held by
   steep contacts on opposite sides: the self-locking wedge of
   :mod:`simulate._friction`) is carried by its contacts and is not lifted.
2. **Resettle** (the pack driver): the active pellets come to rest with no
   upward moves (the rest stage of the settling rule, with friction), so
   the lifted pellets fall back, finding lower places where the bed is
   unconstrained, while wedged ones stay where they are.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import _kernels as K
from ._friction import FREE, WEDGED, support_state
from ._jit import JIT_FLAGS

__all__ = ["tap_lift", "lower_support"]

_LOWER = ((-1, 0, 0), (-1, 0, 1), (-1, 0, -1), (-1, 1, 0), (-1, -1, 0))


@njit(**JIT_FLAGS)
def lower_support(grid, rows, rbox, anchor, p, mu, fv):
    """Support state of pellet ``p`` from all its lower contacts.

    The contacts of the straight-down move and of the four downward moves
    that also step one voxel along x or y are summed into ``fv``
    (overwritten): on a lattice a steep wall beside the pellet is met by a
    downward-sideways step, not always by the straight-down one. Returns
    :func:`simulate._friction.support_state` of the sum (:data:`FREE` when
    the pellet can move straight down).
    """
    for k in range(7):
        fv[k] = 0.0
    free_below = False
    for i in range(len(_LOWER)):
        dz, dy, dx = _LOWER[i]
        if K._test_translate(grid, rows[p], rbox[p], anchor[p, 0], anchor[p, 1], anchor[p, 2],
                             dz, dy, dx, True, fv) and i == 0:
            free_below = True
    if free_below:
        return FREE
    return support_state(fv[0], fv[1], fv[2], fv[6], mu)


@njit(**JIT_FLAGS)
def tap_lift(grid, rows, rbox, anchor, held, order, lift, mu, stats):
    """Lift pellets ``order`` (highest first) by ``lift`` voxels each.

    Each pellet moves straight up one voxel at a time while the move is
    free, at most ``lift[j]`` voxels. With ``mu > 0`` its lower contacts
    are classified first (:func:`lower_support`) and a wedged pellet stays. Returns the number of pellets that rose.
    """
    fv = np.zeros(7)
    n_lifted = 0
    stats[K.ST_TAPS] += 1
    for j in range(order.shape[0]):
        p = order[j]
        if lift[j] <= 0:
            continue
        if mu > 0.0 and lower_support(grid, rows, rbox, anchor, p, mu, fv) == WEDGED:
            stats[K.ST_TAP_WEDGED] += 1
            continue
        moved = 0
        while moved < lift[j] and K._test_translate(grid, rows[p], rbox[p], anchor[p, 0],
                                                    anchor[p, 1], anchor[p, 2], 1, 0, 0,
                                                    False, fv):
            K._apply_translate(grid, rows[p], rbox[p], anchor, p, 1, 0, 0)
            moved += 1
        if moved:
            held[p] = 0
            n_lifted += 1
            stats[K.ST_TAP_LIFTED] += 1
    return n_lifted
