"""An unreachable goal never takes the feasible rest of the mission with it.

Explicit cost tables need not obey the triangle inequality: a robot may have no path to a goal
although it reaches another goal that has a path to the first. The planner must still plan
every visit that can be made and report only the ones that cannot ("the rest is still
planned").
"""

from __future__ import annotations

import math

import pytest

from grammps.mission import parse_mission
from grammps.planner import MissionPlanner, PlannerParams, TableCosts

INF = math.inf
ROBOT_GOAL = {"R1": {"G1": 10.0, "G2": 30.0, "G3": 55.0}, "R2": {"G1": 30.0, "G2": 10.0, "G3": INF}}
GOAL_GOAL = {
    ("G1", "G2"): 20.0,
    ("G1", "G3"): 52.0,
    ("G2", "G3"): INF,
}


def _costs() -> TableCosts:
    gg: dict[str, dict[str, float]] = {"G1": {}, "G2": {}, "G3": {}}
    for (a, b), c in GOAL_GOAL.items():
        gg[a][b] = gg[b][a] = c
    return TableCosts(ROBOT_GOAL, gg, {"R1": 1.0, "R2": 2.0})


@pytest.mark.parametrize(
    ("mission", "planned", "unreachable"),
    [
        ("R1(G1) & R2(G3)", {"R1": ["G1"], "R2": []}, ["G3"]),
        ("R1(G1) -> R2(G3)", {"R1": ["G1"], "R2": []}, ["G3"]),
        ("R2(G3) -> R1(G1)", {"R1": ["G1"], "R2": []}, ["G3"]),
        ("R1(G1) & R2(G2 & G3)", {"R1": ["G1"], "R2": ["G2"]}, ["G3"]),
        ("R1(G2) -> R2(G3)", {"R1": ["G2"], "R2": []}, ["G3"]),
    ],
)
def test_the_rest_is_planned(
    mission: str, planned: dict[str, list[str]], unreachable: list[str]
) -> None:
    planner = MissionPlanner(
        parse_mission(mission), ["R1", "R2"], _costs(), params=PlannerParams(time_limit=0.5)
    )
    plan = planner.plan()
    assert sorted({u.goal for u in plan.unreachable}) == unreachable
    assert plan.routes == planned


def _ordered_costs() -> TableCosts:
    """R2 reaches G3 only by way of G2 (no direct path)."""
    return TableCosts(
        {"R1": {"G1": 10.0, "G2": INF, "G3": INF}, "R2": {"G1": INF, "G2": 10.0, "G3": INF}},
        {"G1": {"G2": INF, "G3": INF}, "G2": {"G1": INF, "G3": 5.0}, "G3": {"G1": INF, "G2": 5.0}},
        {"R1": 1.0, "R2": 1.0},
    )


@pytest.mark.parametrize(
    ("mission", "planned", "unreachable"),
    [
        ("R2(G2 -> G3)", {"R1": [], "R2": ["G2", "G3"]}, []),
        ("R2(G3 -> G2)", {"R1": [], "R2": ["G2"]}, ["G3"]),
        ("R1(G1) & R2(G3 -> G2)", {"R1": ["G1"], "R2": ["G2"]}, ["G3"]),
        ("R2(G3) -> R1(G1)", {"R1": ["G1"], "R2": []}, ["G3"]),
    ],
)
def test_an_order_that_cuts_a_goal_off_takes_only_that_goal(
    mission: str, planned: dict[str, list[str]], unreachable: list[str]
) -> None:
    planner = MissionPlanner(
        parse_mission(mission), ["R1", "R2"], _ordered_costs(), params=PlannerParams(time_limit=0.5)
    )
    plan = planner.plan()
    assert sorted({u.goal for u in plan.unreachable}) == unreachable
    assert plan.routes == planned
