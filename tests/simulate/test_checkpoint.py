"""Checkpoint and resume: a run killed with SIGKILL resumes to the uninterrupted bed."""

import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bedscan.cli import main
from compare import read_bed, write_bed
from simulate import CheckpointError, pack, repeat_seeds, spec_from_dict
from tests.interrupt_points import after_checkpoints, start_held

SPEC = {"name": "ckpt", "column": {"diameter_mm": 30.0, "fill_height_mm": 16.0},
        "particle": {"shape": "cylinder", "diameter_mm": 4.0},
        "lattice": {"voxels_per_dp": 8}, "pour": {"batch_size": 10}}

CHILD = """
import json, sys
from simulate import pack, spec_from_dict
spec = spec_from_dict(json.loads(sys.argv[1]))
print("started", flush=True)
pack(spec, rng=7, checkpoint=sys.argv[2], checkpoint_every_s=0.0)
print("finished", flush=True)
"""


def _same(a, b):
    assert np.array_equal(a.phase, b.phase)
    assert np.array_equal(a.labels, b.labels)
    pd.testing.assert_frame_equal(a.particles, b.particles, check_exact=True)
    assert a.provenance == b.provenance


def test_sigkill_then_resume_gives_the_uninterrupted_bed(tmp_path):
    spec = spec_from_dict(SPEC)
    reference = pack(spec, rng=7)                       # also compiles / loads the kernels
    ck = tmp_path / "run.ckpt.npz"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    # the child waits once its third checkpoint is in place; only then is it killed
    child, announced = start_held(after_checkpoints(3), CHILD, [json.dumps(SPEC), ck], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        if announced:
            child.send_signal(signal.SIGKILL)
        out, _ = child.communicate(timeout=120)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert announced == "checkpoint 3 written", out.decode(errors="replace")[-2000:]
    assert child.returncode == -signal.SIGKILL
    assert ck.exists()
    with np.load(ck) as data:
        n_at_kill = int(data["ctrl"][0])
        assert int(data["ctrl"][5]) >= 1                 # a batch was poured before the kill
    assert 0 < n_at_kill < len(reference.particles)      # killed mid-run
    resumed = pack(spec, rng=7, checkpoint=ck, resume=True)
    _same(resumed, reference)
    assert not ck.exists()                               # removed when the run finishes
    a = write_bed(tmp_path / "a.tif", reference).read_bytes()
    assert write_bed(tmp_path / "b.tif", resumed).read_bytes() == a


def test_resume_refuses_another_runs_checkpoint(tmp_path):
    spec = spec_from_dict(dict(SPEC, column={"diameter_mm": 30.0, "fill_height_mm": 4.0}))
    ck = tmp_path / "x.ckpt.npz"
    seen = []

    def stop_after_first(progress):
        seen.append(progress)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pack(spec, rng=1, checkpoint=ck, checkpoint_every_s=0.0, progress=stop_after_first)
    assert ck.exists()
    with pytest.raises(CheckpointError, match="another run"):
        pack(spec, rng=2, checkpoint=ck, resume=True)
    assert seen[0].poured > 0 and seen[0].fill_height_mm == 4.0


def test_cli_simulate_repeats_and_bad_input(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "cli"\n[column]\ndiameter_mm = 20.0\nfill_height_mm = 8.0\n'
                    '[particle]\nshape = "sphere"\ndiameter_mm = 4.0\n'
                    '[lattice]\nvoxels_per_dp = 8\n')
    out = tmp_path / "bed.tif"
    assert main(["simulate", str(spec), "--out", str(out), "--repeats", "2", "--seed", "4",
                 "--quiet", "--set", "pour.batch_size=12"]) == 0
    text = capsys.readouterr().out
    assert "bulk voidage over 2 repeats" in text
    beds = [read_bed(tmp_path / f"bed_r{i}.tif") for i in range(2)]
    assert beds[0].provenance["spec"]["pour"]["batch_size"] == 12
    assert beds[0].provenance["seed"] != beds[1].provenance["seed"]
    assert [b.provenance["seed"] for b in beds] == repeat_seeds(4, 2)
    assert [b.provenance["ensemble"]["repeat"] for b in beds] == [0, 1]
    assert beds[1].provenance["ensemble"]["base_seed"] == 4
    assert beds[0].source == "digipac" and beds[0].labels is not None
    assert main(["simulate", str(spec), "--out", str(out), "--set", "lattice.voxels_per_dp=3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lattice.voxels_per_dp = 3" in err[0] and str(spec) in err[0]
