"""The bad-input corpus through the command line.

Every case must end with exit status 2 and exactly one line on stderr,
``bedscan CMD: error: MESSAGE``, naming the file (and key or slice) and the
problem, with no traceback and nothing on stdout. A command that writes an
output runs twice: with ``--out`` naming a path that does not exist (it
must still not exist afterwards) and with ``--out`` naming a good output
made beforehand (it must be left byte-identical). The output folder must
then hold exactly what it held before (no partial or temporary file), and
the inputs must be unchanged.

Importing the toolkit costs most of a CLI call, so all invocations of the
corpus run one after another in one fresh interpreter (``cli_driver.py``),
each with its own stdout / stderr at the file-descriptor level and its own
``bedscan.cli.main(argv)`` call, exactly as the console script makes it.
"""

from __future__ import annotations

import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from bedscan.cli import COMMANDS
from compare import write_bed

from .corpus import ALL_CASES, Case, good_bed

DRIVER = Path(__file__).with_name("cli_driver.py")
ROOT = Path(__file__).resolve().parents[2]


def _snapshot(folder: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under ``folder``, ``"folder"`` for every
    folder (hidden ones included), so a new empty folder counts as a change too."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            if p.is_file() else "folder" for p in sorted(folder.rglob("*"))}


def _good_output(path: Path, kind: str) -> None:
    """A previous good result where the bad command is told to write."""
    if kind == "file":
        write_bed(path, good_bed())
    else:
        path.mkdir()
        (path / "report.html").write_text("<html>a previous good report</html>\n")
        write_bed(path / "section_000.tif", good_bed())


def _prepare(case: Case, folder: Path) -> dict:
    """Build the case's inputs and previous outputs; list its invocations."""
    inputs, outdir = folder / "in", folder / "out"
    inputs.mkdir(parents=True)
    outdir.mkdir()
    setup = case.build(inputs)
    existing = {"file": outdir / "existing.tif", "dir": outdir / "existing"}
    runs = []
    for n, run in enumerate(r for r in setup.runs if r.argv[0] in COMMANDS):
        if run.out is None:
            runs.append({"argv": run.argv, "out": None})
            continue
        if not existing[run.out].exists():
            _good_output(existing[run.out], run.out)
        fresh = outdir / (f"fresh{n}.tif" if run.out == "file" else f"fresh{n}")
        if run.beside_out is not None:
            run.beside_out(fresh)
            run.beside_out(existing[run.out])
        runs.append({"argv": [*run.argv, "--out", str(fresh)], "out": "fresh"})
        runs.append({"argv": [*run.argv, "--out", str(existing[run.out])], "out": "existing"})
    for k, run in enumerate(runs):
        run["stdout"], run["stderr"] = str(folder / f"stdout{k}"), str(folder / f"stderr{k}")
    return {"setup": setup, "runs": runs, "inputs": inputs, "outdir": outdir,
            "before": (_snapshot(inputs), _snapshot(outdir))}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> dict[str, dict]:
    """Every case prepared, then every invocation run in one fresh interpreter."""
    base = tmp_path_factory.mktemp("corpus")
    cases = {case.id: _prepare(case, base / case.id) for case in ALL_CASES
             if any(command in COMMANDS for command in case.commands)}
    plan = [{k: run[k] for k in ("argv", "stdout", "stderr")}
            for prepared in cases.values() for run in prepared["runs"]]
    plan_path = base / "plan.json"
    plan_path.write_text(json.dumps(plan))
    proc = subprocess.run([sys.executable, str(DRIVER), str(plan_path)], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    codes = iter(json.loads(Path(f"{plan_path}.rc").read_text()))
    for prepared in cases.values():
        for run in prepared["runs"]:
            run["rc"] = next(codes)
            run["stderr_text"] = Path(run["stderr"]).read_text(errors="replace")
            run["stdout_text"] = Path(run["stdout"]).read_text(errors="replace")
        prepared["after"] = (_snapshot(prepared["inputs"]), _snapshot(prepared["outdir"]))
    return cases


@pytest.mark.parametrize("case", ALL_CASES, ids=[c.id for c in ALL_CASES])
def test_bad_input(case: Case, corpus: dict[str, dict]) -> None:
    result = corpus.get(case.id, {"runs": []})
    assert result["runs"], f"none of the commands of this case ({case.commands}) is a bedscan command"
    setup = result["setup"]
    for run in result["runs"]:
        err, command = run["stderr_text"], run["argv"][0]
        where = f"[{command}{' --out ' + run['out'] if run['out'] else ''}] "
        assert "Traceback" not in err, where + err
        assert run["rc"] == 2, where + f"exit {run['rc']}: {err}"
        lines = err.splitlines()
        assert len(lines) == 1, where + f"{len(lines)} stderr lines:\n{err}"
        line = lines[0]
        assert line.startswith(f"bedscan {command}: error: "), where + line
        for name in setup.names:
            assert name in line, where + f"{name!r} not named in: {line}"
        assert re.search(setup.problem, line, re.IGNORECASE), where + f"/{setup.problem}/ not in: {line}"
        assert run["stdout_text"] == "", where + "printed output for bad input"
    (in_before, out_before), (in_after, out_after) = result["before"], result["after"]
    assert out_after == out_before, "output folder changed"
    assert in_after == in_before, "input files changed"


def test_corpus_is_large_enough():
    """At least 25 cases, at least 10 each of images, specs and bed files."""
    kinds = [c.id.split("-")[0] for c in ALL_CASES]
    assert len(ALL_CASES) >= 25
    assert min(kinds.count(kind) for kind in ("bed", "spec", "img")) >= 10
    assert len(set(c.id for c in ALL_CASES)) == len(ALL_CASES), "duplicate case ids"
