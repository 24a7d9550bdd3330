"""No new output left behind by a command that fails, however late it fails.

Before a command runs, :class:`NewOutputs` notes what exists at each path
it was told to write (``--out``, ``--qa``, ``--stl``, ``--voxel-stl``,
``--poses``): whether the path exists, every file and folder under it if it
is a folder, and, for a file, the repeat files ``NAME_r<i>.EXT`` beside it
(``bedscan simulate --repeats``). When the command exits non-zero (an
error, Ctrl-C, a crash), :meth:`NewOutputs.remove_new` removes what was
not there before: a new file or folder at such a path, new files and
folders inside an existing output folder, new repeat files. What existed
is left as it is (writes are atomic, so an existing file is either
untouched or replaced by a good one). A checkpoint (``*.ckpt.npz``) is not
an output: it stays, for ``--resume``.
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import shutil
from pathlib import Path

__all__ = ["NewOutputs", "OUTPUT_OPTIONS"]

OUTPUT_OPTIONS = ("out", "qa", "stl", "voxel_stl", "poses")
"""``argparse`` destinations that name something a command writes."""

logger = logging.getLogger(__name__)


def _tree(path: Path) -> set[str]:
    """Relative names of everything under the folder ``path``."""
    return {str(p.relative_to(path)) for p in path.rglob("*")}


def _repeats(path: Path) -> set[str]:
    """Names of the ``STEM_r<i>SUFFIX`` files beside ``path``."""
    if not path.suffix or not path.parent.is_dir():
        return set()
    pattern = re.compile(re.escape(path.stem) + r"_r\d+" + re.escape(path.suffix) + r"\Z")
    return {p.name for p in path.parent.iterdir() if pattern.match(p.name)}


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass
    logger.info("removed %s (the command failed)", path)


class NewOutputs:
    """What a command's output paths held before it ran (see the module docstring)."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.before: list[tuple[Path, bool, set[str] | None, set[str]]] = []
        for name in OUTPUT_OPTIONS:
            value = getattr(args, name, None)
            if not isinstance(value, (str, os.PathLike)) or not os.fspath(value):
                continue
            path = Path(value)
            tree = _tree(path) if path.is_dir() else None
            self.before.append((path, path.exists() or path.is_symlink(), tree, _repeats(path)))

    def remove_new(self) -> None:
        """Remove whatever is new at, under or beside the output paths."""
        for path, existed, tree, repeats in self.before:
            if not existed:
                if path.exists() or path.is_symlink():
                    _remove(path)
            elif tree is not None and path.is_dir():
                # deepest first, so that a new folder goes after what it holds
                for rel in sorted(_tree(path) - tree, key=lambda r: r.count(os.sep), reverse=True):
                    _remove(path / rel)
            for name in sorted(_repeats(path) - repeats):
                _remove(path.parent / name)
