"""An unreachable goal never takes the feasible rest of the mission with it.

Explicit cost tables need not obey the triangle inequality: a robot may have no path to a goal
although it reaches another goal that has a path to the first. The planner must still plan
every visit that can be made and report only the ones that cannot ("the rest is still
planned").
"""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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


@st.composite
def _independent_parts(draw: st.DrawFn) -> tuple[list[str], TableCosts]:
    """An ``&`` of parts for distinct robots over distinct goals, on a table with holes."""
    n_parts = draw(st.integers(2, 3))
    parts: list[str] = []
    goals: list[str] = []
    for i in range(n_parts):
        k = draw(st.integers(1, 3))
        gs = [f"G{len(goals) + j + 1}" for j in range(k)]
        goals += gs
        op = draw(st.sampled_from([" & ", " -> "]))
        parts.append(f"R{i + 1}({op.join(gs)})")
    cost = st.one_of(st.just(INF), st.floats(1.0, 50.0))
    rg = {f"R{i + 1}": {g: draw(cost) for g in goals} for i in range(n_parts)}
    gg: dict[str, dict[str, float]] = {g: {} for g in goals}
    for a in goals:
        for b in goals:
            if a < b:
                gg[a][b] = gg[b][a] = draw(cost)
    return parts, TableCosts(rg, gg, {r: 1.0 for r in rg})


@settings(max_examples=60, deadline=None)
@given(_independent_parts())
def test_independent_parts_are_planned_as_if_alone(case: tuple[list[str], TableCosts]) -> None:
    """Parts that share no robot and no goal: what the whole plans of each part is what that
    part planned alone plans (a hole in one part never costs another part its goals)."""
    parts, costs = case
    robots = [f"R{i + 1}" for i in range(len(parts))]

    def planned(text: str) -> tuple[dict[str, list[str]], set[str]]:
        plan = MissionPlanner(
            parse_mission(text), robots, costs, params=PlannerParams(time_limit=0.5)
        ).plan()
        return plan.routes, {u.goal for u in plan.unreachable}

    whole_routes, whole_lost = planned(" & ".join(parts))
    for i, part in enumerate(parts):
        routes, lost = planned(part)
        r = robots[i]
        assert whole_routes[r] == routes[r], part
        mine = set(re.findall(r"G\d+", part))
        assert whole_lost & mine == lost, part
