"""Contact friction of the packing engine: the friction-cone rule (numba, private).

The lattice engine knows a pellet's contacts only as colliding voxel pairs
of a one-voxel trial move. For the straight-down move ``(dz, dy, dx) =
(-1, 0, 0)`` those pairs are the pellet's supports. DigiCGP gives every pair
a nominal impact force of one along the line from the collision point to
the pellet's centre; the sum of those unit vectors, ``F = sum f_i``, is the
support's resultant and ``n = len(f_i)`` the number of pairs
(:func:`simulate._kernels._test_translate` with ``collect`` gathers both).

**Held.** With Coulomb friction of coefficient ``mu`` every contact force
may lean from its normal by up to the friction angle ``atan(mu)``, so the
supports can carry the pellet's weight without sliding or rolling when the
resultant lies inside the friction cone about the vertical::

    F_z > 0   and   |F_h| <= mu * F_z .

That is the block on a slope (one contact tilted by ``theta`` holds for
``tan(theta) <= mu``) and the pellet in a groove (tilted contacts on both
sides cancel sideways, so the pellet is held whatever their tilt). A held
pellet does not slide or roll down: the engine replaces any trial move
without an upward component by the straight-down move (which it takes if
its support has gone, and which refreshes the held state when blocked) and
rejects its rotations; upward moves keep the rebounding rule, and any
accepted move releases the pellet. ``mu = 0`` switches the rule off
altogether (no extra test, no extra random number): the engine is then
exactly the frictionless one of the paper.

**Wedged.** A tap flings the bed upward and a pellet resting on its
supports leaves them; a pellet jammed between steep contacts is carried by
friction instead. For contacts whose normals lean ``theta`` from the
vertical on opposite sides, a push that would lift the pellet out of the
groove meets ``N (mu sin(theta) - cos(theta))`` of friction hold per
contact: the groove locks when ``tan(theta) >= 1 / mu`` (the self-locking
wedge). With the mean ``cos(theta) = F_z / n`` of the pairs, a held pellet
is wedged when ``mu * sqrt(1 - c^2) >= c``; tapping lifts every pellet
that is not wedged (:mod:`simulate._tapping`).
"""

from __future__ import annotations

import math

from numba import njit

from ._jit import JIT_FLAGS

__all__ = ["FREE", "RESTING", "HELD", "WEDGED", "support_state"]

FREE, RESTING, HELD, WEDGED = 0, 1, 2, 3
"""Support states: nothing below (the pellet can fall), resting on supports
outside the friction cone (it slides), held inside the cone, held and
wedged (a tap does not lift it)."""


@njit(**JIT_FLAGS)
def support_state(fx, fy, fz, n, mu):
    """The support state of a pellet whose straight-down move is blocked.

    ``(fx, fy, fz)`` is the resultant of the unit contact vectors of the
    blocked straight-down move (``(x, y, z)``, from the collision points to
    the centre), ``n`` the number of colliding pairs, ``mu`` the friction
    coefficient. Returns :data:`RESTING`, :data:`HELD` or :data:`WEDGED`
    (never :data:`FREE`: a free move has no contacts).
    """
    if n <= 0.0 or mu <= 0.0 or fz <= 0.0:
        return RESTING
    if math.sqrt(fx * fx + fy * fy) > mu * fz:
        return RESTING
    c = min(1.0, fz / n)
    if mu * math.sqrt(max(0.0, 1.0 - c * c)) >= c:
        return WEDGED
    return HELD
