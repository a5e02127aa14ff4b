"""Teams of real `grammps node` processes on loopback reach the goals an in-process run does."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from _team import goals, in_process, team

from grammps.node.launch import Team
from grammps.sim.result import RunResult
from grammps.sim.scenario import shipped_scenarios


def _check_same_goals(name: str, topology: str, **kw: Any) -> RunResult:
    result, codes, t = team(name, topology=topology, **kw)
    check_same_goals(name, result, codes, t)
    return result


def check_same_goals(name: str, result: RunResult, codes: dict[str, int | None], t: Team) -> None:
    """``result`` reaches the goals of the in-process run of ``name``, each once."""
    want = in_process(name)
    logs = {r: t.log(r)[-2000:] for r in codes}
    assert result.summary.completed is want.summary.completed, logs
    assert goals(result) == goals(want), logs
    expected = 0 if want.summary.completed else 1
    assert set(codes.values()) == {expected}, (codes, logs)
    # no visit counted twice
    vs = [(g.goal, g.robot, g.time) for g in result.summary.goals_reached]
    assert len(vs) == len(set(vs))
    s = result.summary.to_dict()
    assert s["distributed"]["missing_reports"] == []
    # the lead passes only from a robot that failed (takeover: R1 breaks down on purpose)
    assert all(c["from"] in s["failed_robots"] for c in s["leader_changes"])
    for node in s["distributed"]["nodes"].values():
        assert node["sent_messages"] > 0 and node["received_bytes"] > 0
        assert "pose" in node["latency_ms"]


# two-cars in the full topology: tests/node/test_hostile.py (the same run, under attack)


def test_takeover_ring_topology_reaches_the_in_process_goals() -> None:
    _check_same_goals("takeover", "ring")


def test_a_scheduled_amendment_is_applied_by_the_leader() -> None:
    # walled-amendment: G3 walled off, dropped at 130 s by the scenario's amendment, G5 added
    result = _check_same_goals("walled-amendment", "full")
    (a,) = result.summary.to_dict()["amendments"]
    assert a["goals"] == ["G5"] and a["mission"] == "(R1 | R2)(G5)"
    assert a["operator"] is None  # scheduled in the scenario, not sent by an operator
    assert "G5" in result.goals


@pytest.mark.slow
@pytest.mark.parametrize("topology", ["full", "ring"])
@pytest.mark.parametrize("name", sorted(shipped_scenarios()))
def test_every_shipped_scenario(name: str, topology: str) -> None:
    _check_same_goals(name, topology)


def test_run_distributed_writes_the_in_process_files(tmp_path: Path) -> None:
    # takeover: two nodes, one of them failing on purpose, through the command line
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            *(sys.executable, "-m", "grammps", "run", "takeover", "--distributed", "--fast"),
            *("--time-scale", "10", "--out", str(out), "--json", "--no-gif"),
        ],
        capture_output=True,
        text=True,
        timeout=150,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout)
    assert summary["completed"] is True
    assert sorted(g["goal"] for g in summary["goals_reached"]) == goals(in_process("takeover"))
    assert {p.name for p in out.iterdir()} == {"summary.json", "events.jsonl", "final.png"}
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    kinds = {e["event"] for e in events}
    assert {"leader", "plan", "goal_reached", "mission_complete"} <= kinds
    assert json.loads((out / "summary.json").read_text()) == summary


def test_the_kernels_are_loaded_once_before_the_nodes_start(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """On a cold cache every node would compile the same kernels at once (minutes on a small
    machine, past the start-up wait): ``run_team`` loads them first, and says so when slow."""
    import grammps.node.launch as launch
    from grammps.sim.scenario import SimScenario, resolve_scenario

    calls: list[str] = []

    def slow_warm(scenario: SimScenario, robot: str | None = None) -> None:
        calls.append("warm")
        import time

        time.sleep(1.3)  # longer than the one second after which the user is told

    def no_start(self: Team) -> None:
        calls.append("start")
        raise RuntimeError("stop here")

    monkeypatch.setattr(launch, "warm_kernels", slow_warm)
    monkeypatch.setattr(Team, "start", no_start)
    sc = SimScenario.load(resolve_scenario("one-car"))
    with pytest.raises(RuntimeError, match="stop here"):
        launch.run_team(
            sc,
            launch.TeamParams(str(resolve_scenario("one-car"))),
            on_compiling=lambda: calls.append("told"),
        )
    assert calls == ["warm", "told", "start"]
