"""Interrupted runs: a signal in the middle of writing a bed loses nothing.

A child process writes a bed over an existing good bed file; it announces
when it is inside the write (half the image data in the temporary file, see
``tests/interrupt_points.py``) and waits there, and only then does the test
signal it: SIGKILL (no clean-up possible) or SIGINT (Ctrl-C). The test then
checks that the destination still holds the previous bytes and still reads
as a bed, and that nothing but the hidden temporary file (SIGKILL) or
nothing at all (SIGINT) was added to the folder. No polling, no timer: the
signal lands inside the write on any machine, however loaded.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from compare import Bed, read_bed, write_bed
from tests.interrupt_points import INSIDE_TIFF_WRITE, after_checkpoints, start_held

SHAPE = (40, 500, 500)  # 10 MB of uint8

CHILD = textwrap.dedent("""
    import sys
    import numpy as np
    from compare import Bed, write_bed
    from compare import write_bed_streaming
    path, writer = sys.argv[1], sys.argv[2]
    shape = {shape}
    fields = dict(spacing_mm=(1.0, 0.1, 0.1), axis_yx_mm=(25.0, 25.0), radius_mm=25.0,
                  particle_diameter_mm=8.6, source="synthetic", provenance={{"run": "killed"}})
    if writer == "write_bed":
        phase = np.ones(shape, np.uint8)
        write_bed(path, Bed(phase, **fields))
    else:
        blocks = (np.ones((10,) + shape[1:], np.uint8) for _ in range(shape[0] // 10))
        write_bed_streaming(path, blocks, shape, **fields)
""").format(shape=SHAPE)


def _inside_write(path: Path, writer: str) -> tuple[subprocess.Popen, str]:
    return start_held(INSIDE_TIFF_WRITE, CHILD, [path, writer], stdout=subprocess.PIPE,
                      stderr=subprocess.PIPE)


def _signal(child: subprocess.Popen, announced: str, sig: int) -> bytes:
    try:
        if announced:
            os.kill(child.pid, sig)
        _, err = child.communicate(timeout=120)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert announced.startswith("inside the write"), (
        f"the writer ended ({child.returncode}) before it was inside the write: "
        f"{err.decode(errors='replace')[-2000:]}")
    return err


@pytest.mark.parametrize("writer", ["write_bed", "write_bed_streaming"])
def test_sigkill_during_write_keeps_previous_bed(tmp_path, writer):
    good = Bed(np.arange(4 * 16 * 16, dtype=np.int64).reshape(4, 16, 16).astype(np.uint8) % 4,
               spacing_mm=(1, .5, .5), axis_yx_mm=(4, 4), radius_mm=4, particle_diameter_mm=1,
               provenance={"run": "previous"})
    path = write_bed(tmp_path / "bed.tif", good)
    before = path.read_bytes()
    full_size = SHAPE[0] * SHAPE[1] * SHAPE[2]
    child, announced = _inside_write(path, writer)
    temps = sorted(p for p in tmp_path.iterdir() if p != path)
    size_at_kill = temps[0].stat().st_size if len(temps) == 1 else None
    _signal(child, announced, signal.SIGKILL)
    assert child.returncode == -signal.SIGKILL
    # killed while the temporary file held part of the data
    assert size_at_kill is not None and 0 < size_at_kill < full_size, (temps, size_at_kill)
    # the destination is the previous bed, byte for byte, and still reads
    assert path.read_bytes() == before
    back = read_bed(path)
    assert back.provenance == {"run": "previous"}
    np.testing.assert_array_equal(back.phase, good.phase)
    # the only other thing in the folder is the hidden, partial temporary file
    others = [p for p in tmp_path.iterdir() if p != path]
    assert len(others) == 1 and others[0].name.startswith(".bed.tif.")
    assert others[0].stat().st_size == size_at_kill


@pytest.mark.parametrize("writer", ["write_bed", "write_bed_streaming"])
def test_ctrl_c_during_write_keeps_previous_bed_and_cleans_up(tmp_path, writer):
    """SIGINT (Ctrl-C) in the middle of the write: the temporary file is removed too."""
    path = write_bed(tmp_path / "bed.tif", Bed(np.zeros((2, 8, 8), np.uint8), spacing_mm=(1, 1, 1),
                                               axis_yx_mm=(4, 4), radius_mm=4,
                                               particle_diameter_mm=1))
    before = path.read_bytes()
    child, announced = _inside_write(path, writer)
    partial = [p.name for p in tmp_path.iterdir() if p != path]
    err = _signal(child, announced, signal.SIGINT)
    assert len(partial) == 1 and partial[0].startswith(".bed.tif."), partial
    assert child.returncode != 0, err.decode(errors="replace")
    assert b"KeyboardInterrupt" in err
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["bed.tif"], "temporary file left behind"


ROOT = Path(__file__).resolve().parents[2]


RUN_CLI = ("import runpy, sys\n"
           "sys.argv = ['bedscan', *sys.argv[1:]]\n"
           "runpy.run_module('bedscan', run_name='__main__', alter_sys=True)\n")


def _simulate(spec: Path, out: Path, *options: str, verbose: bool = False) -> list[str]:
    return [sys.executable, "-m", "bedscan", *(["-v"] if verbose else []), "simulate", str(spec),
            "--out", str(out), "--seed", "3", "--quiet", *options]


def test_sigkill_simulation_then_resume_gives_the_identical_bed(tmp_path):
    """Through the command line, end to end.

    ``tests/simulate/test_checkpoint.py`` kills ``simulate.pack`` and resumes it
    in-process; this test covers what only the CLI does: the checkpoint next to
    ``--out``, no output left by the killed run, ``--resume`` on the same command
    line, the checkpoint removed at the end, and the written file byte-identical
    to an uninterrupted run's.
    """
    from .corpus import good_spec, toml_text

    spec = good_spec()
    spec["column"]["fill_height_mm"] = 16.0
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(toml_text(spec))
    # the uninterrupted run
    reference = tmp_path / "reference.tif"
    subprocess.run(_simulate(spec_path, reference), check=True, cwd=ROOT,
                   capture_output=True, timeout=300)
    # the same run, held once it has written its third checkpoint, then killed
    out = tmp_path / "run.tif"
    checkpoint = Path(f"{out}.ckpt.npz")
    child, announced = start_held(after_checkpoints(3), RUN_CLI,
                                  _simulate(spec_path, out, "--checkpoint-every", "0")[3:],
                                  cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        if announced:
            os.kill(child.pid, signal.SIGKILL)
        _, err = child.communicate(timeout=120)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert announced == "checkpoint 3 written", (
        f"the simulation ended ({child.returncode}) before its third checkpoint: {err[-2000:]!r}")
    assert child.returncode == -signal.SIGKILL
    assert not out.exists(), "a killed run left an output"
    assert checkpoint.exists()
    # resume: the same command with --resume finishes to the same bed
    resumed = subprocess.run(_simulate(spec_path, out, "--resume", verbose=True), cwd=ROOT,
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert "resumed" in resumed.stderr, "the run restarted instead of resuming"
    assert not checkpoint.exists(), "checkpoint left behind after a finished run"
    a, b = read_bed(reference), read_bed(out)
    np.testing.assert_array_equal(b.phase, a.phase)
    np.testing.assert_array_equal(b.labels, a.labels)
    assert b.particles.equals(a.particles)
    assert b.provenance == a.provenance
    assert out.read_bytes() == reference.read_bytes()


WRITE_BIG = textwrap.dedent("""
    import sys
    import numpy as np
    from compare import Bed, write_bed
    phase = np.ones((50, 200, 200), np.uint8)  # 2 MB, far past the 20 kB limit
    write_bed(sys.argv[1], Bed(phase, spacing_mm=(1, .1, .1), axis_yx_mm=(10, 10), radius_mm=10,
                               particle_diameter_mm=1, provenance={"run": "failed"}))
""")


def test_write_failing_half_way_keeps_previous_bed(tmp_path):
    """A write that fails half-way (file size limit: EFBIG, as on a full disk) changes nothing.

    A real failing ``write()`` in a real process, where ``test_bed_io.py`` patches tifffile.
    """
    import resource

    from .corpus import good_bed

    out = write_bed(tmp_path / "bed.tif", good_bed())
    before = out.read_bytes()

    def limit() -> None:  # in the child: writes past 20 kB fail instead of killing it
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    proc = subprocess.run([sys.executable, "-c", WRITE_BIG, str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, preexec_fn=limit)
    assert proc.returncode == 1 and "OSError" in proc.stderr, proc.stderr
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["bed.tif"]
