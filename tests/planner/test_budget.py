"""The time limit bounds the whole plan, not each part of it.

Timing tests: each plans a large mission with a short limit and checks the wall time around
``MissionPlanner.plan()`` against the goal ``limit * 1.1 + 0.2 s`` with a generous margin for
shared CI cores (``benchmarks/bench_budget.py`` measures the ratio precisely). The kernels are
warmed first: compiling them is not plan time.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Iterator

import numpy as np
import pytest

from grammps.mission.metric import Metric
from grammps.mission.parser import parse_mission
from grammps.planner import MissionPlanner, PlannerParams, mtsp
from grammps.planner.flat import FlatProblem, SearchTimeout, solve_exact
from grammps.planner.tsp import solve_tsp

LIMIT = 0.3


def allowed(limit: float) -> float:
    """The goal (1.1 x limit + 0.2 s), doubled for CPU contention on shared CI machines."""
    return 2 * (1.1 * limit + 0.2)


@pytest.fixture(scope="module", autouse=True)
def _warm() -> Iterator[None]:
    mtsp.warmup()
    yield


class Costs:
    """Straight lines between seeded random positions in a 100 x 100 square."""

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self._pos: dict[str, tuple[float, float]] = {}

    def _at(self, name: str) -> tuple[float, float]:
        if name not in self._pos:
            rng = random.Random(f"{self.seed}:{name}")
            self._pos[name] = (rng.uniform(0, 100), rng.uniform(0, 100))
        return self._pos[name]

    def robot_to_goal(self, robot: str, goal: str) -> float:
        return math.dist(self._at(robot), self._at(goal))

    def goal_to_goal(self, a: str, b: str) -> float:
        return 0.0 if a == b else math.dist(self._at(a), self._at(b))

    def speed(self, robot: str) -> float:
        return 1.0 + 0.25 * (int(robot[1:]) % 3)


def team(robots: list[str]) -> str:
    return robots[0] if len(robots) == 1 else "(" + " | ".join(robots) + ")"


def goals(prefix: str, n: int) -> str:
    return " & ".join(f"{prefix}{k}" for k in range(n))


R = [f"R{i}" for i in range(40)]

MISSIONS = {
    # the case: 12 robots, 60 goals
    "mtsp 12x60": f"{team(R[:12])}({goals('A', 60)})",
    # a long sequence: its pieces were re-evaluated from the start after each one
    "-> 60 TSPs": " -> ".join(f"{R[i % 12]}({goals(f'C{i}_', 5)})" for i in range(60)),
    "-> 20 MTSPs": " -> ".join(f"{team(R[:12])}({goals(f'D{i}_', 6)})" for i in range(20)),
    # many branches: every one was solved, whatever the time
    "| 300 MTSPs": " | ".join(
        f"{team(R[i % 10 : i % 10 + 2])}({goals(f'B{i}_', 5)})" for i in range(300)
    ),
    # an & of many independent parts, each an MTSP that used all the time left
    "& 20 MTSPs": " & ".join(
        f"{team(R[2 * k : 2 * k + 2])}({goals(f'P{k}_', 16)})" for k in range(20)
    ),
}


@pytest.mark.parametrize("name", list(MISSIONS))
def test_plan_time_is_bounded_by_the_limit(name: str) -> None:
    mission = parse_mission(MISSIONS[name])
    planner = MissionPlanner(mission, R, Costs(), params=PlannerParams(time_limit=LIMIT))
    tic = time.perf_counter()
    plan = planner.plan()
    wall = time.perf_counter() - tic
    assert plan.feasible
    assert wall <= allowed(LIMIT), f"{name}: {wall:.2f} s for a {LIMIT} s limit"
    assert plan.plan_seconds <= wall


@pytest.mark.slow
@pytest.mark.parametrize("limit", [0.2, 1.0])
@pytest.mark.parametrize("name", list(MISSIONS))
def test_plan_time_is_bounded_at_other_limits(name: str, limit: float) -> None:
    planner = MissionPlanner(
        parse_mission(MISSIONS[name]), R, Costs(1), params=PlannerParams(time_limit=limit)
    )
    tic = time.perf_counter()
    planner.plan()
    assert time.perf_counter() - tic <= allowed(limit)


def test_a_search_cut_by_the_deadline_is_not_optimal() -> None:
    """Branches never looked at make the plan a best effort; with time for all, the optimum."""
    text = " | ".join(f"{team(R[i : i + 2])}({goals(f'B{i}_', 4)})" for i in range(40))
    short = MissionPlanner(parse_mission(text), R, Costs(), params=PlannerParams(time_limit=1e-3))
    tic = time.perf_counter()
    cut = short.plan()
    assert time.perf_counter() - tic <= allowed(1e-3)
    assert cut.feasible and not cut.optimal
    full = MissionPlanner(parse_mission(text), R, Costs(), params=PlannerParams(time_limit=30))
    best = full.plan()
    assert best.optimal
    assert cut.cost is not None and best.cost is not None and best.cost <= cut.cost + 1e-9


def test_a_sequence_costs_what_its_pieces_cost_from_where_the_previous_left() -> None:
    """The piecewise search evaluates each piece from the state the previous one leaves."""
    text = " -> ".join(f"{R[i % 3]}({goals(f'E{i}_', 3)})" for i in range(8))  # 24 > 12 slots
    costs = Costs(2)
    plan = MissionPlanner(parse_mission(text), R[:3], costs).plan()
    # recompute the timeline by hand: robots drive their routes, a piece starts when the
    # previous one has completed
    at: dict[str, str | None] = dict.fromkeys(R[:3])
    clock = dict.fromkeys(R[:3], 0.0)
    release = 0.0
    order = {r: list(rt) for r, rt in plan.routes.items()}
    for i in range(8):
        piece = {f"E{i}_{k}" for k in range(3)}
        end = release
        for r in R[:3]:
            while order[r] and order[r][0] in piece:
                g = order[r].pop(0)
                here = at[r]
                c = costs.robot_to_goal(r, g) if here is None else costs.goal_to_goal(here, g)
                clock[r] = max(clock[r] + c / costs.speed(r), release)
                at[r] = g
                end = max(end, clock[r])
        release = end
    assert plan.cost == pytest.approx(release, rel=1e-12)


def test_exact_search_without_any_solution_at_its_deadline_still_returns_one() -> None:
    """The branch and bound checks its deadline every few nodes, but finds a first solution."""
    rng = np.random.default_rng(4)
    n, m = 12, 4
    pts = rng.random((n + m, 2)) * 100
    C = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    p = FlatProblem(
        slot_goal=list(range(n)),
        slot_robots=[list(range(m))] * n,
        prec=[(i, i + 1) for i in range(0, n - 1, 2)],
        start_cost=C[n:, :n].copy(),
        goal_cost=C[:n, :n].copy(),
        speed=np.ones(m),
    )
    tic = time.perf_counter()
    with pytest.raises(SearchTimeout) as e:
        solve_exact(p, Metric(), deadline=time.perf_counter())
    assert time.perf_counter() - tic < 0.5
    assert e.value.incumbent is not None


def test_heuristic_routes_keep_a_chain_of_precedences() -> None:
    """A goal inserted while its successor is off the route must still precede that
    successor's successors (the fallback search would otherwise spend the time left)."""
    rng = np.random.default_rng(5)
    n = 30
    pts = rng.random((n + 1, 2)) * 100
    C = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    chain = [(k, k + 1) for k in range(n - 1)]
    for seed in range(3):
        sol = solve_tsp(C[0, 1:], C[1:, 1:], precedence=chain, method="ils", seed=seed)
        assert sol.order == tuple(range(n))
    partial = [(0, 5), (5, 9), (9, 2), (3, 7), (7, 1)]
    sol = solve_tsp(C[0, 1:], C[1:, 1:], precedence=partial, method="ils", max_iterations=200)
    pos = {g: i for i, g in enumerate(sol.order)}
    assert all(pos[a] < pos[b] for a, b in partial)
