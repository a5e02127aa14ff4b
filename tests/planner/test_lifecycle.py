"""The planner over a mission's life: goals reached, robots failing, goals becoming unreachable."""

from __future__ import annotations

import math

from grammps.mission.costs import EuclideanCosts, TableCosts
from grammps.mission.parser import parse_mission
from grammps.planner.planner import MissionPlanner
from grammps.planner.result import EventKind


def _line_world() -> EuclideanCosts:
    robots = {"R1": (0.0, 0.0), "R2": (10.0, 0.0)}
    goals = {"G1": (1.0, 0.0), "G2": (2.0, 0.0), "G3": (9.0, 0.0), "G4": (8.0, 0.0)}
    return EuclideanCosts(robots, goals)


def test_goal_reached_prunes_and_replans_from_there() -> None:
    costs = _line_world()
    m = parse_mission("(R1 | R2)(G1 & G2 & G3 & G4)")
    p = MissionPlanner(m, ["R1", "R2"], costs)
    plan = p.plan()
    assert plan.routes == {"R1": ["G1", "G2"], "R2": ["G3", "G4"]}
    assert p.assignments() == {"R1": "G1", "R2": "G3"}
    costs.set_robot_position("R1", (1.0, 0.0))
    events = p.goal_reached("R1", "G1", 1.0)
    assert [e.kind for e in events] == [EventKind.GOAL_REACHED]
    p.update_costs()
    plan = p.plan()
    assert plan.routes["R1"] == ["G2"]
    assert not p.finished


def test_choice_is_committed_once_a_branch_is_started() -> None:
    costs = _line_world()
    m = parse_mission("R1(G1 -> G2) | R2(G3 -> G4)")
    p = MissionPlanner(m, ["R1", "R2"], costs)
    first = p.plan()
    assert first.routes["R1"] == ["G1", "G2"] and first.routes["R2"] == []
    p.goal_reached("R1", "G1")
    # even if R2's branch now looks cheaper, R1's branch was started and is kept
    costs.set_robot_position("R1", (-50.0, 0.0))
    p.update_costs()
    assert p.plan().routes == {"R1": ["G2"], "R2": []}


def test_precedence_makes_a_robot_wait() -> None:
    costs = _line_world()
    m = parse_mission("R1(G1) -> R2(G3)")
    p = MissionPlanner(m, ["R1", "R2"], costs)
    p.plan()
    events = p.goal_reached("R2", "G3")
    assert [e.kind for e in events] == [EventKind.WAITING]
    assert [e.kind for e in p.goal_reached("R1", "G1")] == [EventKind.GOAL_REACHED]
    kinds = [e.kind for e in p.goal_reached("R2", "G3")]
    assert kinds == [EventKind.GOAL_REACHED, EventKind.MISSION_COMPLETE]
    assert p.finished


def test_failed_robot_visits_go_to_the_others() -> None:
    costs = _line_world()
    m = parse_mission("(R1 | R2)(G1 & G2 & G3 & G4)")
    p = MissionPlanner(m, ["R1", "R2"], costs)
    p.plan()
    events = p.robot_failed("R2", 3.0)
    assert events[0].kind is EventKind.ROBOT_FAILED
    assert events[0].data["unfinished"] == ["G3", "G4"]
    plan = p.plan()
    assert sorted(plan.routes["R1"]) == ["G1", "G2", "G3", "G4"]
    assert plan.routes["R2"] == []
    assert p.assignments()["R2"] is None


def test_failed_robot_with_a_mandatory_visit_is_reported_and_the_rest_goes_on() -> None:
    costs = _line_world()
    m = parse_mission("R1(G1) & R2(G3)")
    p = MissionPlanner(m, ["R1", "R2"], costs)
    p.plan()
    p.robot_failed("R2")
    plan = p.plan()
    assert plan.cost is None
    assert [(u.goal, u.reason) for u in plan.unreachable] == [("G3", "no robot left")]
    assert plan.routes["R1"] == ["G1"]


def test_unreachable_goal_is_reported_with_its_clause() -> None:
    inf = math.inf
    costs = TableCosts(
        {"R1": {"G1": 1.0, "G2": inf}, "R2": {"G1": 2.0, "G2": inf}},
        {"G1": {"G2": inf}},
        symmetric=True,
    )
    m = parse_mission("(R1 | R2)(G1 & G2)")
    p = MissionPlanner(m, ["R1", "R2"], costs)
    plan = p.plan()
    assert plan.cost is None
    assert [u.goal for u in plan.unreachable] == ["G2"]
    assert plan.unreachable[0].clause == "(R1 | R2)(G1 & G2)"
    assert plan.routes["R1"] == ["G1"]
    events = p.unreachable_events(plan)
    assert [e.kind for e in events] == [EventKind.UNREACHABLE]
    assert p.unreachable_events(p.plan()) == []  # told once


def test_an_or_with_a_feasible_branch_stays_feasible() -> None:
    inf = math.inf
    costs = TableCosts({"R1": {"G1": inf, "G2": 3.0}}, {"G1": {"G2": inf}}, symmetric=True)
    p = MissionPlanner(parse_mission("R1(G1 | G2)"), ["R1"], costs)
    plan = p.plan()
    assert plan.cost == 3.0 and plan.unreachable == ()
    assert plan.routes == {"R1": ["G2"]}


def test_replan_reuses_unchanged_components() -> None:
    costs = _line_world()
    m = parse_mission("R1(G1 & G2) & R2(G3 & G4)")
    p = MissionPlanner(m, ["R1", "R2"], costs)
    p.plan()
    cached = dict(p._cache.entries)
    costs.set_robot_position("R2", (9.5, 0.0))
    p.update_costs()
    p.plan()
    r1_key = next(k for k in cached if k[0] == "comp" and k[1] == 0)
    assert p._cache.entries[r1_key][1] is cached[r1_key][1]  # R1's component was not re-solved
    r2_key = next(k for k in cached if k[0] == "comp" and k[1] == 1)
    assert p._cache.entries[r2_key][1] is not cached[r2_key][1]
