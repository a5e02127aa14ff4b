"""Choice components (gtsp / gmtsp): the solvers against brute force, and the planner on them."""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from grammps.mission.ast import And, Goal, Mission, Or, Robot, Task, Then, make
from grammps.mission.costs import EuclideanCosts, TableCosts
from grammps.mission.metric import Metric
from grammps.mission.plannable import Kind
from grammps.mission.reference import evaluate_routes, optimum
from grammps.planner import gtsp
from grammps.planner.components import solve
from grammps.planner.flat import FlatProblem, evaluate
from grammps.planner.planner import MissionPlanner, PlannerParams
from mission_gen import METRICS, ROBOTS, choice_missions, costs_for, visits, work

Groups = list[list[list[int]]]


def inner(
    q: FlatProblem, m: Metric, limit: float, seed: int, ws: Sequence[Sequence[int]] | None
) -> tuple[list[list[int]] | None, bool]:
    res = solve(q, m, time_limit=limit, seed=seed, warm_start=ws)
    return (None, True) if res is None else res


def instance(
    seed: int, items: int, width: int, robots: int = 1, chain: bool = False
) -> tuple[FlatProblem, Groups]:
    """``items`` groups of ``width`` alternative goals at random points (a chain: in order)."""
    rng = np.random.default_rng(seed)
    n = items * width
    pts = rng.random((n, 2)) * 100
    starts = rng.random((robots, 2)) * 100
    G = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    S = np.sqrt(((starts[:, None] - pts[None]) ** 2).sum(-1))
    groups = [[[k * width + j] for j in range(width)] for k in range(items)]
    prec = []
    if chain:
        for k in range(items - 1):
            here, nxt = range(k * width, (k + 1) * width), range((k + 1) * width, (k + 2) * width)
            prec += [(a, b) for a in here for b in nxt]
    p = FlatProblem(
        slot_goal=list(range(n)),
        slot_robots=[list(range(robots))] * n,
        prec=prec,
        start_cost=S,
        goal_cost=G,
        speed=rng.choice([0.5, 1.0, 2.0], size=robots),
    )
    return p, groups


def brute_force(p: FlatProblem, groups: Groups, metric: Metric) -> float:
    """The best value over every choice, assignment of robots and order (tiny problems)."""
    grouped = {s for grp in groups for o in grp for s in o}
    fixed = [s for s in range(len(p.slot_goal)) if s not in grouped]
    best = math.inf
    for combo in itertools.product(*groups):
        chosen = fixed + [s for o in combo for s in o]
        for owner in itertools.product(*(p.slot_robots[s] for s in chosen)):
            mine = [[s for s, o in zip(chosen, owner, strict=True) if o == r]
                    for r in range(p.n_robots)]  # fmt: skip
            for orders in itertools.product(*(itertools.permutations(x) for x in mine)):
                ev = evaluate(p, [list(o) for o in orders], metric)
                if ev is not None:
                    best = min(best, ev.cost)
    return best


def check(p: FlatProblem, groups: Groups, routes: list[list[int]]) -> None:
    """One option of every group visited, and only those slots."""
    on = sorted(s for rt in routes for s in rt)
    grouped = {s for grp in groups for o in grp for s in o}
    want = [s for s in range(len(p.slot_goal)) if s not in grouped]
    for grp in groups:
        taken = [o for o in grp if set(o) <= set(on)]
        assert len(taken) == 1, (grp, on)
        want += taken[0]
    assert on == sorted(want)


@pytest.mark.parametrize("seed", range(12))
def test_one_robot_dp_is_the_brute_force_optimum(seed: int) -> None:
    p, groups = instance(seed, items=3 + seed % 3, width=2, chain=seed % 4 == 1)
    if seed % 3 == 2:
        p.release = 30.0  # the first visit waits for it
        p.entry_clock = [5.0]
    if seed % 5 == 3:
        p.start_cost[0, 1] = math.inf  # unreachable members are skipped
    metric = METRICS[seed % len(METRICS)]
    res = gtsp.solve_choices(p, groups, metric, time_limit=30.0, inner=inner, seed=seed)
    assert res is not None
    routes, optimal = res
    assert optimal
    check(p, groups, routes)
    ev = evaluate(p, routes, metric)
    assert ev is not None
    assert math.isclose(ev.cost, brute_force(p, groups, metric), rel_tol=1e-9)


@pytest.mark.parametrize("seed", range(10))
def test_several_robots_exact_is_the_brute_force_optimum(seed: int) -> None:
    p, groups = instance(seed, items=3, width=2, robots=2, chain=seed % 3 == 0)
    if seed % 2:  # a multi-slot option with an order inside it, and a slot for one robot only
        groups[0] = [[0, 1], [2]]
        groups[1] = [[3], [4, 5]]
        groups = groups[:2]
        p.prec = [(0, 1)]
        p.slot_robots = [[0, 1], [1], [0, 1], [0], [0, 1], [0, 1]]
    metric = METRICS[seed % len(METRICS)]
    res = gtsp.solve_choices(p, groups, metric, time_limit=30.0, inner=inner, seed=seed)
    assert res is not None
    routes, optimal = res
    assert optimal
    check(p, groups, routes)
    ev = evaluate(p, routes, metric)
    assert ev is not None
    assert math.isclose(ev.cost, brute_force(p, groups, metric), rel_tol=1e-9)


def test_no_feasible_choice_is_proved() -> None:
    p, groups = instance(0, items=3, width=2)
    p.start_cost[0, :] = math.inf
    assert gtsp.solve_choices(p, groups, Metric(), time_limit=5.0, inner=inner) is None


def test_chains_of_choices_are_solved_exactly_at_any_length() -> None:
    # the closed item sets of a chain are its prefixes: the program stays small
    p, groups = instance(3, items=150, width=3, chain=True)
    t = time.perf_counter()
    res = gtsp.solve_choices(p, groups, Metric(0, 1), time_limit=30.0, inner=inner)
    assert res is not None and res[1]
    assert time.perf_counter() - t < 20.0
    routes = res[0]
    check(p, groups, routes)
    assert [s // 3 for s in routes[0]] == list(range(150))  # in the chain's order


@pytest.mark.parametrize("seed", range(4))
def test_one_robot_heuristic_finds_the_optimum_on_small_problems(seed: int) -> None:
    p, groups = instance(seed, items=9, width=2)
    exact = gtsp._one_robot_dp(p, 0, groups, Metric(), time.perf_counter() + 30)
    assert exact is not None and exact[0]
    best = gtsp._Best()
    end = time.perf_counter() + 30
    gtsp._one_robot_heuristic(p, 0, groups, Metric(), end, inner, seed, None, best)
    assert best.routes is not None
    check(p, groups, best.routes)
    want = evaluate(p, [exact[1]], Metric())
    assert want is not None
    assert best.cost >= want.cost - 1e-9
    assert best.cost <= want.cost * 1.02  # a local search this small lands on (or near) it


def test_heuristic_is_deterministic_for_a_seed_and_respects_the_time_limit() -> None:
    p, groups = instance(5, items=20, width=2)  # too large for the dynamic program
    a = gtsp.solve_choices(p, groups, Metric(), time_limit=60.0, inner=inner, seed=3)
    b = gtsp.solve_choices(p, groups, Metric(), time_limit=60.0, inner=inner, seed=3)
    assert a is not None and b is not None and not a[1]
    assert a[0] == b[0]
    check(p, groups, a[0])
    p, groups = instance(6, items=300, width=2)
    t = time.perf_counter()
    c = gtsp.solve_choices(p, groups, Metric(), time_limit=0.5, inner=inner)
    assert time.perf_counter() - t < 0.5 + 0.25
    assert c is not None
    check(p, groups, c[0])


def test_several_robots_heuristic_returns_a_valid_choice() -> None:
    p, groups = instance(7, items=15, width=2, robots=3)
    groups[0] = [[0, 1], [2, 3]]  # options of two visits
    del groups[1]
    t = time.perf_counter()
    res = gtsp.solve_choices(p, groups, Metric(), time_limit=1.0, inner=inner)
    assert time.perf_counter() - t < 1.0 + 0.3
    assert res is not None and not res[1]
    check(p, groups, res[0])


# -- the planner on choice components -------------------------------------------------------


def _check_plan(m: Mission, seed: int) -> None:
    costs = costs_for(seed)
    metric = METRICS[seed % len(METRICS)]
    want = optimum(m, costs, metric, ROBOTS)
    plan = MissionPlanner(m, ROBOTS, costs, metric, PlannerParams(time_limit=30.0)).plan()
    if want is None:
        assert plan.cost is None
        return
    if plan.cost is None:  # an unreachable goal set aside: only where the reference needs it
        assert plan.unreachable
        assert math.isinf(want.cost) or any(
            math.isinf(costs.robot_to_goal(rb, u.goal)) for u in plan.unreachable for rb in ROBOTS
        )
        return
    assert plan.optimal
    assert math.isclose(plan.cost, want.cost, rel_tol=1e-9, abs_tol=1e-12), (m, plan, want)
    got = evaluate_routes(m, costs, plan.routes, metric)
    assert math.isclose(got, plan.cost, rel_tol=1e-9, abs_tol=1e-12), (m, plan, got)


@settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(choice_missions(), st.integers(0, 10_000))
def test_planner_matches_reference_on_shared_choices(m: Mission, seed: int) -> None:
    assume(visits(m) <= 6 and work(m) <= 2000)
    _check_plan(m, seed)


def _task(robot: str, *goals: str) -> Task:
    return Task(Robot(robot), make(Or, [Goal(x) for x in goals]))  # type: ignore[arg-type]


def test_twenty_choices_plan_within_the_time_limit() -> None:
    m = make(And, [_task("R1", f"G{2 * i + 1}", f"G{2 * i + 2}") for i in range(20)])
    pts = np.random.default_rng(0).random((40, 2)) * 100
    costs = EuclideanCosts({"R1": (0.0, 0.0)}, {f"G{i + 1}": tuple(pts[i]) for i in range(40)})
    planner = MissionPlanner(m, ["R1"], costs, params=PlannerParams(time_limit=0.5))  # type: ignore[arg-type]
    assert [c.kind for c in planner.plannable.components] == [Kind.GTSP]
    planner.plan()  # kernels compiled or loaded
    t = time.perf_counter()
    plan = planner.replan()
    assert time.perf_counter() - t < 0.5 * 1.1 + 0.2
    route = plan.routes["R1"]
    assert sorted((int(x[1:]) + 1) // 2 for x in route) == list(range(1, 21))


def test_reaching_a_goal_commits_its_option_and_releases_what_follows() -> None:
    # R1((G1 | G2) -> G3) & R1(G4): one gtsp whose G3 waits for the group, not for G1
    m = And((Then((_task("R1", "G1", "G2"), _task("R1", "G3"))), _task("R1", "G4")))
    costs = TableCosts({"R1": {"G1": 9.0, "G2": 1.0, "G3": 2.0, "G4": 3.0}},
                       {"G1": {"G2": 1, "G3": 1, "G4": 1}, "G2": {"G3": 1, "G4": 1},
                        "G3": {"G4": 1}}, symmetric=True)  # fmt: skip
    planner = MissionPlanner(m, ["R1"], costs)
    (c,) = planner.plannable.components
    assert c.kind is Kind.GTSP
    ev = planner.goal_reached("R1", "G3")
    assert [e.kind.value for e in ev] == ["waiting"]  # the group comes first
    assert [e.kind.value for e in planner.goal_reached("R1", "G2")] == ["goal_reached"]
    assert planner.plan().routes["R1"] in (["G3", "G4"], ["G4", "G3"])
    assert [e.kind.value for e in planner.goal_reached("R1", "G3")] == ["goal_reached"]
    events = planner.goal_reached("R1", "G4")
    assert [e.kind.value for e in events] == ["goal_reached", "mission_complete"]


def test_an_unreachable_option_is_skipped_and_a_dead_group_reported() -> None:
    m = And((_task("R1", "G1", "G2"), _task("R1", "G3")))
    rc = {"R1": {"G1": math.inf, "G2": 4.0, "G3": 2.0}}
    gc = {"G1": {"G2": math.inf, "G3": math.inf}, "G2": {"G3": 1.0}}
    plan = MissionPlanner(m, ["R1"], TableCosts(rc, gc, symmetric=True)).plan()
    assert not plan.unreachable and plan.routes["R1"] == ["G3", "G2"]
    rc["R1"]["G2"] = math.inf
    gc["G2"]["G3"] = math.inf
    plan = MissionPlanner(m, ["R1"], TableCosts(rc, gc, symmetric=True)).plan()
    assert sorted(u.goal for u in plan.unreachable) == ["G1", "G2"]
    assert plan.routes["R1"] == ["G3"]


def test_several_robots_share_choices() -> None:
    # (R1 | R2)(G1 | G2) & R1(G3 | G4) & R2(G5): one gmtsp, planned to the reference's optimum
    m = And((Task(Or((Robot("R1"), Robot("R2"))), Or((Goal("G1"), Goal("G2")))),
             _task("R1", "G3", "G4"), _task("R2", "G5")))  # fmt: skip
    costs = costs_for(11)
    planner = MissionPlanner(m, ROBOTS, costs, params=PlannerParams(time_limit=30.0))
    assert [c.kind for c in planner.plannable.components] == [Kind.GMTSP]
    plan = planner.plan()
    want = optimum(m, costs, Metric(), ROBOTS)
    assert want is not None and plan.cost is not None and plan.optimal
    assert math.isclose(plan.cost, want.cost, rel_tol=1e-9)
