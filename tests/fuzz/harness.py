"""Drive ``grammps.cli.main`` in-process and check the command line's contract.

The contract (README, ``grammps --help``): the exit status is 0, 1 or 2; nothing escapes
``main`` but argparse's own ``SystemExit`` (status 0 for ``--help``, 2 for a usage error); on
status 2 stderr holds a message and no traceback; with ``--json`` and status 0 or 1 stdout is
strict JSON (no ``NaN`` or ``Infinity``).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import traceback
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import timedelta

from hypothesis import HealthCheck, settings

from grammps.cli import main

__all__ = ["COUNTS", "FUZZ", "STATUSES", "Outcome", "check_cli", "count", "run_cli", "scaled"]

#: target name -> examples run in this process (reported by ``tests/fuzz/conftest.py``)
COUNTS: Counter[str] = Counter()
#: (target name, exit status) -> commands that ended so
STATUSES: Counter[tuple[str, int]] = Counter()


def count(target: str) -> None:
    """Record one example run for ``target``."""
    COUNTS[target] += 1


def scaled(n: int) -> int:
    """``n`` examples times ``$GRAMMPS_FUZZ_SCALE`` (default 1; e.g. 20 for a long local hunt)."""
    try:
        scale = float(os.environ.get("GRAMMPS_FUZZ_SCALE", "1"))
    except ValueError:
        scale = 1.0
    return max(1, round(n * scale)) if math.isfinite(scale) else n


#: Every fuzz target's base settings: bounded examples (:func:`scaled`) and time per example.
FUZZ = settings(
    max_examples=scaled(60),
    deadline=timedelta(seconds=20),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    print_blob=True,
)


@dataclass(frozen=True)
class Outcome:
    """What one command did."""

    argv: tuple[str, ...]
    status: int
    out: str
    err: str


def run_cli(argv: Sequence[str]) -> Outcome:
    """``grammps ARGV`` in-process, stdout and stderr captured.

    Raises
    ------
    AssertionError
        Anything but argparse's ``SystemExit`` escaped ``main`` (with the traceback).
    """
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = main(list(argv))
            except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
                status = exc.code if isinstance(exc.code, int) else 2
    except Exception as exc:  # the property under test: this must never happen
        tb = "".join(traceback.format_exception(exc))
        raise AssertionError(
            f"grammps {' '.join(map(repr, argv))}: uncaught {type(exc).__name__}\n{tb}"
        ) from exc
    return Outcome(tuple(argv), status, out.getvalue(), err.getvalue())


def _strict_json(text: str) -> None:
    def refuse(name: str) -> float:
        raise ValueError(f"{name} is not JSON")

    for chunk in _json_documents(text):
        json.loads(chunk, parse_constant=refuse)


def _json_documents(text: str) -> list[str]:
    """One document (indented), or one a line (``grammps path --json``)."""
    stripped = text.strip()
    if not stripped:
        return []
    if stripped.startswith("{\n") or "\n" not in stripped:
        return [stripped]
    return [line for line in stripped.splitlines() if line.strip()]


def check_cli(target: str, argv: Sequence[str]) -> Outcome:
    """Run ``grammps ARGV`` and assert the command line's contract; return the outcome.

    The exit status is tallied under ``target`` (:data:`STATUSES`).
    """
    o = run_cli(argv)
    STATUSES[(target, o.status)] += 1
    where = f"grammps {' '.join(map(repr, argv))}"
    assert o.status in (0, 1, 2), f"{where}: exit status {o.status}\n{o.err}"
    assert "Traceback" not in o.err, f"{where}: a traceback on stderr\n{o.err}"
    if o.status == 2:
        assert o.err.strip(), f"{where}: exit status 2 without a message"
    elif "--json" in argv and "--help" not in argv and "-h" not in argv:
        try:
            _strict_json(o.out)
        except ValueError as exc:
            raise AssertionError(
                f"{where}: --json printed no strict JSON ({exc})\n{o.out}"
            ) from exc
    return o
