"""The report's slice panels draw every column at the same scale.

A scanned bed keeps a wide frame of photograph around its column; a
simulated bed has almost none. Drawn at their full image extents the
measured column looked smaller than the predicted one; every panel now shows
the same square in mm about its own column axis.
"""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from compare import compare_beds
from compare._plots import plot_slices, slice_half_width_mm
from tests.compare.beds import sphere_bed


def _column_widths_px(png: bytes, n_panels: int) -> list[int]:
    """Per panel, the widest run of non-white pixels across the panel's rows (the column)."""
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    h, w, _ = rgb.shape
    coloured = (rgb < 245).any(axis=2)
    # the panels sit side by side between 2 % and 98 % of the width (subplots_adjust)
    edges = np.linspace(0.02 * w, 0.98 * w, n_panels + 1).astype(int)
    rows = slice(int(0.2 * h), int(0.8 * h))
    widths = []
    for a, b in zip(edges[:-1], edges[1:]):
        panel = coloured[rows, a:b]
        widths.append(int(max(np.ptp(np.flatnonzero(r)) + 1 if r.any() else 0 for r in panel)))
    return widths


def test_framed_measured_and_tight_predicted_columns_are_drawn_the_same_size():
    # measured: a 9.5 mm column in a 40 x 40 mm photograph frame (128 px of 0.3125 mm)
    measured = sphere_bed(0, shape=(24, 128, 128), source="measured")
    # predicted: the same column in a tight 20 x 20 mm image
    predicted = sphere_bed(1, shape=(24, 64, 64), source="digicgp")
    assert measured.shape[1] * measured.spacing_mm[1] > 1.9 * predicted.shape[1] * predicted.spacing_mm[1]
    c = compare_beds(measured, [predicted], n_rings=10)
    widths = _column_widths_px(plot_slices(c), 2)
    assert min(widths) > 100, widths                       # a column, not a speck
    assert abs(widths[0] - widths[1]) <= 0.02 * widths[1], widths
    assert slice_half_width_mm([measured, predicted]) == 1.12 * 9.5


def test_different_columns_keep_their_true_sizes():
    small = sphere_bed(2, radius_mm=6.0, source="digicgp")
    big = sphere_bed(3, source="measured")                # 9.5 mm
    c = compare_beds(big, [small], n_rings=10)
    widths = _column_widths_px(plot_slices(c), 2)
    assert abs(widths[1] / widths[0] - 6.0 / 9.5) < 0.03, widths
