"""compare.validation_from_beds on synthetic beds: no packing, every number recomputed here."""

import json

import numpy as np
import pandas as pd
import pytest

from compare import (BedRepeats, ValidationError, bulk_voidage, dixon_1988_spheres, percent_error,
                     validation_from_beds, write_validation)
from compare._validation_report import table1_frame
from tests.compare.beds import sphere_bed

SPEC = {"particle": {"shape": "sphere", "diameter_mm": 2.0, "length_mm": None},
        "column": {"diameter_mm": 19.0}, "lattice": {"voxels_per_dp": 6.4},
        "tubes": [{"radial_mm": 4.0, "angle_deg": 0.0, "diameter_mm": 2.0}]}


def _beds(source, seeds):
    return [sphere_bed(s, source=source) for s in seeds]


@pytest.fixture(scope="module")
def beds():
    return {"digipac": _beds("digipac", (1, 2)), "digicgp": _beds("digicgp", (3, 4)),
            "fine": _beds("digicgp", (5, 6))}


@pytest.fixture(scope="module")
def result(beds):
    ta1 = BedRepeats("TA1", SPEC, {"digipac": beds["digipac"], "digicgp": beds["digicgp"]})
    plain = BedRepeats("plain_spheres", dict(SPEC, tubes=[]),
                       {"digipac": beds["digipac"], "digicgp": beds["digicgp"]})
    return validation_from_beds([ta1], [plain], resolution_bed="TA1",
                                resolution={6.4: beds["digicgp"], 8.0: beds["fine"]},
                                resolution_voxels_per_dp=6.4, n_rings=20,
                                parameters={"repeats": 2, "seed_rule": "seeds 1..6 of sphere_bed"})


def test_table1_is_the_repeats_mean_sd_and_percent_error(result, beds):
    row = table1_frame(result).iloc[0]
    for alg in ("digipac", "digicgp"):
        bulk = np.array([bulk_voidage(b).voidage for b in beds[alg]])
        assert row[f"ours_{alg}_n"] == 2
        assert row[f"ours_{alg}_mean"] == pytest.approx(bulk.mean(), abs=1e-12)
        assert row[f"ours_{alg}_sd"] == pytest.approx(bulk.std(ddof=1), abs=1e-12)
        assert row[f"ours_{alg}_percent_error"] == pytest.approx(100 * (bulk.mean() - 0.409) / 0.409)
    assert row["dt_over_dp"] == pytest.approx(9.5) and row["n_tubes"] == 1


def test_targets_are_judged_on_the_numbers(result):
    b = result.beds[0]
    cgp, pac = b.group("digicgp"), b.group("digipac")
    t = {x.name: x for x in b.targets}
    assert len(t) == 5  # TA1 has three tubes in Table 1: the wall and tube targets apply
    err = percent_error(cgp.bulk_mean, 0.409)
    assert t["DigiCGP bulk voidage within 3 % of measured"].passed == (abs(err) <= 3.0)
    assert t["DigiPac above DigiCGP"].passed == (pac.bulk_mean > cgp.bulk_mean)
    assert t["DigiCGP tube peak >= bulk + 0.1"].passed == (cgp.tube_peak.voidage >= cgp.bulk_mean + 0.1)


def test_plain_resolution_and_parameters(result, beds, tmp_path):
    (plain,) = result.plain
    assert plain.shape == "sphere" and plain.orientation == {}
    assert plain.correlations["Dixon (1988), spheres"] == pytest.approx(dixon_1988_spheres(9.5))
    pts = {p.voxels_per_dp: p for p in result.resolution}
    fine = tuple(bulk_voidage(b).voidage for b in beds["fine"])
    assert pts[8.0].bulk == pytest.approx(fine, abs=0) and pts[8.0].sd == pytest.approx(np.std(fine, ddof=1))
    assert result.default_voxels_per_dp == 6.4
    files = write_validation(result, tmp_path)
    doc = json.loads(files["summary"].read_text())
    assert doc["parameters"]["seed_rule"] == "seeds 1..6 of sphere_bed"
    assert doc["parameters"]["n_rings"] == 20 and doc["parameters"]["targets"]["cgp_percent"] == 3.0
    assert len(pd.read_csv(files["radial"])) == 2 * 20
    html = files["html"].read_text()
    # the bed's five targets and the plain tube's: within 0.02 of the nearer correlation
    assert html.count(">PASS<") + html.count(">FAIL<") == 6
    (pt,) = [t for t in result.targets if t.bed == plain.name]
    ours = plain.comparison.group("digicgp").bulk_mean
    nearer = min(plain.correlations["Dixon (1988), spheres"],
                 plain.correlations["Benyahia & O'Neill (2005), spheres"], key=lambda v: abs(v - ours))
    assert pt.passed == (abs(ours - nearer) <= 0.02)


def test_bad_inputs(beds):
    with pytest.raises(ValidationError, match="not one of the paper's beds"):
        validation_from_beds([BedRepeats("XY9", SPEC, {"digicgp": beds["digicgp"]})])
    with pytest.raises(ValidationError, match="nothing to validate"):
        validation_from_beds()
    with pytest.raises(ValidationError, match="resolution_bed"):
        validation_from_beds(resolution={8.0: beds["fine"]})
