"""The min-max lower bound: never above the optimum; a heuristic that meets it is optimal and
stops there."""

from __future__ import annotations

import time

import numpy as np
import pytest
from test_mtsp import check_solution, features, random_mtsp

from grammps.mission.metric import Metric
from grammps.planner.mtsp import SearchParams, _problem, lower_bound, solve_mtsp, solve_mtsp_closed
from grammps.planner.tsp import solve_tsp


@pytest.mark.parametrize("k", range(32))
def test_the_bound_is_never_above_the_exact_optimum(k: int) -> None:
    rng = np.random.default_rng(300 + k)
    m, n = 1 + k % 3, 6 + k % 4
    S, D = random_mtsp(rng, m, n, asym=bool(k % 2), p_inf=0.15 * (k % 5 == 0))
    kw = features(rng, m, n, k)
    pb = _problem(S, D, kw.get("speeds"), kw.get("t0"), kw.get("eligible"), kw.get("tail"),
                  kw.get("tail_idle"), Metric())  # fmt: skip
    ex = solve_mtsp(S, D, method="exact", **kw)
    lb = lower_bound(pb)
    assert lb <= ex.value * (1 + 1e-12)
    h = solve_mtsp(S, D, method="ils", seed=k, max_iterations=50, **kw)
    check_solution(h, m, n, kw)
    if h.optimal:  # only when it meets the bound, and then it is the optimum
        assert h.value == pytest.approx(ex.value, rel=1e-9)


def test_no_bound_for_other_metrics() -> None:
    rng = np.random.default_rng(1)
    S, D = random_mtsp(rng, 2, 8)
    for metric in (Metric(0, 1), Metric(1, 0.5)):
        pb = _problem(S, D, None, None, None, None, None, metric)
        assert lower_bound(pb) == -np.inf
        assert not solve_mtsp(S, D, metric=metric, method="ils", max_iterations=200).optimal


def test_a_plan_at_the_bound_is_optimal_and_ends_the_search() -> None:
    """A far goal forces the makespan (twice its distance): the heuristic proves it and stops
    long before its time limit."""
    rng = np.random.default_rng(7)
    pts = np.vstack([[0.0, 0.0], rng.random((40, 2)) * 10, [[-100.0, 0.0]]])
    D = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    tic = time.perf_counter()
    sol = solve_mtsp_closed(D, 4, method="ils", time_limit=5.0, params=SearchParams(patience=0))
    assert time.perf_counter() - tic < 2.5
    assert sol.optimal and sol.method == "ils"
    assert sol.value == pytest.approx(200.0, rel=1e-12)


def test_tsp_uses_the_bound_too() -> None:
    start = np.array([1.0, 1.0, 5.0])
    D = np.array([[0.0, 1.0, 4.0], [1.0, 0.0, 4.0], [4.0, 4.0, 0.0]])
    tail = np.array([0.0, 0.0, 0.0])
    sol = solve_tsp(start, D, tail=tail, method="ils", max_iterations=20)
    assert sol.value == pytest.approx(6.0)  # start -> 0 -> 1 -> 2 (1 + 1 + 4): no bound at 5
    assert not sol.optimal
