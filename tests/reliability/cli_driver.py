"""Run several ``bedscan`` command lines in one fresh interpreter, as the console script would.

Used by the bad-input corpus: importing the toolkit costs most of a CLI
call, so each corpus case starts one process and runs its invocations
(fresh output path, existing output) in it. Every invocation gets its own
stdout / stderr files at the file-descriptor level (so log handlers, C
extensions and tracebacks all land there), and an exception escaping
``main`` is printed exactly as the interpreter would print it for the
console script (``Traceback ...``, exit status 1).

Usage: ``python cli_driver.py PLAN.json`` where the plan is a list of
``{"argv": [...], "stdout": PATH, "stderr": PATH}``; the exit status of each
invocation is written to ``PLAN.json.rc`` as a JSON list.
"""

from __future__ import annotations

import json
import os
import sys
import traceback
import warnings
from pathlib import Path

# as ``python -m bedscan`` from the repository root: the checkout's packages come first
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


_STARTUP_FILTERS = list(warnings.filters)


def _fresh_warnings() -> None:
    """Forget which warnings were already shown, as a new interpreter would."""
    for module in list(sys.modules.values()):
        registry = getattr(module, "__warningregistry__", None)
        if isinstance(registry, dict):
            registry.clear()
    warnings.filters[:] = _STARTUP_FILTERS  # the interpreter's default filters
    getattr(warnings, "_filters_mutated", lambda: None)()  # invalidate cached filter state


def _run(argv: list[str]) -> int:
    from bedscan.cli import main

    _fresh_warnings()
    try:
        return int(main(argv) or 0)
    except SystemExit as exc:  # argparse errors, --help
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    except BaseException:  # what the interpreter does with an uncaught exception
        traceback.print_exc()
        return 1


def main(plan_path: str) -> None:
    with open(plan_path, encoding="utf-8") as fh:
        plan = json.load(fh)
    saved = os.dup(1), os.dup(2)
    codes = []
    try:
        for step in plan:
            with open(step["stdout"], "wb") as out, open(step["stderr"], "wb") as err:
                sys.stdout.flush()
                sys.stderr.flush()
                os.dup2(out.fileno(), 1)
                os.dup2(err.fileno(), 2)
                try:
                    codes.append(_run(step["argv"]))
                finally:
                    sys.stdout.flush()
                    sys.stderr.flush()
                    os.dup2(saved[0], 1)
                    os.dup2(saved[1], 2)
    finally:
        with open(plan_path + ".rc", "w", encoding="utf-8") as fh:
            json.dump(codes, fh)


if __name__ == "__main__":
    main(sys.argv[1])
