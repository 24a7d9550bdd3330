"""Can the pellet fit the column at all? A check on its bounding dimensions.

A pellet fits a vertical column of inner diameter ``C`` only in an
orientation whose horizontal footprint lies within a circle of diameter
``C``, so every horizontal width of the pellet is at most ``C``. Whatever
plane ``Q`` through the pellet's centre we pick, the horizontal plane meets
it in at least a line, so some direction of ``Q`` is horizontal: the pellet
cannot fit when its narrowest width *within* ``Q`` exceeds ``C``.
:func:`fit_width_mm` is the largest such narrowest width over a few planes
(those normal to the body axes and to the principal axes of the pellet's
points), a lower bound on the pellet's horizontal extent in any orientation,
exact for spheres and cylinders (a disc's face always lies across the
horizontal plane: a cylinder 95 mm across and 8.6 mm long spans 95 mm,
however it tilts). The narrowest width of the pellet's projection onto
``Q`` is exact (rotating calipers on its convex hull).
"""

from __future__ import annotations

import numpy as np

from ._shapes import Cylinder, Shape, Sphere

__all__ = ["fit_width_mm", "shape_points_mm", "check_fit"]


def shape_points_mm(shape: Shape) -> np.ndarray:
    """Points ``(k, 3)`` (body frame, mm) whose convex hull is the pellet's.

    A mesh shape gives its vertices; a voxel template the corners of the
    cells at both ends of every occupied row (the rest lie between them).
    """
    vertices = getattr(shape, "_vertices", None)
    if vertices is not None:
        return np.asarray(vertices, np.float64)
    occ = np.asarray(shape.template(), bool)
    h = float(shape.params()[0])
    any_z = occ.any(axis=0)
    jj, ii = np.nonzero(any_z)
    first = occ.argmax(axis=0)[jj, ii]
    last = occ.shape[0] - 1 - occ[::-1].argmax(axis=0)[jj, ii]
    cells = np.concatenate([np.stack([first, jj, ii], 1), np.stack([last, jj, ii], 1)])
    corners = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)], np.float64)
    zyx = np.unique((cells[:, None, :] + corners[None]).reshape(-1, 3), axis=0)
    return (zyx - 0.5 * np.array(occ.shape))[:, ::-1] * h  # (x, y, z)


def _hull_2d(points: np.ndarray) -> np.ndarray:
    """Convex hull ``(k, 2)`` of 2-D points, counter-clockwise (Andrew's monotone chain).

    Points strictly inside the polygon of the extreme points in eight
    directions cannot be hull vertices and are dropped first (Akl-Toussaint).
    """
    pts = np.unique(np.round(np.asarray(points, np.float64), 9), axis=0)
    if len(pts) > 64:
        dirs = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)],
                        np.float64)
        poly = pts[np.argmax(pts @ dirs.T, axis=0)]          # counter-clockwise, convex
        edge = np.roll(poly, -1, axis=0) - poly
        rel = pts[:, None, :] - poly[None, :, :]
        cross = edge[None, :, 0] * rel[:, :, 1] - edge[None, :, 1] * rel[:, :, 0]
        degenerate = np.hypot(edge[:, 0], edge[:, 1]) == 0
        inside = np.where(degenerate[None, :], True, cross > 0).all(axis=1)
        pts = pts[~inside]
    if len(pts) < 3:
        return pts
    xy = [(float(x), float(y)) for x, y in pts]   # sorted by x, then y (np.unique)

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(xy), half(xy[::-1])
    return np.array(lower[:-1] + upper[:-1], np.float64)


def _min_width_2d(points: np.ndarray) -> float:
    """Narrowest width of a 2-D point set: over the hull's edges, the farthest point from each."""
    hull = _hull_2d(points)
    if len(hull) < 3:
        return 0.0
    edges = np.roll(hull, -1, axis=0) - hull
    length = np.hypot(edges[:, 0], edges[:, 1])
    keep = length > 0
    normal = np.stack([-edges[keep, 1], edges[keep, 0]], 1) / length[keep, None]
    dist = np.einsum("ekd,ed->ek", hull[None, :, :] - hull[keep][:, None, :], normal)
    return float(np.abs(dist).max(axis=1).min())


def fit_width_mm(shape: Shape) -> float:
    """Lower bound on the pellet's horizontal extent in any orientation (mm).

    The pellet cannot fit a column narrower than this (see the module
    docstring); exact for :class:`Sphere` and :class:`Cylinder` (the diameter).
    """
    if isinstance(shape, (Sphere, Cylinder)):
        return float(shape.diameter_mm)
    pts = shape_points_mm(shape)
    pts = pts - pts.mean(axis=0)
    _, _, principal = np.linalg.svd(pts[:: max(1, len(pts) // 20000)], full_matrices=False)
    best = 0.0
    for normal in np.concatenate([np.eye(3), principal]):
        normal = normal / np.linalg.norm(normal)
        a = np.cross(normal, [1.0, 0.0, 0.0])
        if np.linalg.norm(a) < 0.5:
            a = np.cross(normal, [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(normal, a)
        best = max(best, _min_width_2d(np.stack([pts @ a, pts @ b], 1)))
    return best


def check_fit(spec, shape: Shape) -> None:
    """Raise :class:`~simulate.SpecError` when ``shape`` cannot fit ``spec``'s column.

    The message names the spec file, the particle key and the value.
    """
    from ._spec import _err

    across = fit_width_mm(shape)
    column_mm = spec.column.diameter_mm
    if across >= column_mm:
        par = spec.particle
        key, value = (("particle.file", par.file) if par.shape in ("mesh", "template")
                      else ("particle.diameter_mm", par.diameter_mm))
        raise _err(spec.source, key, value,
                   f"the {par.shape} spans at least {across:.4g} mm horizontally in any "
                   f"orientation: it does not fit the {column_mm:g} mm column")
