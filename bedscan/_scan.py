"""Serial-section images to a measured :class:`compare.Bed`.

The pipeline (one call, :func:`scan`): load the stack; fit the column's
inner wall on every slice (coarse gradient Hough, then a sub-pixel
least-squares circle on radial edge profiles); calibrate the pixel size
from the median wall radius and the known column diameter; find the tubes
on the wall-aligned, slice-averaged gradient image and refine them per
slice; flag slices whose fits disagree with the consensus (median + MAD);
register every slice on its wall centre (sub-pixel shift) and, when tubes
are present, on the tubes' angle (rotation); segment each slice inside the
packing space (:mod:`bedscan._segment`); assemble phases 0/1/2/3 with
provenance; write the QA folder when asked.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal, Sequence

import cv2
import numpy as np

from compare import Bed, BedError, __version__, bulk_voidage, slice_voidage

from ._geometry import (CircleFit, coarse_wall, find_tubes, gradient_magnitude, noise_sigma,
                        refine_circle, ring_coverage)
from ._load import ScanError, Sections, load_sections
from ._qa import write_qa
from ._segment import colour_weights, packing_masks, phase_plane, segment_slice

__all__ = ["scan", "TUBE_COVERAGE_MIN", "TUBE_COVERAGE_REL"]

log = logging.getLogger(__name__)

ProgressFn = Callable[[str, int, int], None]

TUBE_COVERAGE_MIN = 0.4
"""Smallest share of a ring (averaged over the slices) with a tube-signed edge for a tube."""

TUBE_COVERAGE_REL = 0.6
"""A tube's coverage is also at least this share of the best ring's."""

_MAD = 1.4826


def _robust(values: np.ndarray) -> tuple[float, float]:
    med = float(np.median(values))
    return med, _MAD * float(np.median(np.abs(values - med)))


def _wrap(a: np.ndarray | float) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def scan(sections: str | os.PathLike | Sequence[str | os.PathLike] | np.ndarray | Sections, *,
         particle_mm: float, column_mm: float = 80.0, slice_mm: float = 1.0, n_tubes: int = 0,
         tube_mm: float = 8.0, threshold: float | None = None,
         solid: Literal["bright", "dark"] = "bright", qa_dir: str | os.PathLike | None = None,
         qa_delta: float = 0.05, denoise_px: float = 0.7, illumination_degree: int = 3,
         min_feature_mm: float = 0.5, register_rotation: bool = True,
         progress: ProgressFn | None = None) -> Bed:
    """Reconstruct a bed from photographs of its serial cross-sections.

    Parameters
    ----------
    sections : path, sequence of paths, ndarray or Sections
        A folder of images, a list of files, a multi-page TIFF, an array
        ``(P, M, N[, 3])``, or a stack from :func:`load_sections`; slice order
        is the number in the file names.
    particle_mm : float
        Pellet diameter ``dp`` of the bed (stored as ``particle_diameter_mm``).
    column_mm : float, optional
        Known inner diameter of the column; calibrates the pixel size.
    slice_mm : float, optional
        Distance between consecutive sections.
    n_tubes : int, optional
        Number of internal tubes expected (0, 1, 3, ...).
    tube_mm : float, optional
        Known outer diameter of the tubes.
    threshold : float, optional
        Manual threshold on the illumination-corrected grey image (0..1
        units of the input); default: automatic per slice.
    solid : {"bright", "dark"}, optional
        Whether the pellets are the bright phase (lead under resin) or dark.
    qa_dir : path-like, optional
        Folder for QA output (overlays, montage, CSV, summary JSON).
    qa_delta : float, optional
        Threshold sensitivity step as a share of each slice's phase contrast;
        the bulk voidage is also reported at ``threshold -+ delta``.
    denoise_px : float, optional
        Gaussian sigma of the denoising before thresholding (pixels).
    illumination_degree : int, optional
        Polynomial degree of the light-field correction (0 = off).
    min_feature_mm : float, optional
        Solid specks and void holes smaller than a disc of this diameter are
        removed.
    register_rotation : bool, optional
        Also undo per-slice rotations, measured from the tube positions.
    progress : callable, optional
        Called as ``progress(stage, done, total)``.

    Returns
    -------
    Bed
        ``source="measured"``; spacing ``(slice_mm, px, px)``; axis at the
        registered wall centre; radius ``column_mm / 2``; tubes in
        ``inserts_mm``; provenance with thresholds, circle fits, per-slice
        flags, input SHA-256s, version and parameters.

    Raises
    ------
    ScanError
        For unreadable or inconsistent images (see :func:`load_sections`),
        a slice without a visible wall, or a tube count that does not match
        ``n_tubes``; the message names the file and slice.

    References
    ----------
    Caulkin, R. et al., "Validation of a digital packing algorithm for the
    packing and subsequent fluid flow through packed columns", section 3
    (50 sections of 1 mm, 512x512 images, converted to binary).

    Examples
    --------
    >>> import tempfile
    >>> from bedscan import procedural_bed, render
    >>> truth = procedural_bed(height_mm=3, pixel_mm=0.5, rng=0)
    >>> folder = tempfile.mkdtemp()
    >>> _ = render(truth, folder, rng=1, image_px=256)
    >>> bed = scan(folder, particle_mm=8.6, n_tubes=3)
    >>> bed.shape, bed.source
    ((3, 256, 256), 'measured')
    """
    _check_arguments(particle_mm=particle_mm, column_mm=column_mm, slice_mm=slice_mm, n_tubes=n_tubes,
                     tube_mm=tube_mm, threshold=threshold, solid=solid, qa_delta=qa_delta)
    n_tubes = int(n_tubes)
    where = str(sections) if isinstance(sections, (str, os.PathLike)) else "sections"
    secs = sections if isinstance(sections, Sections) else load_sections(sections)
    geo = [img if img.ndim == 2 else img.mean(axis=2, dtype=np.float32) for img in secs.images]

    def label(k: int) -> str:
        return f"{secs.names[k]} (slice {secs.numbers[k]})"

    walls = _fit_walls(geo, label, progress)
    pixel_mm = column_mm / (2.0 * walls.r_med)
    tube_r = tube_mm / 2.0 / pixel_mm
    tubes = _find_tubes(geo, walls, secs.shape, n_tubes, tube_r, tube_mm=tube_mm, where=where,
                        register_rotation=register_rotation, progress=progress)
    seg = _segment_stack(secs, walls, tubes, tube_r, pixel_mm, label, where, threshold=threshold,
                         solid=solid, denoise_px=denoise_px,
                         illumination_degree=illumination_degree, min_feature_mm=min_feature_mm,
                         qa_delta=qa_delta, keep_qa=qa_dir is not None, progress=progress)
    parameters = {"column_mm": float(column_mm), "slice_mm": float(slice_mm), "n_tubes": n_tubes,
                  "tube_mm": float(tube_mm), "particle_mm": float(particle_mm),
                  "threshold": None if threshold is None else float(threshold), "solid": solid,
                  "qa_delta": float(qa_delta), "denoise_px": float(denoise_px),
                  "illumination_degree": int(illumination_degree),
                  "min_feature_mm": float(min_feature_mm), "register_rotation": bool(register_rotation)}
    provenance = _provenance(secs, parameters, walls, tubes, seg, pixel_mm, tube_r)
    c_ref = walls.c_ref  # the registered frame's axis
    bed = Bed(seg.phase, spacing_mm=(float(slice_mm), pixel_mm, pixel_mm),
              axis_yx_mm=((c_ref[0] + 0.5) * pixel_mm, (c_ref[1] + 0.5) * pixel_mm),
              radius_mm=column_mm / 2.0,
              inserts_mm=[((ty + 0.5) * pixel_mm, (tx + 0.5) * pixel_mm, tube_mm / 2.0)
                          for ty, tx in tubes.centres_ref],
              particle_diameter_mm=float(particle_mm), source="measured", provenance=provenance)
    sensitivity, per_slice = _sensitivity(bed, seg.phase_minus, seg.phase_plus, qa_delta)
    provenance["threshold_sensitivity"] = sensitivity
    if qa_dir is not None:
        write_qa(Path(qa_dir), bed, seg.qa_images, seg.records, {**sensitivity, **per_slice},
                 progress=progress)
    log.info("scanned %d slices: %.5f mm/px, %d tubes, %d flagged slices", len(secs), pixel_mm,
             n_tubes, sum(1 for f in walls.flags if f))
    return bed


def _check_arguments(*, particle_mm: float, column_mm: float, slice_mm: float, n_tubes: int,
                     tube_mm: float, threshold: float | None, solid: str, qa_delta: float) -> None:
    """Raise :class:`ScanError` for a scan argument out of its range; return nothing."""
    for name, value in (("particle_mm", particle_mm), ("column_mm", column_mm),
                        ("slice_mm", slice_mm), ("tube_mm", tube_mm)):
        if not isinstance(value, (int, float, np.integer, np.floating)) or not np.isfinite(value) or value <= 0:
            raise ScanError(f"{name} must be a positive number, got {value!r}")
    if int(n_tubes) != n_tubes or n_tubes < 0:
        raise ScanError(f"n_tubes must be a whole number >= 0, got {n_tubes!r}")
    if solid not in ("bright", "dark"):
        raise ScanError(f"solid must be 'bright' or 'dark', got {solid!r}")
    if threshold is not None and not np.isfinite(threshold):
        raise ScanError(f"threshold must be a finite number, got {threshold!r}")
    if not 0 <= qa_delta < 0.5:
        raise ScanError(f"qa_delta must be in [0, 0.5), got {qa_delta!r}")


@dataclass
class _Walls:
    """The column wall on every slice and its consensus (pixels, (y, x))."""

    fits: list[CircleFit]
    """Per slice: the centre refitted at the median radius (the free fit where that failed)."""
    free_fits: list[CircleFit]
    """Per slice: the fit with a free radius."""
    centres: np.ndarray
    """``(P, 2)`` wall centres of ``fits``."""
    flags: list[list[str]]
    """Per slice: the names of the checks it failed (the later stages add theirs)."""
    r_med: float
    r_mad: float
    rms_med: float
    c_ref: tuple[float, float]
    """Median wall centre: the registered frame's axis."""


@dataclass
class _Tubes:
    """The tubes: consensus centres in the registered frame, per-slice fits and rotations."""

    centres_ref: list[tuple[float, float]]
    scores: list[float]
    rotations: np.ndarray
    """``(P,)`` per-slice rotation (radians) undone in the registration."""
    px: np.ndarray
    """``(P, n_tubes, 2)`` per-slice tube centres in the slice's own frame (NaN: no fit)."""


@dataclass
class _Segmentation:
    """Phase planes at the threshold and at threshold -+ delta, with per-slice records."""

    phase: np.ndarray
    phase_minus: np.ndarray
    phase_plus: np.ndarray
    records: list[dict[str, Any]]
    qa_images: list[np.ndarray]
    weights: np.ndarray
    """Colour projection weights (``[1.0]`` for grey images)."""


def _fit_walls(geo: list[np.ndarray], label: Callable[[int], str],
               progress: ProgressFn | None) -> _Walls:
    """Fit the column wall on every grey slice of ``geo``; return the fits and their consensus.

    Each slice gets a coarse gradient Hough circle refined to sub-pixel, then
    its centre refitted at the stack's median radius; slices that disagree
    with the consensus (median + MAD) are flagged. Raises :class:`ScanError`
    (naming the slice by ``label(k)``) where a slice shows no wall.
    """
    n = len(geo)
    fits: list[CircleFit] = []
    smooth_px: list[float] = []
    for k in range(n):
        coarse = coarse_wall(geo[k])
        if coarse is None:
            raise ScanError(f"{label(k)}: no column wall found (no circular edge in the image)")
        # sigma 1 px; more only for very noisy images (estimated noise above 0.05), where
        # it trades some centre precision for finding the wall at all
        sigma_n = noise_sigma(geo[k])
        smooth = 1.0 if sigma_n <= 0.05 else float(min(sigma_n / 0.03, 2.5))
        fit = refine_circle(geo[k], *coarse, half_width_px=max(6.0, 0.05 * coarse[2]),
                            pick="outermost", smooth_px=smooth)
        smooth_px.append(smooth)
        if fit is None or fit.support < 0.6 or fit.rms_px > 1.5:
            detail = ("the circle leaves the image" if fit is None else
                      f"only {100 * fit.support:.0f}% of the circle has an edge, rms {fit.rms_px:.2f} px")
            raise ScanError(f"{label(k)}: no column wall found ({detail})")
        fits.append(fit)
        if progress is not None:
            progress("wall", k + 1, n)
    radii = np.array([f.r for f in fits])
    centres = np.array([[f.cy, f.cx] for f in fits])
    r_med, r_mad = _robust(radii)
    flags: list[list[str]] = [[] for _ in range(n)]
    r_tol = max(4.0 * r_mad, 0.5 + 0.002 * r_med)
    free_fits = list(fits)
    for k in range(n):
        if abs(radii[k] - r_med) > r_tol:
            flags[k].append("wall-radius")
        # the bore is one cylinder: with its radius known, the centre is fitted again alone
        refit = refine_circle(geo[k], fits[k].cy, fits[k].cx, r_med, half_width_px=4.0,
                              radius=r_med, pick="outermost", level=fits[k].level,
                              polarity=fits[k].polarity, smooth_px=smooth_px[k])
        if refit is not None and refit.support >= 0.5:
            fits[k] = refit
            centres[k] = (refit.cy, refit.cx)
        else:
            flags[k].append("wall-refit")
    rms = np.array([f.rms_px for f in fits])
    rms_med, rms_mad = _robust(rms)
    c_med = np.median(centres, axis=0)
    dev = np.hypot(*(centres - c_med).T)
    d_med, d_mad = _robust(dev)
    for k in range(n):
        if rms[k] > max(3.0 * rms_med, rms_med + 5 * rms_mad):
            flags[k].append("wall-residual")
        if fits[k].support < 0.8:
            flags[k].append("wall-partial")
        if dev[k] > max(d_med + 5.0 * d_mad, 3.0 + d_med):
            flags[k].append("wall-centre")
    c_ref = (float(c_med[0]), float(c_med[1]))
    return _Walls(fits=fits, free_fits=free_fits, centres=centres, flags=flags, r_med=r_med,
                  r_mad=r_mad, rms_med=rms_med, c_ref=c_ref)


def _find_tubes(geo: list[np.ndarray], walls: _Walls, shape: tuple[int, int], n_tubes: int,
                tube_r: float, *, tube_mm: float, where: str, register_rotation: bool,
                progress: ProgressFn | None) -> _Tubes:
    """Find ``n_tubes`` tubes of radius ``tube_r`` px; return their centres and the slice rotations.

    The candidates come from a ring template on the wall-aligned mean
    gradient and are kept by their edge coverage; the kept ones are fitted
    on every slice, which gives the per-slice rotation (when
    ``register_rotation``) and the consensus centres in the registered frame.
    Adds the tube and rotation flags to ``walls.flags``. Raises
    :class:`ScanError` (naming ``where``) when the count differs from ``n_tubes``.
    """
    n = len(geo)
    h, w = shape
    fits, centres, flags = walls.fits, walls.centres, walls.flags
    r_med, c_ref = walls.r_med, walls.c_ref

    tubes_ref: list[tuple[float, float]] = []
    tube_scores: list[float] = []
    rotations = np.zeros(n)
    tube_px = np.full((n, n_tubes, 2), np.nan)
    if n_tubes and 2 * tube_r >= 0.9 * r_med:
        raise ScanError(f"{where}: {n_tubes} tube(s) of {tube_mm:g} mm cannot fit the column "
                        f"(tube diameter {2 * tube_r:.0f} px against a wall radius of {r_med:.0f} px); "
                        "check --tube-mm / --column-mm")
    if 2 * tube_r < 0.9 * r_med:
        scale = 2 if tube_r >= 20 else 1  # keep the tube at least 10 px in radius
        acc = np.zeros((h // scale, w // scale), np.float64)
        for k in range(n):
            small = geo[k] if scale == 1 else cv2.resize(geo[k], (w // scale, h // scale),
                                                         interpolation=cv2.INTER_AREA)
            shift = (c_ref[1] - centres[k, 1]) / scale, (c_ref[0] - centres[k, 0]) / scale
            m = np.float32([[1, 0, shift[0]], [0, 1, shift[1]]])
            grad = gradient_magnitude(small, 1.0)
            acc += cv2.warpAffine(grad, m, (grad.shape[1], grad.shape[0]), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_REPLICATE)
        cands, _noise = find_tubes(acc / n, c_ref, r_med, tube_r, n_tubes + 6, scale=scale)
        # the same light smoothing as the wall fits had, so edge strengths compare
        geo_s = [cv2.GaussianBlur(g, (0, 0), 1.0) for g in geo]
        # score the candidates on up to 12 slices spread over the stack; then fit the
        # accepted tubes on every slice
        probe = np.unique(np.linspace(0, n - 1, min(n, 12)).round().astype(int))
        scored = []
        for cd in cands:
            cov, _ = _tube_coverage(geo_s, fits, centres, c_ref, cd.cy, cd.cx, tube_r, r_med, probe)
            scored.append((cov, cd, None))
        scored.sort(key=lambda t: -t[0])
        least = max(TUBE_COVERAGE_MIN, TUBE_COVERAGE_REL * (scored[0][0] if scored else 0.0))
        strong = [(cov, cd, pos) for cov, cd, pos in scored if cov >= least]
        listing = ", ".join(f"{100 * cov:.0f}%" for cov, _, _ in scored[:n_tubes + 1])
        if len(strong) < n_tubes:
            raise ScanError(
                f"{where}: expected {n_tubes} tube(s) of {tube_mm:g} mm, found {len(strong)} "
                f"(edge coverage of the best rings {listing}; a tube has >= "
                f"{100 * least:.0f}%); check --tubes / --tube-mm")
        if len(strong) > n_tubes:
            raise ScanError(
                f"{where}: expected {n_tubes} tube(s) of {tube_mm:g} mm, found {len(strong)} "
                f"tube-like rings (edge coverage "
                f"{', '.join(f'{100 * cov:.0f}%' for cov, _, _ in strong)}); check --tubes")
        tubes_ref = [(cd.cy, cd.cx) for _, cd, _ in strong]
        for i, (_, cd, _) in enumerate(strong):
            cov, tube_px[:, i] = _tube_coverage(geo_s, fits, centres, c_ref, cd.cy, cd.cx, tube_r,
                                                r_med, np.arange(n))
            tube_scores.append(cov)
    if n_tubes:
        ref_ang = np.array([math.atan2(ty - c_ref[0], tx - c_ref[1]) for ty, tx in tubes_ref])
        for k in range(n):
            for i in range(n_tubes):
                if not np.isfinite(tube_px[k, i, 0]):
                    flags[k].append(f"tube{i + 1}-fit")
            if register_rotation:
                ok = np.isfinite(tube_px[k, :, 0])
                if ok.any():
                    ang = np.arctan2(tube_px[k, ok, 0] - centres[k, 0], tube_px[k, ok, 1] - centres[k, 1])
                    d = _wrap(ang - ref_ang[ok])
                    rotations[k] = float(math.atan2(np.sin(d).mean(), np.cos(d).mean()))
        if register_rotation:
            rotations = _wrap(rotations - np.median(rotations))
            for k in range(n):
                if abs(rotations[k]) > math.radians(10):
                    flags[k].append("rotation")
        # consensus tube centres in the registered frame
        cons = []
        for i in range(n_tubes):
            pts = []
            for k in range(n):
                if not np.isfinite(tube_px[k, i, 0]):
                    continue
                vy, vx = tube_px[k, i, 0] - centres[k, 0], tube_px[k, i, 1] - centres[k, 1]
                c, s = math.cos(-rotations[k]), math.sin(-rotations[k])
                pts.append((c_ref[0] + s * vx + c * vy, c_ref[1] + c * vx - s * vy))
            cons.append(tuple(np.median(np.array(pts), axis=0)) if pts else tubes_ref[i])
        tubes_ref = [(float(a), float(b)) for a, b in cons]
        if progress is not None:
            progress("tubes", n, n)
    return _Tubes(centres_ref=tubes_ref, scores=tube_scores, rotations=rotations, px=tube_px)


def _segment_stack(secs: Sections, walls: _Walls, tubes: _Tubes, tube_r: float, pixel_mm: float,
                   label: Callable[[int], str], where: str, *, threshold: float | None,
                   solid: str, denoise_px: float, illumination_degree: int,
                   min_feature_mm: float, qa_delta: float, keep_qa: bool,
                   progress: ProgressFn | None) -> _Segmentation:
    """Register every slice and segment it inside the packing space; return the phase planes.

    Colour images are first projected to grey (weights from samples of the
    packing space); each slice is shifted onto ``walls.c_ref`` and turned by
    ``tubes.rotations``, then thresholded (:func:`segment_slice`). Returns
    the phases at the threshold and at threshold -+ ``qa_delta``, the
    per-slice records and, when ``keep_qa``, the QA grey images. Adds the
    ``one-phase`` flag to ``walls.flags``; raises :class:`ScanError` where no
    packing space is left or a slice cannot be segmented.
    """
    n = len(secs)
    shape = secs.shape
    h, w = shape
    fits, free_fits, centres, flags = walls.fits, walls.free_fits, walls.centres, walls.flags
    r_med, c_ref = walls.r_med, walls.c_ref
    tubes_ref, rotations, tube_px = tubes.centres_ref, tubes.rotations, tubes.px
    tubes_full = [(ty, tx, tube_r) for ty, tx in tubes_ref]

    pack, tube_mask = packing_masks(shape, c_ref, r_med, tubes_full)
    stats_mask, _ = packing_masks(shape, c_ref, r_med, tubes_full, margin_px=3.0)
    if not stats_mask.any():
        raise ScanError(f"{where}: no packing space left inside the wall and tubes")
    if secs.channels == 3:
        samples = []
        pick = np.linspace(0, n - 1, min(n, 8)).round().astype(int)
        rng = np.random.default_rng(0)
        for k in pick:
            sm, _ = packing_masks(shape, (centres[k, 0], centres[k, 1]), r_med,
                                  [(ty - c_ref[0] + centres[k, 0], tx - c_ref[1] + centres[k, 1], tube_r)
                                   for ty, tx in tubes_ref], margin_px=3.0)
            px = secs.images[k][sm]
            take = rng.choice(px.shape[0], size=min(px.shape[0], 4000), replace=False)
            samples.append(px[take])
        weights = colour_weights(np.concatenate(samples))
    else:
        weights = np.ones(1)
    min_area = max(1, int(round(math.pi / 4 * (min_feature_mm / pixel_mm) ** 2)))
    phase = np.empty((n, h, w), np.uint8)
    phase_minus = np.empty_like(phase)
    phase_plus = np.empty_like(phase)
    records: list[dict[str, Any]] = []
    qa_images: list[np.ndarray] = []
    for k in range(n):
        img = secs.images[k]
        grey = img if img.ndim == 2 else (img @ weights.astype(np.float32)).astype(np.float32)
        a = rotations[k]
        c, s = math.cos(a), math.sin(a)
        m = np.float64([[c, -s, centres[k, 1] - c * c_ref[1] + s * c_ref[0]],
                        [s, c, centres[k, 0] - s * c_ref[1] - c * c_ref[0]]])
        reg = cv2.warpAffine(grey, m, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                             borderMode=cv2.BORDER_REPLICATE)
        if solid == "dark":
            reg = np.float32(max(1.0, float(reg.max()))) - reg
        try:
            seg = segment_slice(reg, pack, stats_mask, threshold=threshold, denoise_px=denoise_px,
                                illumination_degree=illumination_degree, min_area_px=min_area,
                                delta_fraction=qa_delta)
        except ValueError as exc:
            raise ScanError(f"{label(k)}: cannot segment ({exc})") from None
        if seg.automatic and not (np.isfinite(seg.level_void) and np.isfinite(seg.level_solid)):
            flags[k].append("one-phase")
        phase[k] = phase_plane(seg.solid, pack, tube_mask)
        phase_minus[k] = phase_plane(seg.solid_minus, pack, tube_mask)
        phase_plus[k] = phase_plane(seg.solid_plus, pack, tube_mask)
        records.append({
            "index": k, "file": secs.names[k], "number": secs.numbers[k],
            "wall": fits[k].to_dict(), "wall_free_radius_px": free_fits[k].r,
            "rotation_deg": math.degrees(rotations[k]),
            "tubes_px": [[float(v) for v in p] if np.isfinite(p[0]) else None for p in tube_px[k]],
            "threshold": seg.threshold, "delta": seg.delta, "level_void": seg.level_void,
            "level_solid": seg.level_solid, "illumination_range": list(seg.illumination_range),
            "flags": flags[k]})
        if keep_qa:
            qa_images.append(np.clip(seg.corrected / max(seg.level_solid * 1.3, 1e-3) * 255, 0, 255)
                             .astype(np.uint8) if np.isfinite(seg.level_solid) else
                             np.clip(seg.corrected * 255, 0, 255).astype(np.uint8))
        if progress is not None:
            progress("segment", k + 1, n)

    return _Segmentation(phase=phase, phase_minus=phase_minus, phase_plus=phase_plus,
                         records=records, qa_images=qa_images, weights=weights)


def _provenance(secs: Sections, parameters: dict[str, Any], walls: _Walls, tubes: _Tubes,
                seg: _Segmentation, pixel_mm: float, tube_r: float) -> dict[str, Any]:
    """Return the scan's provenance: software, ``parameters``, input SHA-256s, wall, tubes,
    colour weights, threshold mode and the per-slice records (the threshold
    sensitivity is added once the bed exists)."""
    h, w = secs.shape
    provenance: dict[str, Any] = {
        "software": "bedscan", "version": __version__, "command": "scan",
        "parameters": parameters,
        "inputs": [{"file": nm, "number": int(num), "sha256": dg}
                   for nm, num, dg in zip(secs.names, secs.numbers, secs.sha256)],
        "image_shape": [h, w], "pixel_mm": pixel_mm,
        "wall": {"radius_px": walls.r_med, "radius_mad_px": walls.r_mad, "centre_px": list(walls.c_ref),
                 "rms_px_median": walls.rms_med},
        "tubes": [{"cy_px": ty, "cx_px": tx, "r_px": tube_r, "score": sc}
                  for (ty, tx), sc in zip(tubes.centres_ref, tubes.scores)],
        "colour_weights": [float(v) for v in seg.weights],
        "threshold_mode": "automatic (midpoint of phase levels)" if parameters["threshold"] is None else "manual",
        "slices": seg.records,
    }
    return provenance


def _tube_coverage(geo: list[np.ndarray], fits: list[CircleFit], centres: np.ndarray,
                   c_ref: tuple[float, float], cy: float, cx: float, tube_r: float,
                   wall_r: float, slices: np.ndarray) -> tuple[float, np.ndarray]:
    """Fit a candidate tube on every slice; return its mean edge coverage and its centres.

    On each slice the ring of known radius is refined (centre only) near the
    candidate; the slice's coverage is the share of the ring with an edge of
    the sign opposite to the wall's at the fitted radius, at least 0.4 times as strong as
    that slice's wall edge (0 where the fit fails). Centres are NaN there and
    on slices not in ``slices``.
    """
    pos = np.full((len(geo), 2), np.nan)
    cov = np.zeros(len(geo))
    # tubes and column are of one material: seen from the packing, the tube's edge steps
    # the same way as the wall's, so going outwards across it the sign is the wall's opposite
    # (an upright pellet of about the tube's size has the wall's sign and never counts)
    pol = -1.0 if float(np.median([f.polarity for f in fits])) > 0 else 1.0
    for k in slices:
        g = geo[k]
        sy, sx = cy - c_ref[0] + centres[k, 0], cx - c_ref[1] + centres[k, 1]
        f = refine_circle(g, sy, sx, tube_r, half_width_px=3.5, radius=tube_r, n_angles=180,
                          passes=2, polarity=pol)
        if f is None or f.support < 0.5 or f.rms_px > 1.5 or \
                math.hypot(f.cy - sy, f.cx - sx) > max(3.0, 0.02 * wall_r):
            continue
        cov[k], _ = ring_coverage(g, f.cy, f.cx, tube_r, 0.4 * fits[k].strength, polarity=pol)
        pos[k] = (f.cy, f.cx)
    return float(cov[slices].mean()), pos


def _sensitivity(bed: Bed, minus: np.ndarray, plus: np.ndarray, delta: float
                 ) -> tuple[dict[str, Any], dict[str, list[float]]]:
    """Bulk voidage at the threshold and at threshold -+ delta (None if no bulk slices),
    and the slice voidages at -+ delta."""
    out: dict[str, Any] = {"delta_fraction_of_contrast": delta}
    per: dict[str, list[float]] = {}
    for key, ph in (("", None), ("_minus", minus), ("_plus", plus)):
        b = bed if ph is None else bed.replace(phase=ph)
        if ph is not None:
            per[f"slice_voidage{key}"] = [float(v) for v in slice_voidage(b).voidage]
        try:
            out[f"bulk_voidage{key}"] = float(bulk_voidage(b).voidage)
        except BedError as exc:
            out[f"bulk_voidage{key}"] = None
            out["note"] = str(exc)
    return out, per
