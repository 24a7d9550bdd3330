"""What a new user meets at the command line: short stacks, beds too big, failures part-way.

* an 8-section stack (8 mm of 8.6 mm pellets) cut from the shipped truth bed:
  ``metrics --json`` and ``compare`` exit 0 with slice and radial voidage and
  the bulk value unavailable, with the reason;
* a 5 m column: refused in a fresh process before anything is allocated,
  one line with the estimate, exit 2, nothing written;
* the estimate heads the progress display of a run;
* a command that fails after writing part of its output leaves nothing new.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import bedscan
from bedscan.cli import main
from compare import BedscanError, data_dir, read_bed, write_bed

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def short_stack(tmp_path_factory) -> Path:
    bed = read_bed(data_dir() / "samples" / "TA1_synthetic_truth.tif")
    short = bed.replace(phase=np.ascontiguousarray(bed.phase[20:28]), labels=None, particles=None,
                        source="measured")
    return write_bed(tmp_path_factory.mktemp("short") / "short.tif", short)


def test_metrics_json_of_an_eight_section_stack(short_stack, capsys):
    assert main(["metrics", str(short_stack), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bulk_voidage"] is None and out["bulk"]["voidage"] is None
    assert out["bulk_unavailable"].startswith("no bulk slices: bed surface at 8 mm")
    assert len(out["slice"]["voidage"]) == 8 and all(0 < v < 1 for v in out["slice"]["voidage"])
    assert out["radial"]["slices_mode"] == "all" and out["radial"]["n_slices"] == 8
    assert len(out["radial"]["voidage"]) == 50 and out["radial"]["note"]
    # the human table says the same
    assert main(["metrics", str(short_stack)]) == 0
    text = capsys.readouterr().out
    assert "bulk voidage   unavailable: no bulk slices" in text and "slice voidage  8 slices" in text


def test_compare_of_an_eight_section_stack(short_stack, tmp_path, capsys):
    predicted = data_dir() / "samples" / "tiny_bed.tif"
    assert main(["compare", "--measured", str(short_stack), "--predicted", str(predicted),
                 "--out", str(tmp_path / "report")]) == 0
    text = capsys.readouterr().out
    assert "bulk voidage unavailable" in text and "radial MAE 0." in text
    assert "error unavailable" in text
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert summary["measured"]["bulk"]["voidage"] is None
    assert "no bulk slices" in summary["measured"]["bulk"]["unavailable"]


def test_five_metre_column_refused_at_once(tmp_path):
    out = tmp_path / "big.tif"
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "bedscan", "simulate",
                           str(data_dir() / "beds" / "TA1.toml"), "--out", str(out),
                           "--set", "column.diameter_mm=5000"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    wall = time.monotonic() - t0
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("bedscan simulate: error: ") and "TA1.toml" in lines[0]
    assert "needs about 130." in lines[0] and "GiB of memory" in lines[0] and "--no-memory-check" in lines[0]
    assert proc.stdout == "" and list(tmp_path.iterdir()) == []
    print(f"refused in {wall:.2f} s (process start and imports included)")


def test_estimate_heads_the_progress_display(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "small"\n[column]\ndiameter_mm = 16.0\nfill_height_mm = 9.0\n'
                    '[particle]\nshape = "cylinder"\ndiameter_mm = 4.0\n'
                    '[lattice]\nvoxels_per_dp = 8\n[pour]\nbatch_size = 10\n')
    assert main(["simulate", str(spec), "--out", str(tmp_path / "b.tif"), "--no-memory-check"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("small: about ") and "GiB of memory, roughly" in err[0]


def test_a_failure_after_writing_removes_what_the_command_wrote(tmp_path, monkeypatch):
    def render_then_fail(bed, out_dir, **kwargs):
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        (Path(out_dir) / "section_0001.jpg").write_bytes(b"written")
        (Path(out_dir) / "sub").mkdir()
        (Path(out_dir) / "sub" / "x.png").write_bytes(b"written")
        raise BedscanError(f"{out_dir}: failed late")

    monkeypatch.setattr(bedscan, "render", render_then_fail)
    bed = write_bed(tmp_path / "bed.tif", read_bed(data_dir() / "samples" / "tiny_bed.tif"))
    fresh = tmp_path / "fresh"
    assert main(["render", str(bed), "--out", str(fresh), "--quiet"]) == 2
    assert not fresh.exists()
    existing = tmp_path / "existing"
    existing.mkdir()
    (existing / "old.jpg").write_bytes(b"old")
    assert main(["render", str(bed), "--out", str(existing), "--quiet"]) == 2
    assert sorted(p.name for p in existing.rglob("*")) == ["old.jpg"]
    assert (existing / "old.jpg").read_bytes() == b"old"
