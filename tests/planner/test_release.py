"""A component whose visits wait for a release (the phase after a rally), solved with tails."""

from __future__ import annotations

import itertools
import math
import random

import numpy as np
import pytest

from grammps.mission.metric import Metric
from grammps.planner import components
from grammps.planner.flat import FlatProblem


def _case(seed: int) -> tuple[FlatProblem, np.ndarray, np.ndarray]:
    rng = random.Random(seed)
    n, m = 6, 2
    pts = [(rng.uniform(0, 10), rng.uniform(0, 10)) for _ in range(n)]
    home = (5.0, 5.0)
    goal = np.array([[math.dist(a, b) for b in pts] for a in pts])
    start = np.array([[math.dist(home, b) for b in pts]] * m)
    p = FlatProblem(
        slot_goal=list(range(n)),
        slot_robots=[[0, 1]] * n,
        prec=[],
        start_cost=start,
        goal_cost=goal,
        speed=np.ones(m),
        entry_pos=[-1] * m,
        entry_clock=[0.0, 4.0],  # robot 0 reached the rally early: it may drive ahead
        release=4.0,
    )
    nxt = (rng.uniform(0, 10), rng.uniform(0, 10))  # where both go next
    tail = np.array([[math.dist(b, nxt) for b in pts]] * m)
    idle = np.array([math.dist(home, nxt)] * m)
    return p, tail, idle


def _makespan(p: FlatProblem, routes: list[list[int]], tail: np.ndarray, idle: np.ndarray) -> float:
    out = 0.0
    for r, rt in enumerate(routes):
        t = p.entry_clock[r]
        if not rt:
            out = max(out, t + idle[r])
            continue
        t = max(t + p.start_cost[r, rt[0]], p.release)  # waits at its first goal
        for a, b in itertools.pairwise(rt):
            t += p.goal_cost[a, b]
        out = max(out, t + tail[r, rt[-1]])
    return out


def _optimum(p: FlatProblem, tail: np.ndarray, idle: np.ndarray) -> float:
    n = len(p.slot_goal)
    best = math.inf
    for perm in itertools.permutations(range(n)):
        for k in range(n + 1):
            best = min(best, _makespan(p, [list(perm[:k]), list(perm[k:])], tail, idle))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_a_binding_release_with_tails_is_solved_exactly(seed: int) -> None:
    p, tail, idle = _case(seed)
    res = components.solve(p, Metric(), time_limit=2.0, seed=0, tail=tail, tail_idle=idle)
    assert res is not None
    routes, optimal = res
    got = _makespan(p, routes, tail, idle)
    want = _optimum(p, tail, idle)
    assert math.isclose(got, want, rel_tol=1e-9), (got, want)
    assert optimal
