"""Helpers for the tests that start real node processes on loopback (bounded, always killed)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from grammps.cli.node_cmd import load_scenario
from grammps.node.launch import Recorder, Team, TeamParams, run_team
from grammps.sim.loop import Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import resolve_scenario

#: mission seconds per wall second in the tests
SCALE = 10.0


@functools.cache
def in_process(name: str) -> RunResult:
    """The in-process run of a shipped scenario, as `grammps run --fast` runs it (once per
    test process: it is deterministic)."""
    return Simulation(load_scenario(name, fast=True), record_frames=False).run()


def team(
    name: str,
    *,
    topology: str = "full",
    scale: float = SCALE,
    timeout: float = 150.0,
    on_tick: Callable[[Team, Recorder], None] | None = None,
    **kw: Any,
) -> tuple[RunResult, dict[str, int | None], Team]:
    """A shipped scenario run as a team of node processes (`--fast`)."""
    params = TeamParams(
        str(resolve_scenario(name)), topology=topology, time_scale=scale, fast=True, **kw
    )
    return run_team(load_scenario(name, fast=True), params, timeout=timeout, on_tick=on_tick)


def goals(result: RunResult) -> list[str]:
    """The goals reached, sorted."""
    return sorted(g.goal for g in result.summary.goals_reached)


def visits(result: RunResult) -> list[tuple[str, str]]:
    """(goal, robot) of every visit, in order."""
    return [(g.goal, g.robot) for g in result.summary.goals_reached]
