"""``grammps console --connect``: an observer on a real team's network serves the console;
its amendments and "fail this robot" reach the leader, a typo is refused with the command
line's message and changes nothing. Two node processes on loopback, bounded in time."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request
from typing import Any

import pytest

from grammps.cli.node_cmd import load_scenario
from grammps.console.remote import RemoteSource
from grammps.console.server import ConsoleServer
from grammps.console.source import CommandError
from grammps.errors import InputError
from grammps.intercom.zenoh_transport import ZenohParams
from grammps.node.launch import Team, TeamParams
from grammps.sim.scenario import resolve_scenario


def _post(url: str, body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    req = urllib.request.Request(
        url, data=json.dumps(body).encode(), headers={"Content-Type": "application/json"}
    )
    try:
        with urllib.request.urlopen(req, timeout=20) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def _until(cond: Any, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.05)
    return False


def _kinds(source: RemoteSource) -> list[str]:
    return [json.loads(e)["event"] for e in source.events(0)[1]]


def _planned(source: RemoteSource) -> set[str]:
    s = source.rec.state
    return {g for rt in s.plan.values() for g in rt} if s is not None else set()


def test_an_observer_amends_and_fails_a_robot_through_the_leader() -> None:
    name = "two-cars"
    sc = load_scenario(name, fast=True)
    team = Team(["R1", "R2"], TeamParams(str(resolve_scenario(name)), time_scale=4.0, fast=True))
    eps = tuple(team.endpoints.values())
    source = RemoteSource(sc, ZenohParams(team.mission, connect=eps), operator="ops")
    server = ConsoleServer(source, "127.0.0.1", 0)
    try:
        source.start()  # a peer's session opens before the nodes are up
        team.start()
        server.start()
        assert _until(lambda: source.snapshot().get("status") == "running", 60)
        assert _until(lambda: bool(source.snapshot()["mission"]), 10)
        # a typo: the command line's message (with the caret), nothing sent to the leader
        code, body = _post(server.url + "api/amend", {"mission": "(R1 | R2)(G1 & G99"})
        assert code == 400 and "^" in body["error"], body
        with pytest.raises(InputError, match="R7"):
            source.amend("R7(G1)", {})
        # a valid amendment: only a new goal is left, and the plan goes there. G9 is far from
        # both cars (R1 starts at (20, 17), R2 at (62, 44)): the mission must still be running
        # when the operator fails R2 below
        code, body = _post(
            server.url + "api/amend",
            {"mission": "(R1 | R2)(G9)", "goals": [{"name": "G9", "position": [74.0, 6.0]}]},
        )
        assert code == 200, body
        assert "G9" in source.snapshot()["goals"]
        assert _planned(source) <= {"G9"}
        assert _kinds(source).count("amended") == 1 and "amendment_refused" not in _kinds(source)
        # fail a robot; failing it again is refused by the leader
        code, body = _post(server.url + "api/fail", {"robot": "R2"})
        assert code == 200, body
        assert _until(lambda: source.snapshot()["failed"] == ["R2"], 10)
        with pytest.raises(CommandError) as again:
            source.fail("R2")
        # refused by the leader, unless the mission ended first (R1 alone had one goal left)
        leader_refused = str(again.value) != "the mission is over"
        with pytest.raises(CommandError):
            source.pause()  # no pause in a distributed mission
        assert _until(lambda: source.finished, 90), source.snapshot()["status"]
        snap = source.snapshot()
        assert snap["status"] == "complete" and snap["goals"]["G9"]["state"] == "reached"
        assert {"amended", "failed_by_operator"} <= set(_kinds(source))
        assert ("request_refused" in _kinds(source)) == leader_refused
        events = [json.loads(e) for e in source.events(0)[1]]
        assert all(e.get("operator") == "ops" for e in events if e["event"] == "amended")
    finally:
        server.stop()
        source.stop()
        team.stop()


@pytest.mark.parametrize(
    ("name", "why"), [("a b", "is not a name"), ("R1", "is a robot"), ("x" * 70, "at most")]
)
def test_a_bad_operator_name_is_bad_input(name: str, why: str) -> None:
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "grammps", "console", "--connect", "tcp/127.0.0.1:1",
         "--scenario", "two-cars", "--name", name, "--serve", "0"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert why in proc.stderr and "Traceback" not in proc.stderr
