"""A stack shorter than the bulk exclusions (about two particle diameters).

Slice voidage and the radial profile over every section are still reported;
the bulk value is marked unavailable with the reason, in the metrics, in a
comparison and in its report: a result, not an exception.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from compare import (BedError, bed_metrics, bulk_voidage, compare_beds, radial_voidage,
                     slice_voidage, write_report)
from tests import naive
from tests.compare.beds import sphere_bed


@pytest.fixture(scope="module")
def short():
    """The bottom 3 mm (6 sections of 0.5 mm) of a bed of 2 mm spheres: under 2 dp."""
    full = sphere_bed(4, source="measured")
    return full.replace(phase=np.ascontiguousarray(full.phase[:6]))


def test_bulk_raises_by_default_and_reports_when_asked(short):
    with pytest.raises(BedError, match="no bulk slices"):
        bulk_voidage(short)
    bulk = bulk_voidage(short, empty="report")
    assert not bulk.available and "no bulk slices" in bulk.unavailable
    assert math.isnan(bulk.voidage) and bulk.n_slices == 0 and bulk.slices.size == 0
    assert bulk.surface_mm == 3.0 and bulk.surface_rule == "stack top"
    assert bulk_voidage(sphere_bed(4), empty="report").available


def test_radial_profile_over_every_section_with_the_reason(short):
    radial = radial_voidage(short, 10)
    assert radial.slices_mode == "all" and radial.n_slices == 6
    assert "no bulk slices" in radial.note
    every = radial_voidage(short, 10, slices="all")
    np.testing.assert_array_equal(radial.voidage, every.voidage)
    assert every.note == ""
    # against the slow supersampled reference over all six sections
    slow = naive.radial_voidage(short.phase, short.spacing_mm, short.axis_yx_mm, short.radius_mm,
                                10, samples=8)
    np.testing.assert_allclose(radial.voidage, slow, atol=0.01)
    # the slice voidage of every section is there
    sv = slice_voidage(short)
    assert sv.voidage.shape == (6,) and np.isfinite(sv.voidage).all()


def test_metrics_mark_bulk_unavailable(short):
    out = bed_metrics(short, 10)
    text = json.dumps(out, allow_nan=False)          # NaN travels as null
    back = json.loads(text)
    assert back["bulk_voidage"] is None and back["bulk"]["voidage"] is None
    assert "no bulk slices" in back["bulk_unavailable"]
    assert back["bulk"]["unavailable"] == back["bulk_unavailable"]
    assert len(back["slice"]["voidage"]) == 6 and all(v is not None for v in back["slice"]["voidage"])
    assert back["radial"]["slices_mode"] == "all" and back["radial"]["n_slices"] == 6
    assert sum(v is not None for v in back["radial"]["voidage"]) >= 8
    full = bed_metrics(sphere_bed(4), 10)
    assert full["bulk_unavailable"] is None and full["bulk_voidage"] > 0


def test_comparison_and_report_of_a_short_measured_stack(short, tmp_path):
    predicted = [sphere_bed(s, source="digicgp") for s in (1, 2)]
    c = compare_beds(short, predicted, n_rings=10)
    assert not c.measured.bulk.available
    g = c.group("digicgp")
    assert math.isnan(g.errors.bulk_percent_error) and math.isfinite(g.bulk_mean)
    assert math.isfinite(g.errors.radial_mae) and g.errors.radial_n_rings >= 8
    assert any("bulk voidage unavailable" in w and "measured" in w for w in c.warnings)
    files = write_report(c, tmp_path / "report", reference=None)
    page = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", files.html.read_text(encoding="utf-8"))
    assert "bulk voidage unavailable" in page
    assert not re.search(r"\bnan\b", page, re.IGNORECASE), "a NaN printed in the report"
    summary = json.loads(files.summary_json.read_text())
    assert summary["measured"]["bulk"]["voidage"] is None
