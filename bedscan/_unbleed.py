"""The column wall's and the tubes' blurred light taken back out of the packing next to them.

A lens blurs every static material of a section (the container wall outside
the packing's circle, each tube inside its own) into the packing's first
pixels; a wall or tube much brighter or darker than the resin then reads as
the other phase there. :func:`unbleed` fits the blur on the wall's edge and
each material's level round its circle, and takes the blurred share of that
light out of the packing pixels (see its docstring for the model).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["unbleed", "static_share", "TUBE_SECTORS", "WALL_SECTORS"]

INSIDE_PX = 4.0
"""How far into the packing the profile of :func:`unbleed` runs. Next to the wall the
packing is mostly resin (its voidage runs to 1 at the wall), so the median over angles stays at
the resin's grey there; a few pixels further in, in a bed of small pellets, it turns to the
pellets' grey, and a step fitted across that turn takes the packing's rise for a wide blur (8 px
in took a lens blur of 1 px for 3 px, the top of the search, and the correction then turned
resin next to a dark wall into pellet)."""

STATIC_PX = 6.0
"""How far into the wall or tube the profile of :func:`unbleed` runs."""

TUBE_SECTORS = 4
"""Sectors of a tube's circle with a static level of their own (a tube is small: the light
changes little across it)."""

WALL_SECTORS = 20
"""Sectors of the wall's circle with a static level of their own (:func:`unbleed`). Glare and
vignetting light the wall unevenly (random style 1046: 0.62 to 0.77 around the circle against
resin at 0.47-0.62); one level for the whole circle left the bright side's bleed in (the
packing's first 0.4 mm there read 0.73-0.81 too solid) and took too much out on the dark side."""


def static_share(s: np.ndarray, sigma: float, r_px: float, static_inside: bool) -> np.ndarray:
    """Share of a pixel's light from the static side of a circle of radius ``r_px`` under a
    Gaussian blur, the pixel ``s`` px from the circle on the other side: a straight edge's
    ``Phi(-s / sigma)``, with the circle's curvature to first order (``sigma / 2r`` times the
    normal density: the share of a disc's light just outside it is smaller than a half-plane's,
    that of the light outside a circle just inside it larger; 0.021 at the edge of a tube of
    radius 19 px under a blur of 2 px)."""
    from scipy.special import ndtr

    curv = sigma / (2.0 * r_px) * np.exp(-0.5 * (s / sigma) ** 2) / math.sqrt(2 * math.pi)
    return ndtr(-s / sigma) + (-curv if static_inside else curv)


def unbleed(reg: np.ndarray, centre: tuple[float, float], r_px: float, pack: np.ndarray,
             sigma: float | None = None, *, static_inside: bool = False,
             sectors: int = WALL_SECTORS) -> tuple[np.ndarray, float | None]:
    """Take the blurred light of a static circle's material back out of the packing next to it.

    A lens blurs the column wall (static outside the circle) and each tube
    (static inside its circle) into the first pixels of the packing; a
    material much brighter or darker than the resin then makes them look like
    the other phase. With ``s`` the distance from the circle into the
    packing, the median profile over 180 rays from :data:`STATIC_PX`
    into the static side (at most 0.9 of a tube's radius) to
    :data:`INSIDE_PX` into the packing is fitted with a blurred step
    ``a (1 - w) + b w`` (``a`` the packing's grey, ``b`` the static
    material's, ``w`` the static side's share of the light,
    :func:`static_share`); in the packing, where a share ``w`` of a pixel's
    light is the static material's, the pixel becomes ``(I - w b) / (1 - w)``
    (``w`` at most 0.45). ``b`` is fitted in each of ``sectors`` equal sectors
    of the circle (a divisor of 180), since the light on the material is
    uneven, and interpolated in angle between the sectors' middles; a sector
    with under half its rays in the frame takes its level from the nearest
    sectors that have them. ``sigma`` given: only the levels are fitted (the
    scan passes the median over sections of their own wall fits: one
    section's is pulled about by the pellets next to the wall, and a tube's
    circle is too short to fit one). ``pack`` holds the packing pixels, all on
    the packing's side of the circle (inside the wall; outside a tube).
    Returns the slice and ``sigma`` (None where under a quarter of the rays
    lie in the frame).
    """
    h, w = reg.shape
    n_rays, per = 180, 180 // sectors
    depth = min(STATIC_PX, 0.9 * r_px) if static_inside else STATIC_PX
    s_px = np.arange(-depth, INSIDE_PX + 1e-9, 0.5)
    radii = r_px + s_px if static_inside else r_px - s_px
    ang = np.linspace(0, 2 * np.pi, n_rays, endpoint=False)
    sy = (centre[0] + np.sin(ang)[:, None] * radii[None, :]).astype(np.float32)
    sx = (centre[1] + np.cos(ang)[:, None] * radii[None, :]).astype(np.float32)
    ok = ((sy >= 0) & (sy <= h - 1) & (sx >= 0) & (sx <= w - 1)).all(axis=1)
    if ok.sum() < n_rays // 4:
        return reg, None
    rays = cv2.remap(reg, sx, sy, cv2.INTER_LINEAR).astype(np.float64)

    def step(prof: np.ndarray, sg: float) -> tuple[float, np.ndarray]:
        share = static_share(s_px, sg, r_px, static_inside)
        A = np.column_stack([1 - share, share])
        coef = np.linalg.lstsq(A, prof, rcond=None)[0]
        return float(((A @ coef - prof) ** 2).sum()), coef

    whole = np.median(rays[ok], axis=0)
    fits = [(sg, *step(whole, sg)) for sg in (np.arange(0.4, 3.01, 0.1) if sigma is None
                                                else (float(sigma),))]
    sigma, _, (a, b) = min(fits, key=lambda f: f[1])
    sigma = float(sigma)
    if abs(b - a) < 1e-3:
        return reg, sigma
    # the static level of each sector (its rays' median profile); a sector the frame cuts
    # takes it from the nearest sectors it does not
    seen = [k for k in range(sectors) if ok[per * k:per * (k + 1)].sum() * 2 >= per]
    if not seen:
        return reg, sigma
    levels = [step(np.median(rays[per * k:per * (k + 1)][ok[per * k:per * (k + 1)]], axis=0), sigma)[1][1]
              for k in seen]
    per_sector = np.interp(np.arange(sectors), seen, levels, period=sectors)
    # the packing pixels within 3.5 sigma of the circle, in the box that holds them
    reach = r_px + 3.5 * sigma + 1.0 if static_inside else r_px + 1.0
    y0, x0 = max(0, int(centre[0] - reach)), max(0, int(centre[1] - reach))
    y1, x1 = min(h, int(centre[0] + reach) + 2), min(w, int(centre[1] + reach) + 2)
    by, bx = np.nonzero(pack[y0:y1, x0:x1])
    dy = (by + y0).astype(np.float32) - np.float32(centre[0])
    dx = (bx + x0).astype(np.float32) - np.float32(centre[1])
    r = np.hypot(dy, dx)
    s = r - np.float32(r_px) if static_inside else np.float32(r_px) - r
    near = s < 3.5 * sigma
    s, dy, dx, by, bx = s[near], dy[near], dx[near], by[near] + y0, bx[near] + x0
    wgt = np.minimum(static_share(s, sigma, r_px, static_inside), 0.45).astype(np.float32)
    # sector k holds the rays per k .. per (k + 1) - 1: its middle is ray per k + (per - 1) / 2
    pos = ((np.arctan2(dy, dx) % (2 * np.pi)) / (2 * np.pi) * n_rays - (per - 1) / 2) / per
    k0 = np.floor(pos).astype(np.int64)
    f = (pos - k0).astype(np.float32)
    level = ((1 - f) * per_sector[k0 % sectors] + f * per_sector[(k0 + 1) % sectors]).astype(np.float32)
    out = reg.copy()
    out[by, bx] = (reg[by, bx] - wgt * level) / (1 - wgt)
    return out, sigma
