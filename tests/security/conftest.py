"""Fixtures of the security tests: one fleet directory (and a foreign one) per session, and
the tally of attacks tried and denied, printed in the terminal summary."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from _secure_fleet import Tally, make_fleet

from grammps.security.certs import init_authority, issue

_TALLY = Tally()


@pytest.fixture(scope="session")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fleet: authority, robots R1-R3, operator op1, observer watcher."""
    return make_fleet(tmp_path_factory.mktemp("fleet"))


@pytest.fixture(scope="session")
def foreign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Another authority, with certificates named like the fleet's (R1, R2, op1)."""
    d = tmp_path_factory.mktemp("foreign")
    init_authority(d)
    issue(d, "R1")
    issue(d, "R2")
    issue(d, "op1", "operator")
    return d


@pytest.fixture(scope="session")
def tally() -> Iterator[Tally]:
    yield _TALLY


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if not _TALLY.tried:
        return
    terminalreporter.section("attacks tried / denied")
    for kind in sorted(_TALLY.tried):
        terminalreporter.write_line(f"{kind}: {_TALLY.denied[kind]} / {_TALLY.tried[kind]}")
    terminalreporter.write_line(
        f"total: {sum(_TALLY.denied.values())} denied of {sum(_TALLY.tried.values())} tried"
    )
