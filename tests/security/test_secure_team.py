"""Secure teams of node processes on loopback (``grammps run --distributed --secure``): they
reach the goals of a plain run, and an outsider next to them hears and changes nothing."""

from __future__ import annotations

import functools
import time
from pathlib import Path
from typing import Any

import pytest
import zenoh
from _secure_fleet import Tally, raw_config

from grammps.cli.node_cmd import load_scenario
from grammps.errors import InputError
from grammps.intercom.messages import GoalArrival, MissionState
from grammps.intercom.wire import encode
from grammps.node.launch import Recorder, Team, TeamParams, run_team
from grammps.security.acl import tls_files
from grammps.security.certs import init_authority, issue
from grammps.sim.loop import Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import resolve_scenario

SCALE = 10.0


@functools.cache
def _in_process(name: str) -> RunResult:
    return Simulation(load_scenario(name, fast=True), record_frames=False).run()


def _goals(result: RunResult) -> list[str]:
    return sorted(g.goal for g in result.summary.goals_reached)


def _team(name: str, secure: Path | None, topology: str = "full", **kw: Any) -> Any:
    params = TeamParams(
        str(resolve_scenario(name)),
        topology=topology,
        time_scale=SCALE,
        fast=True,
        secure=None if secure is None else str(secure),
    )
    return run_team(load_scenario(name, fast=True), params, timeout=150.0, **kw)


def s_term(result: RunResult) -> int:
    """The final mission state's term."""
    return int(result.summary.to_dict()["distributed"]["term"])


def _check(name: str, result: RunResult, codes: dict[str, int | None], team: Team) -> None:
    want = _in_process(name)
    logs = {r: team.log(r)[-2000:] for r in codes}
    assert result.summary.completed is want.summary.completed, logs
    assert _goals(result) == _goals(want), logs
    assert set(codes.values()) == {0 if want.summary.completed else 1}, (codes, logs)
    s = result.summary.to_dict()
    assert s["distributed"]["missing_reports"] == []
    nodes = s["distributed"]["nodes"]
    for node in nodes.values():
        # a node hears the others' poses (a team of one hears none but its own)
        assert node["sent_messages"] > 0 and ("pose" in node["latency_ms"] or len(nodes) == 1)


def test_secure_two_cars_reaches_the_plain_goals_and_outsiders_are_kept_out(
    tmp_path: Path, foreign: Path, tally: Tally
) -> None:
    """Certificates issued into a new fleet directory; an outsider with another authority's
    R1 certificate connects to every node and sends a finished mission state and arrivals
    the whole run long: nothing changes."""
    fleet = tmp_path / "fleet"
    sent = {"n": 0}
    sessions: list[zenoh.Session] = []

    def attack(team: Team, rec: Recorder) -> None:
        if not sessions:
            for ep in team.endpoints.values():
                sessions.append(zenoh.open(raw_config(ep, tls_files(foreign, "R1"))))
        m = team.mission
        for s in sessions:
            n = sent["n"] = sent["n"] + 1
            state = MissionState("R1", 1.0, leader="R1", term=10**6, status="complete")
            s.put(f"grammps/{m}/from/R1/state", encode(state, seq=n, run=1, stamp=time.time()))
            arrival = GoalArrival("R1", 1.0, robot="R1", goal="G1")
            s.put(f"grammps/{m}/from/R1/status", encode(arrival, seq=n, run=1))

    try:
        result, codes, team = _team("two-cars", fleet, on_tick=attack)
    finally:
        linked = [bool(list(s.info.peers_zid())) for s in sessions]
        for s in sessions:
            s.close()  # type: ignore[no-untyped-call]
    for was_linked in linked:
        tally.record("team: an outsider (another authority's R1) at a node", not was_linked)
    tally.record(f"team: {sent['n']} forged states and arrivals", s_term(result) < 10**6)
    _check("two-cars", result, codes, team)
    assert sent["n"] > 10 and linked and not any(linked)
    assert sorted(p.name for p in (fleet / "robots").glob("*.pem")) == ["R1.pem", "R2.pem"]
    s = result.summary.to_dict()
    assert s["distributed"]["term"] < 10**6  # the forged state never took
    for node in s["distributed"]["nodes"].values():
        assert not node["refused"] and not node["dropped"].get("wire:key")


def test_a_team_with_a_certificate_of_another_authority_cannot_start(tmp_path: Path) -> None:
    """R2's certificate issued by another authority: R2 cannot link, R1 alone never hears it
    (the run ends incomplete or R2's node exits with its error; it is never a full team)."""
    fleet, other = tmp_path / "fleet", tmp_path / "other"
    init_authority(fleet)
    init_authority(other)
    issue(fleet, "R1")
    issue(other, "R2")
    (fleet / "robots").joinpath("R2.pem").write_bytes((other / "robots" / "R2.pem").read_bytes())
    (fleet / "robots").joinpath("R2.key").write_bytes((other / "robots" / "R2.key").read_bytes())
    with pytest.raises(InputError, match="not issued by the fleet authority"):
        _team("two-cars", fleet)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "topology"),
    [
        *((n, "full") for n in ("one-car", "two-cars", "five-omni", "takeover", "walled-goal",
                                 "walled-amendment")),
        *((n, "ring") for n in ("two-cars", "takeover", "walled-amendment")),
    ],
)  # fmt: skip
def test_secure_runs_reach_the_plain_goals(tmp_path: Path, name: str, topology: str) -> None:
    plain = _team(name, None, topology)
    _check(name, *plain)
    secure = _team(name, tmp_path / "fleet", topology)
    _check(name, *secure)
    assert _goals(secure[0]) == _goals(plain[0])
