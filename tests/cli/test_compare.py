"""``bedscan compare`` through the CLI entry point."""

import json

import pytest

from bedscan.cli import main
from compare import write_bed
from tests.compare.beds import sphere_bed


@pytest.fixture(scope="module")
def bed_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("beds")
    paths = {}
    for name, seed, source in [("m", 0, "measured"), ("c1", 1, "digicgp"), ("c2", 2, "digicgp"),
                               ("p1", 3, "digipac")]:
        paths[name] = write_bed(d / f"{name}.tif", sphere_bed(seed, source=source))
    return paths


def test_compare_writes_report(bed_files, tmp_path, capsys):
    out = tmp_path / "rep"
    rc = main(["compare", "--measured", str(bed_files["m"]), "--predicted", str(bed_files["c1"]),
               str(bed_files["c2"]), str(bed_files["p1"]), "--out", str(out), "--rings", "20"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "digicgp (n=2)" in text and "digipac (n=1)" in text
    assert f"report: {out / 'report.html'}" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_rings"] == 20 and summary["radial_slices"] == "bulk"
    assert [b["label"] for b in summary["groups"]["digicgp"]["beds"]] == [str(bed_files["c1"]),
                                                                          str(bed_files["c2"])]
    assert summary["measured"]["bed"]["label"] == str(bed_files["m"])


def test_compare_bad_input_is_one_line(bed_files, tmp_path, capsys):
    rc = main(["compare", "--measured", str(tmp_path / "missing.tif"), "--predicted",
               str(bed_files["c1"]), "--out", str(tmp_path / "r")])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.tif" in err[0] and err[0].startswith("bedscan compare: error:")
    (tmp_path / "not_a_bed.tif").write_bytes(b"hello")
    rc = main(["compare", "--measured", str(bed_files["m"]), "--predicted",
               str(tmp_path / "not_a_bed.tif"), "--out", str(tmp_path / "r")])
    assert rc == 2
    assert "not_a_bed.tif" in capsys.readouterr().err
    rc = main(["compare", "--measured", str(bed_files["m"]), "--predicted", str(bed_files["c1"]),
               "--out", str(tmp_path / "r"), "--reference", "XX9"])
    assert rc == 2
    assert "XX9" in capsys.readouterr().err
