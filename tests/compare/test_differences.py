"""Bed-to-bed differences, the common-shift bound and leave-one-out judging, by hand."""

import pytest

from compare._differences import bed_differences, best_common_shift, leave_one_out_rows

TABLE1 = {"TA1": {"measured": 0.409, "digicgp": 0.422}, "TA2": {"measured": 0.348, "digicgp": 0.362},
          "OA1": {"measured": 0.359, "digicgp": 0.371}, "OA2": {"measured": 0.359, "digicgp": 0.370}}


def test_differences_of_the_paper_and_ours():
    ours = {"TA1": (0.409, 0.004, 4), "OA1": (0.397, 0.003, 4), "TA2": (0.376, 0.002, 4),
            "OA2": (0.380, 0.003, 4)}
    rows = {r["pair"]: r for r in bed_differences(ours, TABLE1)}
    assert list(rows) == ["TA1 - OA1", "TA2 - OA2", "TA1 - TA2", "OA1 - OA2"]
    r = rows["TA1 - OA1"]
    assert r["measured"] == pytest.approx(0.050) and r["paper_digicgp"] == pytest.approx(0.051)
    assert r["ours"] == pytest.approx(0.012)
    assert r["ours_se"] == pytest.approx((0.004 ** 2 / 4 + 0.003 ** 2 / 4) ** 0.5)
    # |0.012 - 0.050| = 0.038 > 0.03 (0.409 + 0.359) = 0.023: no common shift rescues both
    assert not r["shift_ok"] and not r["passed"] and r["target"] == "at least +0.030"
    assert rows["TA2 - OA2"]["passed"] is True                  # -0.004: negative, as measured
    assert rows["OA1 - OA2"]["shift_ok"]                        # 0.017 <= 0.03 * 0.718 = 0.0215
    assert not rows["TA1 - TA2"]["shift_ok"]                    # |0.033 - 0.061| > 0.0227
    assert "passed" not in rows["TA1 - TA2"]
    # one repeat: no standard error (not zero)
    one = bed_differences({"TA1": (0.409, float("nan"), 1), "OA1": (0.397, float("nan"), 1)}, TABLE1)
    assert one[0]["ours_se"] != one[0]["ours_se"]
    # a pair with a missing bed is left out
    assert [r["pair"] for r in bed_differences({"TA1": ours["TA1"], "OA1": ours["OA1"]}, TABLE1)] \
        == ["TA1 - OA1"]


def test_best_common_shift_is_the_minimax():
    # two beds 0.02 too loose and 0.02 too dense relative to each other
    ours = {"A": 0.42, "B": 0.38}
    meas = {"A": 0.40, "B": 0.40}
    s, worst = best_common_shift(ours, meas)
    assert s == pytest.approx(0.0, abs=1e-9) and worst == pytest.approx(5.0, abs=1e-6)
    # the paper's DigiCGP: one common offset of about -0.0125 leaves under 0.5 %
    paper = {k: v["digicgp"] for k, v in TABLE1.items()}
    s, worst = best_common_shift(paper, {k: v["measured"] for k, v in TABLE1.items()})
    assert -0.014 < s < -0.011 and worst < 0.5
    # the engine's figures of the earlier validation: no shift reaches 3 %
    old = {"TA1": 0.4088, "TA2": 0.3763, "OA1": 0.3970, "OA2": 0.3697}
    assert best_common_shift(old, {k: v["measured"] for k, v in TABLE1.items()})[1] > 4.0


def test_leave_one_out_is_judged_on_the_packed_value_where_there_is_one():
    rows = leave_one_out_rows([
        {"left_out": "TA1", "percent_error": 1.0, "simulated_percent_error": 4.0},
        {"left_out": "OA1", "percent_error": -2.5},
    ])
    assert rows[0]["judged_percent_error"] == 4.0 and not rows[0]["passed"]
    assert rows[0]["judged_on"] == "packed at the fit"
    assert rows[1]["judged_percent_error"] == -2.5 and rows[1]["passed"]
    assert rows[1]["judged_on"] == "response surface"


def test_sensitivity_rows_put_the_shipped_spec_among_its_variants():
    from types import SimpleNamespace

    from compare._validation_report import _sensitivity_label, _sensitivity_rows

    spec = {"particle": {"diameter_mm": 8.6, "length_mm": 8.6},
            "tubes": [{"radial_mm": 15.0}, {"radial_mm": 15.0}, {"radial_mm": 15.0}]}
    rows = [{"bed": "TA1", "parameter": p, "value": v, "mean": 0.4, "sd": 0.0, "n": 2,
             "measured": 0.409}
            for p, v in (("particle.length_mm", 12.9), ("particle.length_mm", 10.75),
                         ("tubes.radial_mm", 11.0), ("tubes.radial_mm", 13.0))]
    result = SimpleNamespace(beds=[SimpleNamespace(name="TA1", spec=spec)], sensitivity=rows)
    got = [(p, v, r is None) for _, p, v, r in _sensitivity_rows(result)]
    assert got == [("particle.length_mm", 8.6, True), ("particle.length_mm", 10.75, False),
                   ("particle.length_mm", 12.9, False), ("tubes.radial_mm", 11.0, False),
                   ("tubes.radial_mm", 13.0, False), ("tubes.radial_mm", 15.0, True)]
    assert _sensitivity_label("particle.length_mm", 12.9, spec) == ("pellet L/D", "1.5 (12.9 mm)")
    assert _sensitivity_label("tubes.radial_mm", 11.0, spec) == ("tube circle radius", "11 mm")
    # tubes on different circles: no single shipped radius to show
    spec2 = {**spec, "tubes": [{"radial_mm": 15.0}, {"radial_mm": 12.0}]}
    result2 = SimpleNamespace(beds=[SimpleNamespace(name="TA1", spec=spec2)], sensitivity=rows[2:])
    assert [v for _, _, v, _ in _sensitivity_rows(result2)] == [11.0, 13.0]
