"""Scheduled amendments in scenario files and in the simulator (docs/simulation.md,
"Amendments"): checked at load, applied at their time, recorded in events and the summary."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from grammps.cli import main
from grammps.errors import InputError
from grammps.scenario import Scenario
from grammps.sim.loop import Simulation
from grammps.sim.result import RunSummary
from grammps.sim.scenario import SimScenario

BASE: dict[str, Any] = {
    "name": "amend",
    "seed": 1,
    "world": {"size": [40, 20]},
    "robots": [
        {"name": "R1", "position": [3, 5], "kind": "omni", "speed": 2.0},
        {"name": "R2", "position": [3, 15], "kind": "omni", "speed": 2.0},
    ],
    "goals": [{"name": "G1", "position": [36, 5]}, {"name": "G2", "position": [10, 15]}],
    "mission": "R1(G1) & R2(G2)",
    "amendments": [
        {"time": 4, "mission": "R1(G3) & R2(G2)", "goals": [{"name": "G3", "position": [8, 8]}]}
    ],
}


def _with(**changes: Any) -> dict[str, Any]:
    d = json.loads(json.dumps(BASE))
    d.update(changes)
    return d


def _amendment(**changes: Any) -> dict[str, Any]:
    a = dict(BASE["amendments"][0])
    a.update(changes)
    return _with(amendments=[a])


def _problems(data: dict[str, Any]) -> str:
    with pytest.raises(InputError) as err:
        SimScenario.from_data(data, "s.yaml")
    return str(err.value)


def test_a_scheduled_amendment_replaces_what_is_left() -> None:
    res = Simulation(SimScenario.from_data(BASE, "s.yaml"), record_frames=False).run()
    s = res.summary
    assert s.completed
    reached = {g.goal: g.robot for g in s.goals_reached}
    assert reached == {"G3": "R1", "G2": "R2"}  # G1 dropped before R1 got there, G3 added
    amended = [e for e in res.events if e["event"] == "amended"]
    assert len(amended) == 1
    e = amended[0]
    assert e["time"] == pytest.approx(4.0)
    assert e["mission"] == "R1(G3) & R2(G2)"
    assert e["before"] == "R1(G1) & R2(G2)"
    assert e["goals"] == [{"name": "G3", "position": [8.0, 8.0]}]
    assert e["dropped"] == ["G1"]
    plans = [x for x in res.events if x["event"] == "plan" and x["reason"] == "amendment"]
    assert plans and plans[0]["routes"]["R1"] == ["G3"]
    assert res.goals["G3"] == (8.0, 8.0)  # the new goal is in the record
    assert s["amendments"] == [
        {
            "time": pytest.approx(4.0),
            "mission": "R1(G3) & R2(G2)",
            "before": "R1(G1) & R2(G2)",
            "goals": ["G3"],
        }
    ]
    assert RunSummary.from_dict(json.loads(json.dumps(s.to_dict()))) == s


def test_visits_done_before_stay_and_a_goal_written_again_is_visited_again() -> None:
    data = _amendment(time=8, mission="R2(G2)", goals=[])
    res = Simulation(SimScenario.from_data(data, "s.yaml"), record_frames=False).run()
    visits = [(g.goal, g.robot) for g in res.summary.goals_reached]
    assert res.summary.completed
    assert visits.count(("G2", "R2")) == 2  # reached before t = 8, and again after it
    assert [e["before"] for e in res.events if e["event"] == "amended"] == ["R1(G1)"]


def test_an_amendment_refused_at_run_time_leaves_the_mission_running() -> None:
    """R2 fails on reaching G2 (not known at load): the amendment naming it is refused with
    the command line's message, and the mission goes on as it was."""
    data = _amendment(time=10, mission="R2(G1)", goals=[])
    data["events"] = [{"type": "fail", "robot": "R2", "on_goal": "G2"}]
    res = Simulation(SimScenario.from_data(data, "s.yaml"), record_frames=False).run()
    refused = [e for e in res.events if e["event"] == "amendment_refused"]
    assert len(refused) == 1
    assert "amendments.0.mission:1:1: robot 'R2' has failed" in refused[0]["error"]
    assert not [e for e in res.events if e["event"] == "amended"]
    assert res.summary.completed and res.summary["amendments"] == []
    assert {g.goal for g in res.summary.goals_reached} == {"G1", "G2"}


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"mission": "R1(G3 & "}, "amendments.0.mission:1:"),
        ({"mission": "R9(G3)"}, "amendments.0.mission:1:1: unknown robot 'R9'"),
        ({"mission": "R1(G4)"}, "amendments.0.mission:1:4: unknown goal 'G4'"),
        ({"mission": "R1(G1) & G3"}, "amendments.0.mission:1:10: 'G3' is a goal, not a task"),
        (
            {"goals": [{"name": "G1", "position": [8, 8]}], "mission": "R1(G1)"},
            "amendments.0.goals.0.position: goal 'G1' is known at [36, 5]",
        ),
        (
            {"goals": [{"name": "G3", "position": [8, 8]}, {"name": "G3", "position": [9, 9]}]},
            "amendments.0.goals.1.name: two goals are named 'G3'",
        ),
        ({"goals": [{"name": "G3", "position": [80, 8]}]}, "amendments.0.goals.0.position"),
        ({"goals": [{"name": "3G", "position": [8, 8]}]}, "amendments.0.goals.0.name"),
        ({"time": -1}, "amendments.0.time"),
        ({"time": "soon"}, "amendments.0.time"),
        ({"mision": "R1(G3)"}, "did you mean 'mission'"),
    ],
)
def test_a_bad_amendment_is_a_scenario_error(change: dict[str, Any], expected: str) -> None:
    assert expected in _problems(_amendment(**change))


def test_amendments_see_the_goals_of_earlier_ones_and_caret_the_spot() -> None:
    later = {"time": 9, "mission": "R1(G3 -> G5)"}
    msg = _problems(_with(amendments=[later, BASE["amendments"][0]]))
    assert "amendments.0.mission:1:10: unknown goal 'G5'" in msg
    assert "      R1(G3 -> G5)\n               ^^" in msg  # the line and the caret, indented
    assert "(1 problem)" in msg
    ok = _with(amendments=[{"time": 9, "mission": "R1(G3)"}, BASE["amendments"][0]])
    SimScenario.from_data(ok, "s.yaml")  # G3 comes at t = 4, before t = 9


def test_a_robot_failed_by_then_cannot_be_named() -> None:
    data = _amendment(mission="R1(G3) & R2(G2)")
    data["events"] = [{"type": "fail", "robot": "R2", "at": 2}]
    assert "amendments.0.mission: names robot 'R2', failed by then" in _problems(data)
    data["events"] = [{"type": "fail", "robot": "R2", "at": 0}]
    assert "amendments.0.mission: names robot 'R2', failed by then" in _problems(data)
    data["events"] = [{"type": "fail", "robot": "R2", "at": 5}]
    SimScenario.from_data(data, "s.yaml")


def test_an_amendment_after_the_end_of_the_run_is_refused() -> None:
    data = _amendment(time=700)
    data["sim"] = {"max_time": 600}
    assert "amendments.0.time: 700 s is after sim.max_time (600 s)" in _problems(data)


def test_a_new_goal_must_not_lie_in_a_known_obstacle() -> None:
    data = _amendment()
    data["world"] = {
        "size": [40, 20],
        "obstacles": [{"type": "circle", "center": [8, 8], "radius": 1}],
    }
    data["prior"] = "world"
    assert "amendments.0.goals.0 (G3) lies inside world.obstacles.0" in _problems(data)


def test_the_base_scenario_checks_amendments_too() -> None:
    data = {
        "robots": [{"name": "R1", "position": [0, 0]}],
        "goals": [{"name": "G1", "position": [1, 1]}],
        "amendments": [{"time": 1, "mission": "R1(G2)"}],
    }
    with pytest.raises(InputError, match="unknown goal 'G2'"):
        Scenario.from_data(data, "s.yaml")
    data["amendments"][0]["goals"] = [{"name": "G2", "position": [2, 2]}]
    assert Scenario.from_data(data, "s.yaml").amendments[0].goals[0].name == "G2"


def test_the_command_line_refuses_a_bad_amendment_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(_amendment(mission="R1(G3) & R2(G7)")), encoding="utf-8")
    assert main(["run", str(p), "--no-files"]) == 2
    err = capsys.readouterr().err
    assert "amendments.0.mission:1:13: unknown goal 'G7'" in err
    assert "Traceback" not in err


def test_grammps_run_writes_the_amendment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(BASE), encoding="utf-8")
    assert main(["run", str(p), "--json", "--no-files", "--fast"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [a["mission"] for a in summary["amendments"]] == ["R1(G3) & R2(G2)"]


def test_base_station_amend_refuses_a_goal_off_the_map_and_keeps_its_planners() -> None:
    sim = Simulation(SimScenario.from_data(_with(amendments=[]), "s.yaml"), record_frames=False)
    sim.setup()
    base = sim.base
    assert base.planner is not None
    costs, before = base.costs, base.planner.remaining_mission()
    assert not base.amend("R1(G9)", {"G9": (500.0, 5.0)}, 1.0)
    refused = [e for e in base.events if e["event"] == "amendment_refused"]
    assert len(refused) == 1 and "off the map" in str(refused[0]["error"])
    assert base.costs is costs and base.planner.remaining_mission() == before
    assert "G9" not in base.goals
    assert base.amend("R1(G9) & R2(G2)", {"G9": (20.0, 10.0)}, 1.0)
    assert base.costs is not costs and base.costs is not None
    assert base.costs.planner("G9") is not None  # a path planner for the new goal
    assert base.routes["R1"] == ["G9"] and base.goals["G9"] == (20.0, 10.0)
    sim.shutdown()


def test_idle_robots_wait_for_an_amendment_to_come_but_not_when_none_is_left() -> None:
    """G1 is walled in from the start: without the amendment the run would end idle (exit 1)
    long before t = 60; the robots wait for it, and it completes the mission."""
    walls = [
        {"type": "rect", "center": [36, 5], "size": [6, 0.6]},
        {"type": "rect", "center": [36, 1.5], "size": [6, 0.6]},
        {"type": "rect", "center": [33, 3.3], "size": [0.6, 4]},
        {"type": "rect", "center": [39, 3.3], "size": [0.6, 4]},
    ]
    data = _amendment(time=60, mission="R1(G3)")
    data["goals"][0]["position"] = [36, 3.3]
    data["world"] = {"size": [40, 20], "obstacles": walls}
    data["prior"] = "world"
    res = Simulation(SimScenario.from_data(data, "s.yaml"), record_frames=False).run()
    assert res.completed and res.summary.mission_time > 60
    assert [e["dropped"] for e in res.events if e["event"] == "amended"] == [["G1"]]
    data["events"] = [
        {"type": "fail", "robot": "R1", "on_goal": "G2"},
        {"type": "fail", "robot": "R2", "on_goal": "G2"},
    ]
    data["mission"] = "(R1 & R2)(G2) & R1(G1)"
    res = Simulation(SimScenario.from_data(data, "s.yaml"), record_frames=False).run()
    assert not res.completed
    assert res.summary.sim_time < 60  # nobody is left to take an amendment: no waiting
