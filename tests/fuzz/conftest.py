"""The fuzz suite's bookkeeping: how many examples each target ran.

Every fuzz test calls :func:`fuzz.harness.count` once an example. At the end of the session
the counts are printed in pytest's summary ("fuzz examples per target") and saved in
pytest's cache under ``grammps/fuzz_counts`` (``.pytest_cache/v/grammps/fuzz_counts``).
Under pytest-xdist each worker saves its own (``grammps/fuzz_counts_gw0``, ...) and hands
them to the controller in ``workeroutput``; ``pytest tests/fuzz -p no:randomly`` in one
process prints them.
"""

from __future__ import annotations

import json

import pytest

from fuzz.harness import COUNTS, STATUSES


def pytest_sessionfinish(session: pytest.Session) -> None:
    if not COUNTS:
        return
    config = session.config
    worker = getattr(config, "workerinput", {}).get("workerid")
    data: dict[str, object] = {
        "examples": dict(sorted(COUNTS.items())),
        "exit statuses": {f"{t} [{s}]": n for (t, s), n in sorted(STATUSES.items())},
    }
    cache = getattr(config, "cache", None)  # absent with -p no:cacheprovider
    if cache is not None:
        cache.set("grammps/fuzz_counts" + (f"_{worker}" if worker else ""), data)
    if worker is not None:
        config.workeroutput["grammps_fuzz_counts"] = json.dumps(data)  # type: ignore[attr-defined]


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if not COUNTS:
        return
    terminalreporter.section("fuzz examples per target")
    for target, n in sorted(COUNTS.items()):
        by_status = "  ".join(
            f"exit {s}: {m}" for (t, s), m in sorted(STATUSES.items()) if t == target
        )
        terminalreporter.write_line(f"{target:34s} {n:6d}   {by_status}")
    terminalreporter.write_line(f"{'total':34s} {sum(COUNTS.values()):6d}")
