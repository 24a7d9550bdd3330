"""Every named render style, and a fixed set of random styles, rendered then scanned.

Short stacks keep the suite quick (6 sections 4 mm apart, in each style's own
frame: 512 x 512, 1024 x 1024 for ``off-centre-1024``);
``benchmarks/bench_scan_styles.py`` runs the full-size frames and 100 random
styles. Each scan is held to ``scan_figures.TARGETS``; a random style may
instead be refused (one-line ScanError) or flagged (confidence ``low``), but
never silently wrong.
"""

import pytest

from bedscan import STYLES, ScanError, procedural_bed, render, scan

from .scan_figures import misses, scan_figures

SLICES, SLICE_MM = 6, 4.0


@pytest.fixture(scope="module")
def beds():
    h = SLICES * SLICE_MM
    return {"TA1": procedural_bed(height_mm=h, slice_mm=SLICE_MM, pixel_mm=0.45, rng=2),
            "OA2": procedural_bed(height_mm=h, slice_mm=SLICE_MM, pixel_mm=0.45, particle_mm=5.3,
                                  n_tubes=1, rng=3)}


def _run(bed, tmp_path, style, seed):
    drawn = render(bed, tmp_path, rng=seed, style=style)
    measured = scan(tmp_path, particle_mm=bed.particle_diameter_mm, slice_mm=SLICE_MM,
                    n_tubes=len(bed.inserts_mm))
    return drawn, measured


@pytest.mark.parametrize("bed_name", ["TA1", "OA2"])
@pytest.mark.parametrize("style", list(STYLES))
def test_named_style_meets_the_targets(beds, tmp_path, style, bed_name):
    bed = beds[bed_name]
    drawn, measured = _run(bed, tmp_path, style, list(STYLES).index(style))
    fig = scan_figures(bed, drawn, measured)
    assert not misses(fig), fig
    assert len(measured.inserts_mm) == len(bed.inserts_mm)
    want = "dark" if style in ("clear-resin", "dark-pellets") else "bright"
    assert measured.provenance["solid"]["pellets"] == want


@pytest.mark.parametrize("seed", range(20))
def test_random_style_is_right_or_says_so(beds, tmp_path, seed):
    bed = beds["TA1" if seed % 2 == 0 else "OA2"]
    try:
        drawn, measured = _run(bed, tmp_path, "random", seed)
    except ScanError as exc:
        assert "\n" not in str(exc) and str(exc)
        return
    fig = scan_figures(bed, drawn, measured)
    if misses(fig):
        assert measured.provenance["confidence"]["level"] == "low", (fig, measured.provenance["confidence"])
