"""The wheel carries everything a plain (non-editable) install needs.

The source tree is copied (without virtual environments, build folders and
caches) and built with the project's own build backend, without build
isolation (nothing is downloaded). The wheel must hold every module of the
three packages and every file of ``data/`` as the package ``bedscan_data``,
byte for byte; unpacked on its own, ``compare.data_dir()`` must find the
data inside it through :mod:`importlib.resources`, and the demo's inputs
(the sample sections, the TA1 spec, the reference tables) must load from
there.
"""

from __future__ import annotations

import hashlib
import importlib.resources
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("bedscan", "simulate", "compare")
SKIP = shutil.ignore_patterns(".git", ".venv*", "build", "dist", "*.egg-info", "__pycache__",
                              "*.pyc", ".pytest_cache", ".hypothesis", "bedscan-demo", "out")


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _source_files(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): _digest(p.read_bytes())
            for p in sorted(folder.rglob("*"))
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=SKIP)
    out = tmp / "dist"
    out.mkdir()
    build = ("import sys\nfrom setuptools import build_meta\n"
             "print(build_meta.build_wheel(sys.argv[1]))\n")
    proc = subprocess.run([sys.executable, "-c", build, str(out)], cwd=src, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    wheels = sorted(out.glob("bedscan-*.whl"))
    assert len(wheels) == 1, (proc.stdout, sorted(out.iterdir()))
    return wheels[0]


def test_wheel_holds_every_module_and_every_data_file(wheel):
    with zipfile.ZipFile(wheel) as zf:
        inside = {name: _digest(zf.read(name)) for name in zf.namelist() if not name.endswith("/")}
        entry_points = next(zf.read(n).decode() for n in zf.namelist()
                            if n.endswith(".dist-info/entry_points.txt"))
    for package in PACKAGES:
        modules = {f"{package}/{name}": digest
                   for name, digest in _source_files(ROOT / package).items()}
        missing = sorted(set(modules) - set(inside))
        assert not missing, f"modules missing from the wheel: {missing}"
        assert all(inside[name] == digest for name, digest in modules.items())
    data = {f"bedscan_data/{name}": digest for name, digest in _source_files(ROOT / "data").items()}
    missing = sorted(set(data) - set(inside))
    assert not missing, f"data files missing from the wheel: {missing}"
    changed = sorted(name for name, digest in data.items() if inside[name] != digest)
    assert not changed, f"data files differ in the wheel: {changed}"
    # the demo's inputs, named explicitly: 50 sections, their truth, the TA1 spec, Table 1
    sections = [n for n in inside if n.startswith("bedscan_data/samples/TA1_synthetic/section_")]
    assert len(sections) == 50
    for name in ("samples/TA1_synthetic/truth.json", "beds/TA1.toml", "reference/table1.csv",
                 "reference/radial_features.csv"):
        assert f"bedscan_data/{name}" in inside
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in inside)
    assert "bedscan = bedscan." in entry_points


def test_unpacked_wheel_finds_its_own_data(wheel, tmp_path):
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    probe = textwrap.dedent("""
        import json, sys
        import compare, simulate
        from compare import data_dir, load_reference
        root = data_dir()
        spec = simulate.load_spec(root / "beds" / "TA1.toml")
        sections = sorted((root / "samples" / "TA1_synthetic").glob("section_*.jpg"))
        print(json.dumps({"data": str(root), "compare": compare.__file__,
                          "table1": float(load_reference().bed("TA1")["measured"]),
                          "column_mm": spec.column.diameter_mm, "sections": len(sections)}))
    """)
    env = {k: v for k, v in os.environ.items() if k != "BEDSCAN_DATA"}
    env["PYTHONPATH"] = str(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = subprocess.run([sys.executable, "-c", probe], cwd=elsewhere, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    import json

    found = json.loads(proc.stdout)
    assert Path(found["compare"]).is_relative_to(site)
    assert Path(found["data"]) == site / "bedscan_data"
    assert found["sections"] == 50 and found["column_mm"] == 80.0 and found["table1"] == 0.409


def test_data_dir_is_the_importable_package_or_the_environment_override(tmp_path, monkeypatch):
    from compare import BedscanError, data_dir

    monkeypatch.delenv("BEDSCAN_DATA", raising=False)
    assert data_dir() == Path(str(importlib.resources.files("bedscan_data")))
    assert (data_dir() / "beds" / "TA1.toml").is_file()
    monkeypatch.setenv("BEDSCAN_DATA", str(tmp_path))
    assert data_dir() == tmp_path
    monkeypatch.setenv("BEDSCAN_DATA", str(tmp_path / "nowhere"))
    with pytest.raises(BedscanError, match="nowhere: BEDSCAN_DATA names no folder"):
        data_dir()
