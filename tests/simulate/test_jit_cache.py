"""The kernels' on-disk cache is dropped when any module of the package changed."""

import simulate
from simulate import _jit


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "_a.py").write_text("A = 1\n")
    (pkg / "_b.py").write_text("B = 2\n")
    cache = pkg / "__pycache__"
    cache.mkdir()
    return pkg, cache


def _fill(cache):
    for name in ("_a.f-10.py311.nbi", "_a.f-10.py311.1.nbc", "_b.g-3.py311.nbi"):
        (cache / name).write_bytes(b"compiled")
    (cache / "_a.cpython-311.pyc").write_bytes(b"bytecode")


def test_cache_written_for_other_sources_is_dropped_and_a_fresh_one_kept(tmp_path):
    pkg, cache = _package(tmp_path)
    _fill(cache)
    # no record yet: the cache cannot be trusted
    assert _jit.drop_stale_kernel_caches(pkg, cache) is True
    assert sorted(p.name for p in cache.iterdir()) == ["_a.cpython-311.pyc", _jit._STAMP]
    assert (cache / _jit._STAMP).read_text() == _jit.source_digest(pkg)
    # the same sources: what numba writes now is kept
    _fill(cache)
    assert _jit.drop_stale_kernel_caches(pkg, cache) is False
    assert len(list(cache.glob("*.nb?"))) == 3
    # one module edited (its own time stamp is not what counts): everything goes
    (pkg / "_b.py").write_text("B = 3\n")
    assert _jit.drop_stale_kernel_caches(pkg, cache) is True
    assert list(cache.glob("*.nb?")) == []
    assert (cache / "_a.cpython-311.pyc").exists()
    # a module added changes the sources too
    assert _jit.drop_stale_kernel_caches(pkg, cache) is False
    (pkg / "_c.py").write_text("")
    assert _jit.drop_stale_kernel_caches(pkg, cache) is True


def test_a_folder_that_cannot_be_written_is_left_alone(tmp_path):
    pkg, cache = _package(tmp_path)
    _fill(cache)
    missing = tmp_path / "file-not-folder"
    missing.write_text("")
    # the cache "folder" is a file: nothing to delete, no record written, no error
    assert _jit.drop_stale_kernel_caches(pkg, missing) is True
    assert missing.read_text() == ""


def test_the_package_cache_records_the_present_sources():
    cache = _jit._kernel_cache_dir()
    assert cache == _jit._PACKAGE / "__pycache__"     # an editable install: numba caches in the tree
    assert (cache / _jit._STAMP).read_text() == simulate.engine_digest()
    assert _jit.source_digest(_jit._PACKAGE) == simulate.engine_digest()
