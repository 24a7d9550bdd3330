"""An error after a half-drawn progress line starts a line of its own.

On a terminal, ``bedscan scan`` and ``render`` redraw one status line in
place (``\\r``, no newline until a stage ends). An error in the middle of a
stage must not be printed on that same line ("scan: wall 1/4 (0.1 s)bedscan
scan: error: ..."): the commands close the progress line first.
"""

from __future__ import annotations

import io

from bedscan.cli._common import StageProgress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_close_ends_a_half_drawn_terminal_line():
    term = _Terminal()
    progress = StageProgress("scan", stream=term)
    progress("wall", 1, 4)
    assert not term.getvalue().endswith("\n")
    progress.close()
    assert term.getvalue().startswith("\rscan: wall 1/4 (") and term.getvalue().endswith(" s)\n")
    progress.close()  # idempotent
    assert term.getvalue().count("\n") == 1


def test_close_adds_nothing_after_a_finished_stage_or_off_a_terminal():
    term = _Terminal()
    progress = StageProgress("scan", stream=term)
    progress("wall", 4, 4)
    progress.close()
    assert term.getvalue().count("\n") == 1
    log = io.StringIO()
    progress = StageProgress("scan", stream=log)
    progress("wall", 1, 4)
    progress.close()
    assert log.getvalue() == ""


def test_off_a_terminal_finished_stages_go_to_the_log_not_stderr(caplog):
    log = io.StringIO()
    progress = StageProgress("scan", stream=log)
    with caplog.at_level("INFO", logger="bedscan.cli._common"):
        progress("load", 50, 50)
    assert log.getvalue() == ""
    assert [r.getMessage().split(" (")[0] for r in caplog.records] == ["scan: load 50/50"]
