"""bedscan render --style: named and random looks, and an unknown name refused."""

import json

import pytest

from bedscan import procedural_bed
from bedscan.cli import main
from compare import write_bed


@pytest.fixture(scope="module")
def bed_file(tmp_path_factory):
    root = tmp_path_factory.mktemp("bed")
    bed = procedural_bed(height_mm=2, pixel_mm=0.5, rng=0)
    write_bed(root / "bed.tif", bed)
    return root / "bed.tif", bed.shape[0]


def test_unknown_style_one_line_exit_2_nothing_written(bed_file, tmp_path, capsys):
    path, _ = bed_file
    out = tmp_path / "out"
    rc = main(["render", str(path), "--out", str(out), "--style", "NOPE", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "'NOPE'" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("style,recorded", [("white-pvc", "white-pvc"), ("random", "random-4")])
def test_style_flag_reaches_the_renderer(bed_file, tmp_path, capsys, style, recorded):
    path, n_z = bed_file
    out = tmp_path / "out"
    rc = main(["render", str(path), "--out", str(out), "--style", style, "--seed", "4",
               "--image-px", "96", "--format", "png", "--quiet"])
    assert rc == 0
    assert f"style {recorded}" in capsys.readouterr().out
    params = json.loads((out / "truth.json").read_text())["parameters"]
    assert params["style"] == recorded and params["style_parameters"]["image_px"] == 96
    assert len(list(out.glob("section_*.png"))) == n_z


def test_help_lists_the_styles(capsys):
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in ("default", "white-pvc", "empty-tubes", "random"):
        assert name in text
