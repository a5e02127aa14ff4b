"""Every shipped scenario runs to its end: goals reached once each, nothing hit, nobody too
close, and the events the scenario is about are in the log."""

from __future__ import annotations

import json
from functools import cache

import pytest

from grammps.sim.loop import TIMED_PARTS, Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario, shipped_scenarios

#: scenario -> (completed, unreachable goals, events that must be there)
EXPECT = {
    "one-car": (True, [], {"reorder"}),
    "two-cars": (True, [], {"trade"}),
    "five-omni": (True, [], {"goal_reached"}),
    "takeover": (True, [], {"robot_failed", "takeover", "scheduled_failure"}),
    "walled-goal": (False, ["G3"], {"unreachable"}),
    "walled-amendment": (True, [], {"unreachable", "amended"}),
}


def _goals_to_reach(sc: SimScenario, res: RunResult, unreachable: list[str]) -> list[str]:
    """The scenario's goals and those its amendments brought, less the unreachable ones and
    those an amendment dropped (each to be reached once)."""
    goals = set(sc.goal_names) | {g.name for a in sc.amendments for g in a.goals}
    dropped = {g for e in res.events if e["event"] == "amended" for g in e["dropped"]}
    return sorted(goals - set(unreachable) - dropped)


@cache
def _run(name: str) -> RunResult:
    sc = SimScenario.load(shipped_scenarios()[name])
    return Simulation(sc, record_frames=False).run()


def test_every_shipped_scenario_is_checked() -> None:
    assert set(EXPECT) == set(shipped_scenarios())


@pytest.mark.parametrize("name", sorted(EXPECT))
def test_shipped_scenario(name: str) -> None:
    completed, unreachable, needed = EXPECT[name]
    res = _run(name)
    s = res.summary
    sc = SimScenario.load(shipped_scenarios()[name])
    assert s["completed"] is completed, s
    assert s["unreachable"] == unreachable
    reached = [g["goal"] for g in s["goals_reached"]]
    assert sorted(reached) == _goals_to_reach(sc, res, unreachable), "each goal once"
    assert s["collisions"] == 0
    assert s["too_close"] == 0
    kinds = {e["event"] for e in res.events}
    assert needed <= kinds, kinds
    assert s["mission_time"] < sc.sim.max_time
    json.dumps(res.events, allow_nan=False)
    json.dumps(dict(s), allow_nan=False)
    # the spec's run summary fields
    for key in (
        "scenario",
        "completed",
        "mission_time",
        "goals_reached",
        "distance",
        "failed_robots",
        "unreachable",
        "replans",
    ):
        assert key in s


def test_takeover_goes_to_the_other_robot() -> None:
    res = _run("takeover")
    take = [e for e in res.events if e["event"] == "takeover"]
    assert take and all(e["from"] == "R1" and e["to"] == "R2" for e in take)
    assert res.summary["failed_robots"] == ["R1"]
    by = {g["goal"]: g["robot"] for g in res.summary["goals_reached"]}
    assert by["G1"] == "R1" and {by[g] for g in take[0:1] for g in [g["goal"]]} == {"R2"}


def test_five_robots_share_the_work() -> None:
    res = _run("five-omni")
    robots = {g["robot"] for g in res.summary["goals_reached"]}
    assert len(robots) == 5


def test_crossing_robots_stop_and_wait() -> None:
    sc = SimScenario.model_validate(
        {
            "name": "crossing",
            "world": {"size": [30, 20]},
            "robots": [
                {"name": "R1", "position": [3, 10], "kind": "omni", "speed": 1.0},
                {"name": "R2", "position": [16, 3], "heading": 90, "kind": "omni", "speed": 1.0},
            ],
            "goals": [{"name": "G1", "position": [27, 10]}, {"name": "G2", "position": [16, 17]}],
            "mission": "R1(G1) & R2(G2)",
        }
    )
    sim = Simulation(sc, record_frames=False)
    res = sim.run()
    assert res.completed
    kinds = [e["event"] for e in res.events]
    assert "stop" in kinds and "resume" in kinds
    stop = next(e for e in res.events if e["event"] == "stop")
    assert stop["robot"] == "R2" and stop["for"] == "R1"
    assert res.summary["too_close"] == 0 and res.summary["collisions"] == 0
    # nothing of either robot is left on the shared map (the world is empty but for its walls)
    inner = sim.base.shared.raw[1:-1, 1:-1]
    assert not inner.any()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4])
@pytest.mark.parametrize("name", sorted(EXPECT))
def test_shipped_scenario_other_seeds(name: str, seed: int) -> None:
    completed, unreachable, needed = EXPECT[name]
    sc = SimScenario.load(shipped_scenarios()[name]).with_seed(seed)
    res = Simulation(sc, record_frames=False).run()
    s = res.summary
    assert s["completed"] is completed and s["unreachable"] == unreachable
    assert s["collisions"] == 0 and s["too_close"] == 0
    assert sorted(g["goal"] for g in s["goals_reached"]) == _goals_to_reach(sc, res, unreachable)
    if name == "walled-amendment":  # the walls are found before the amendment or after it
        needed = {"amended"}
    if name != "five-omni":  # which of its events show depends on the rocks
        assert needed <= {e["event"] for e in res.events}


def _record(res: RunResult) -> tuple[dict[str, object], list[dict[str, object]]]:
    """What ``summary.json`` and ``events.jsonl`` hold, less the wall-clock measurements."""
    summary = {k: v for k, v in res.summary.items() if k != "wall_time"}
    events = [{k: v for k, v in e.items() if k != "plan_seconds"} for e in res.events]
    return json.loads(json.dumps(summary)), json.loads(json.dumps(events))


def test_same_scenario_and_seed_give_the_same_run() -> None:
    """The mission planner's heuristics stop by patience, not by the clock, so two runs of a
    scenario with one seed agree exactly: events, times, distances, plans."""
    sc = SimScenario.load(shipped_scenarios()["five-omni"])
    first = _record(_run("five-omni"))
    again = _record(Simulation(sc, record_frames=False).run())
    assert first[0] == again[0]
    assert first[1] == again[1]
    assert sc.sim.plan_time_limit >= 1.0  # a safety cap only


def test_plans_in_the_loop_stop_by_patience_not_by_the_clock() -> None:
    """The simulation's plans cost what their search needs, not a share of the time cap: the
    first five-omni plan (5 robots, 18 goals) takes a small part of sim.plan_time_limit, and
    no plan waits for a wall-clock stopping rule."""
    res = _run("five-omni")
    sc = SimScenario.load(shipped_scenarios()["five-omni"])
    plans = [e for e in res.events if e["event"] == "plan"]
    assert plans[0]["plan_seconds"] < 0.25 * sc.sim.plan_time_limit, plans[0]
    sim = Simulation(sc, record_frames=False)
    assert sim.planner_params().stopping is None
    assert sim.planner_params().time_limit == sc.sim.plan_time_limit


def test_the_wall_time_is_split_into_its_parts() -> None:
    res = _run("five-omni")
    t = res.timing
    assert set(TIMED_PARTS) <= set(t)
    assert all(t[p] >= 0.0 for p in TIMED_PARTS)
    assert sum(t[p] for p in TIMED_PARTS) == pytest.approx(res.wall_time, rel=0.02, abs=0.01)
    for p in ("perception", "map sharing", "path planning", "votes", "mission planner"):
        assert t[p] > 0.0, p
    assert t["navigator"] > 0.0 and t["vehicle"] > 0.0
