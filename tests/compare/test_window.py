"""The paper's measurement window: the same window and end exclusions for a
sliced stack and for a taller simulated bed."""

import numpy as np
import pytest

from compare import PAPER_WINDOW_MM, Bed, BedError, bulk_voidage, compare_beds


def _stack(n_slices, void_below, void_above, split_mm=50.0, seed=0):
    """1 mm slices of a 20 mm disc; voidage ``void_below`` under ``split_mm``, then ``void_above``."""
    gen = np.random.default_rng(seed)
    n = 80
    c = (np.arange(n) + 0.5) * 0.25
    yy, xx = np.meshgrid(c, c, indexing="ij")
    outside = np.hypot(yy - 10.0, xx - 10.0) > 10.0
    phase = np.empty((n_slices, n, n), np.uint8)
    for k in range(n_slices):
        e = void_below if k + 0.5 < split_mm else void_above
        phase[k] = (gen.random((n, n)) >= e).astype(np.uint8)
    phase[:, outside] = 2
    return Bed(phase, spacing_mm=(1.0, 0.25, 0.25), axis_yx_mm=(10.0, 10.0), radius_mm=10.0,
               particle_diameter_mm=2.0, source="digicgp")


def test_window_measures_only_the_sliced_height_with_the_same_exclusions():
    tall = _stack(62, 0.35, 0.60)          # a simulated bed taller than the 50 mm window
    whole = bulk_voidage(tall)
    win = bulk_voidage(tall, window_mm=PAPER_WINDOW_MM)
    assert PAPER_WINDOW_MM == 50.0
    # window: slice centres 2.5 ... 47.5 mm inside [2, 48] mm, all at voidage about 0.35
    assert win.z_range_mm == (2.0, 48.0) and win.n_slices == 46
    assert win.surface_mm == 50.0 and win.surface_rule.startswith("window 50 mm")
    assert win.voidage == pytest.approx(0.35, abs=0.01)
    assert whole.voidage > win.voidage + 0.03     # the loose top counts without the window
    # a sliced stack of exactly the window: the window changes nothing
    sliced = _stack(50, 0.35, 0.60).replace(source="measured")
    assert bulk_voidage(sliced, window_mm=50.0).voidage == bulk_voidage(sliced).voidage
    with pytest.raises(BedError, match="window_mm must be a positive number"):
        bulk_voidage(tall, window_mm=0.0)


def test_compare_applies_the_window_to_measured_and_predicted_alike():
    sliced = _stack(50, 0.35, 0.60, seed=1).replace(source="measured")
    tall = _stack(62, 0.35, 0.60, seed=2)
    c = compare_beds(sliced, [tall], n_rings=10, window_mm=50.0)
    g = c.group("digicgp")
    assert c.parameters["window_mm"] == 50.0 and "50 mm" in c.parameters["window"]
    assert abs(g.errors.bulk_percent_error) < 3.0
    c0 = compare_beds(sliced, [tall], n_rings=10)
    assert c0.group("digicgp").errors.bulk_percent_error > 8.0
