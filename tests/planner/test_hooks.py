"""The planner's hooks for a caller that keeps its own plan: ``evaluate`` and ``adopt``."""

from __future__ import annotations

import dataclasses
import math
import random

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from grammps.mission.ast import Mission
from grammps.mission.costs import EuclideanCosts
from grammps.mission.metric import Metric
from grammps.mission.parser import parse_mission
from grammps.mission.reference import evaluate_routes
from grammps.planner.planner import MissionPlanner, PlannerParams
from grammps.planner.result import EventKind, Plan
from mission_gen import METRICS, ROBOTS, costs_for, small_missions, visits, work

FAST = PlannerParams(time_limit=0.2, seed=0)


def _world(n: int, seed: int) -> EuclideanCosts:
    rng = random.Random(seed)
    robots = {r: (rng.uniform(0, 50), rng.uniform(0, 50)) for r in ("R1", "R2", "R3")}
    goals = {f"G{i}": (rng.uniform(0, 50), rng.uniform(0, 50)) for i in range(1, n + 1)}
    goals["D"] = (25.0, 25.0)
    return EuclideanCosts(robots, goals)


MISSIONS = [
    "(R1 | R2 | R3)(G1 & G2 & G3 & G4 & G5 & G6) -> (R1 & R2 & R3)(D)",
    "(R1 | R2)(G1 & G2 & G3) -> (R1 & R2)(D) -> (R1 | R2)(G4 & G5 & G6)",
    "R1(G1 -> G2) | R2(G3 & G4)",
    "(R1 | R2)(G1 | G2) & R3(G3 & G4) & (R1 | R3)(G5)",
    # larger than the branch and bound: planned by the whole-mission search
    "(R1 | R2 | R3)(G1 & G2 & G3 & G4 & G5 & G6 & G7 & G8 & G9 & G10 & G11 & G12 & G13 "
    "& G14) -> (R1 & R2 & R3)(D)",
]


@pytest.mark.parametrize("text", MISSIONS)
@pytest.mark.parametrize("metric", [Metric(), Metric.parse("sum"), Metric(1.0, 0.5)])
def test_evaluate_equals_the_plan_cost(text: str, metric: Metric) -> None:
    costs = _world(14, 3)
    p = MissionPlanner(parse_mission(text), ["R1", "R2", "R3"], costs, metric, FAST)
    plan = p.plan()
    assert plan.cost is not None
    got = p.evaluate(plan.routes)
    assert got is not None and math.isclose(got, plan.cost, rel_tol=1e-12), (got, plan.cost)
    # and after progress: what is left, from where the robots stand now
    r = next(r for r, rt in plan.routes.items() if rt)
    g = plan.routes[r][0]
    costs.set_robot_position(r, costs.goals[g])
    p.goal_reached(r, g)
    p.update_costs()
    again = p.plan()
    got = p.evaluate(again.routes)
    assert again.cost is not None and got is not None
    assert math.isclose(got, again.cost, rel_tol=1e-12)


def test_evaluate_prices_other_routes_by_the_timeline() -> None:
    # R1 drives the rally first and waits for R2: the rally completes at the later arrival
    costs = EuclideanCosts(
        {"R1": (0.0, 0.0), "R2": (10.0, 0.0)},
        {"A": (0.0, 3.0), "B": (10.0, 4.0), "K": (5.0, 0.0), "C": (5.0, 6.0)},
    )
    p = MissionPlanner(parse_mission("(R1 | R2)(A & B) -> (R1 & R2)(K) -> R1(C)"), ["R1", "R2"],
                       costs, Metric(), FAST)  # fmt: skip
    p.plan()
    # R1 does both A and B, then both rally: K completes when R1 gets there
    r1 = 3.0 + math.dist((0, 3), (10, 4)) + math.dist((10, 4), (5, 0))
    want = r1 + math.dist((5, 0), (5, 6))
    got = p.evaluate({"R1": ["A", "B", "K", "C"], "R2": ["K"]})
    assert got is not None and math.isclose(got, want)
    # the same goals in an order the mission forbids (C before the rally) wait forever
    assert p.evaluate({"R1": ["A", "B", "C", "K"], "R2": ["K"]}) is None


@pytest.mark.parametrize(
    "routes",
    [
        {"R1": ["A", "B"], "R2": ["K"]},  # R1's rally and C missing
        {"R1": ["A", "A", "B", "K", "C"], "R2": ["K"]},  # A twice
        {"R1": ["A", "B", "K", "C", "X"], "R2": ["K"]},  # no such goal
        {"R1": ["A", "K", "C"], "R2": ["B", "K", "C"]},  # C is R1's only
        {"R1": ["A", "B", "K", "C"], "R2": ["K"], "R9": ["A"]},  # no such robot
    ],
)
def test_evaluate_rejects_what_is_not_the_rest_of_the_mission(
    routes: dict[str, list[str]],
) -> None:
    costs = EuclideanCosts(
        {"R1": (0.0, 0.0), "R2": (10.0, 0.0)},
        {"A": (0.0, 3.0), "B": (10.0, 4.0), "K": (5.0, 0.0), "C": (5.0, 6.0), "X": (1.0, 1.0)},
    )
    p = MissionPlanner(parse_mission("(R1 | R2)(A & B) -> (R1 & R2)(K) -> R1(C)"), ["R1", "R2"],
                       costs, Metric(), FAST)  # fmt: skip
    p.plan()
    assert p.evaluate(routes) is None


def test_evaluate_after_a_visit_and_a_failure() -> None:
    costs = EuclideanCosts(
        {"R1": (0.0, 0.0), "R2": (10.0, 0.0)}, {"A": (0.0, 3.0), "B": (10.0, 4.0), "C": (5, 5)}
    )
    p = MissionPlanner(parse_mission("(R1 | R2)(A & B & C)"), ["R1", "R2"], costs, Metric(), FAST)
    p.plan()
    costs.set_robot_position("R1", (0.0, 3.0))
    p.goal_reached("R1", "A")
    p.update_costs()
    assert p.evaluate({"R1": ["A", "B", "C"], "R2": []}) is None  # A is done
    got = p.evaluate({"R1": ["C"], "R2": ["B"]})
    assert got is not None and math.isclose(got, max(math.dist((0, 3), (5, 5)), 4.0))
    p.robot_failed("R2")
    assert p.evaluate({"R1": ["C"], "R2": ["B"]}) is None  # R2 is out
    got = p.evaluate({"R1": ["B", "C"]})
    assert got is not None
    assert math.isclose(got, math.dist((0, 3), (10, 4)) + math.dist((10, 4), (5, 5)))


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])  # fmt: skip
@given(small_missions(), st.integers(0, 10_000), st.randoms(use_true_random=False))
def test_evaluate_matches_the_reference_on_random_routes(
    m: Mission, seed: int, rng: random.Random
) -> None:
    """Routes the planner did not make: shuffled and handed to other robots."""
    assume(visits(m) <= 5 and work(m) <= 500)
    costs = costs_for(seed)
    metric = METRICS[seed % len(METRICS)]
    p = MissionPlanner(m, ROBOTS, costs, metric, FAST)
    plan = p.plan()
    assume(plan.cost is not None)
    goals = [g for rt in plan.routes.values() for g in rt]
    assume(len(set(goals)) == len(goals))  # one visit per goal: the match is unambiguous
    rng.shuffle(goals)
    routes: dict[str, list[str]] = {r: [] for r in ROBOTS}
    for g in goals:
        routes[rng.choice(ROBOTS)].append(g)
    got = p.evaluate(routes)
    want = evaluate_routes(m, costs, routes, metric)
    if got is None:
        assert math.isinf(want)
    else:
        assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-12), (m, routes, got, want)


def _two_rooms() -> tuple[MissionPlanner, EuclideanCosts]:
    costs = EuclideanCosts({"R1": (0.0, 0.0), "R2": (1.0, 0.0)}, {"G": (5.0, 0.0), "H": (6, 0)})
    # two visits of G, one each or both by one robot
    p = MissionPlanner(parse_mission("(R1 | R2)(G) & (R1 | R2)(G) & (R1 | R2)(H)"),
                       ["R1", "R2"], costs, Metric(), FAST)  # fmt: skip
    return p, costs


def test_goal_reached_matches_the_adopted_plan() -> None:
    p, _ = _two_rooms()
    new = p.plan()
    comps = p.plannable.components
    g1, g2 = [s for rt in new.slots.values() for s in rt if comps[s[0]].slots[s[1]].goal == "G"]
    r = next(r for r, rt in new.slots.items() if g1 in rt)
    # the robots drive a plan with the two visits of G swapped: r's first G is the other one
    swap = {g1: g2, g2: g1}
    kept = dataclasses.replace(
        new, slots={q: [swap.get(s, s) for s in rt] for q, rt in new.slots.items()}
    )
    mine = next(s for s in new.slots[r] if s in swap)
    p.adopt(kept)
    assert p.adopted_plan is kept and p.last_plan is new
    p.goal_reached(r, "G")
    assert swap[mine] in p.done and mine not in p.done
    p.plan()  # a new plan is adopted again
    assert p.adopted_plan is p.last_plan


def test_assignments_and_failures_follow_the_adopted_plan() -> None:
    costs = EuclideanCosts({"R1": (0.0, 0.0), "R2": (10.0, 0.0)},
                           {"A": (1.0, 0.0), "B": (9.0, 0.0), "C": (5.0, 0.0)})  # fmt: skip
    p = MissionPlanner(parse_mission("(R1 | R2)(A & B & C)"), ["R1", "R2"], costs, Metric(), FAST)
    new = p.plan()
    assert new.routes["R1"][0] == "A"
    # a plan built outside the planner (no slots): R2 does everything
    kept = Plan({"R1": [], "R2": ["B", "C", "A"]}, {}, None, 0.0, 0.0, False)
    p.adopt(kept)
    assert p.assignments() == {"R1": None, "R2": "B"}
    assert p.adopted_plan is not None and p.adopted_plan.slots["R2"]  # matched to the visits
    assert p.goal_reached("R2", "B")[0].kind is EventKind.GOAL_REACHED
    ev = p.robot_failed("R2")
    assert ev[0].data["unfinished"] == ["C", "A"]  # its visits not done
    with pytest.raises(ValueError, match="not in the team"):
        p.adopt(Plan({"R7": ["A"]}, {}, None, 0.0, 0.0, False))
