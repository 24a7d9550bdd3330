"""Orientation of the pellet axes near the column wall and in the bulk.

A metric of a bed's particle table (``axis_z``, ``axis_y``, ``axis_x``),
pooled over the repeats of one bed and algorithm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ._bed import Bed
from ._writers import to_jsonable

__all__ = ["Orientation", "orientation", "NEAR_WALL_DP", "PARALLEL_COS", "N_BINS"]

NEAR_WALL_DP = 1.0
"""A pellet is near the wall when its centre lies within this many dp of the column wall."""
PARALLEL_COS = 0.5
"""|cos| of the angle between the axis and the wall normal below which the axis counts as
parallel to the wall (angle to the normal > 60 deg; an isotropic axis: fraction 0.5)."""
N_BINS = 10
"""Bins of the |cos| histograms on [0, 1]."""


@dataclass(frozen=True)
class Orientation:
    """Pellet-axis orientation of one bed and algorithm, pooled over repeats.

    ``cos_z`` is ``|cos|`` of the angle between the pellet axis and the
    column axis; ``cos_wall`` that between the axis and the local wall
    normal (horizontal, through the pellet centre), near-wall pellets only.
    Histograms are fractions of pellets in ``N_BINS`` bins on [0, 1] (an
    isotropic axis gives a flat 1/N_BINS). Only pellets whose centre lies in
    the bulk slices count; bulk pellets are more than ``NEAR_WALL_DP`` from
    the wall and from every insert surface.
    """

    n_near_wall: int
    n_bulk: int
    hist_cos_z_near_wall: np.ndarray
    hist_cos_z_bulk: np.ndarray
    hist_cos_wall_near_wall: np.ndarray
    mean_cos_z_near_wall: float
    mean_cos_z_bulk: float
    mean_cos_wall_near_wall: float
    fraction_parallel_to_wall: float
    fraction_vertical_near_wall: float
    fraction_vertical_bulk: float

    def to_dict(self) -> dict[str, Any]:
        return {k: to_jsonable(getattr(self, k)) for k in self.__dataclass_fields__}


def _hist(values: np.ndarray) -> np.ndarray:
    if values.size == 0:
        return np.full(N_BINS, np.nan)
    counts, _ = np.histogram(np.clip(values, 0.0, 1.0), bins=N_BINS, range=(0.0, 1.0))
    return counts.astype(np.float64) / values.size


def _mean(values: np.ndarray) -> float:
    return float(values.mean()) if values.size else math.nan


def orientation(beds: Sequence[Bed], z_ranges_mm: Sequence[tuple[float, float]], *,
                near_wall_dp: float = NEAR_WALL_DP) -> Orientation:
    """Orientation of the pellet axes near the wall and in the bulk, pooled over beds.

    Parameters
    ----------
    beds : sequence of Bed
        Simulated beds with a particle table (``axis_z``, ``axis_y``, ``axis_x``).
    z_ranges_mm : sequence of (lo, hi)
        Per bed, the heights whose pellets count (the bulk slices).
    near_wall_dp : float, optional
        Near-wall band: pellet centre within this many dp of the wall.

    Returns
    -------
    Orientation

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from compare import Bed
    >>> t = pd.DataFrame({"id": [1, 2], "z_mm": [5.0, 5.0], "y_mm": [10.0, 10.0],
    ...                   "x_mm": [19.5, 10.0], "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0,
    ...                   "axis_z": [1.0, 0.0], "axis_y": [0.0, 0.0], "axis_x": [0.0, 1.0]})
    >>> bed = Bed(np.zeros((10, 20, 20), np.uint8), spacing_mm=(1, 1, 1), axis_yx_mm=(10, 10),
    ...           radius_mm=10, particle_diameter_mm=1, particles=t)
    >>> o = orientation([bed], [(0.0, 10.0)])
    >>> (o.n_near_wall, o.n_bulk, o.fraction_parallel_to_wall, o.mean_cos_z_bulk)
    (1, 1, 1.0, 0.0)
    """
    cz_w, cz_b, cn_w = [], [], []
    for bed, (lo, hi) in zip(beds, z_ranges_mm):
        t = bed.particles
        if t is None or len(t) == 0:
            continue
        dp = bed.particle_diameter_mm
        cy, cx = bed.axis_yx_mm
        z = t["z_mm"].to_numpy(np.float64)
        dy = t["y_mm"].to_numpy(np.float64) - cy
        dx = t["x_mm"].to_numpy(np.float64) - cx
        r = np.hypot(dy, dx)
        a = np.stack([t["axis_z"].to_numpy(np.float64), t["axis_y"].to_numpy(np.float64),
                      t["axis_x"].to_numpy(np.float64)], axis=1)
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        inside = (z >= lo) & (z <= hi)
        near = inside & (bed.radius_mm - r <= near_wall_dp * dp)
        far_ins = np.ones(len(t), dtype=bool)
        for (iy, ix, ir) in bed.inserts_mm:
            far_ins &= np.hypot(t["y_mm"].to_numpy(np.float64) - iy,
                                t["x_mm"].to_numpy(np.float64) - ix) - ir > near_wall_dp * dp
        bulk = inside & ~near & far_ins
        safe_r = np.where(r > 0, r, 1.0)
        cos_wall = np.abs(a[:, 1] * dy / safe_r + a[:, 2] * dx / safe_r)
        cz = np.abs(a[:, 0])
        cz_w.append(cz[near])
        cz_b.append(cz[bulk])
        cn_w.append(cos_wall[near])
    czw = np.concatenate(cz_w) if cz_w else np.zeros(0)
    czb = np.concatenate(cz_b) if cz_b else np.zeros(0)
    cnw = np.concatenate(cn_w) if cn_w else np.zeros(0)
    vertical = math.cos(math.radians(30.0))
    return Orientation(
        n_near_wall=int(czw.size), n_bulk=int(czb.size),
        hist_cos_z_near_wall=_hist(czw), hist_cos_z_bulk=_hist(czb), hist_cos_wall_near_wall=_hist(cnw),
        mean_cos_z_near_wall=_mean(czw), mean_cos_z_bulk=_mean(czb), mean_cos_wall_near_wall=_mean(cnw),
        fraction_parallel_to_wall=_mean((cnw < PARALLEL_COS).astype(np.float64)),
        fraction_vertical_near_wall=_mean((czw > vertical).astype(np.float64)),
        fraction_vertical_bulk=_mean((czb > vertical).astype(np.float64)))
