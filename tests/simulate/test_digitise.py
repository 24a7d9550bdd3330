"""The vector row loop of the digitiser (rows bounded by the shape's extent per
plane) against the plain per-row one it replaced."""

import numpy as np
import pytest

from simulate import Cylinder, Sphere
from simulate import _digitise as D
from simulate._shapes import box_size


def _quats(n, seed):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    # axis-aligned and in-plane orientations (the plain loop's special cases)
    c, s = np.cos(0.3), np.sin(0.3)
    special = [[1, 0, 0, 0], [c, s, 0, 0], [c, 0, s, 0], [c, 0, 0, s],
               [np.sqrt(0.5), 0, np.sqrt(0.5), 0], [np.sqrt(0.5), np.sqrt(0.5), 0, 0]]
    return np.vstack([special, q])


@pytest.mark.parametrize("shape", [Cylinder(8.6, 8.6), Cylinder(3.0, 7.0), Cylinder(8.0, 2.5),
                                   Sphere(5.3)])
@pytest.mark.parametrize("vpd", [11, 16])
def test_vector_pass_equals_plain_pass(shape, vpd):
    h = shape.diameter_mm / vpd
    S = box_size(shape, h)
    sp = shape.params()
    half = S // 2 + D.CENTRE_OFFSET
    rng = np.random.default_rng(vpd)
    # two occupied voxels near the bounding sphere (hit at some orientations
    # only), for the collision-testing mode
    grid = np.zeros((S + 4, S + 4, 3), np.uint64)
    for d in rng.normal(size=(2, 3)):
        z, y, x = np.floor(half + 0.8 * sp[2] / h * d / np.linalg.norm(d)).astype(int)
        grid[z + 1, y + 1, (x + 2 + 64) // 64] |= np.uint64(1) << np.uint64((x + 2 + 64) % 64)
    r = np.empty((3, 3))
    free = 0
    for q in _quats(400, vpd):
        D.quat_matrix(q, r)
        outs, boxes, ns = [], [], []
        for plain in (True, False):
            out = np.zeros((S, S), np.uint64)
            box = np.zeros(4, np.int64)
            f = D._scalar_pass if plain else D._digitise_pass
            ns.append(f(shape.kind, sp, shape.template(), r, sp[0], sp[1], h, half, half, half,
                        out, box, sp[2], False, D._NO_GRID, out, 0, 0, 0))
            outs.append(out)
            boxes.append(box)
        assert ns[0] == ns[1] > 0
        np.testing.assert_array_equal(outs[0], outs[1])
        np.testing.assert_array_equal(boxes[0], boxes[1])
        # collision test against the grid: the same verdict (free or not)
        old = np.zeros((S, S), np.uint64)
        verdict = []
        for plain in (True, False):
            out = np.zeros((S, S), np.uint64)
            box = np.zeros(4, np.int64)
            f = D._scalar_pass if plain else D._digitise_pass
            verdict.append(f(shape.kind, sp, shape.template(), r, sp[0], sp[1], h, half, half,
                             half, out, box, sp[2], True, grid, old, 1, 1, 2) > 0)
        assert verdict[0] == verdict[1]
        free += verdict[0]
    if isinstance(shape, Sphere):
        assert free in (0, 406)    # a sphere's voxels do not depend on its orientation
    else:
        assert 0 < free < 406      # both verdicts were exercised
