"""The min-max MTSP heuristic's several starts (``SearchParams.starts``) and their crossover."""

from __future__ import annotations

import numpy as np
import pytest

from grammps.errors import InputError
from grammps.planner import mtsp as mtsp_module
from grammps.planner.mtsp import (
    START_ITERATIONS,
    STARTS,
    SearchParams,
    _crossover,
    _evaluate,
    _heuristic,
    _Problem,
    _problem,
    _starts,
    solve_mtsp,
    solve_mtsp_closed,
)
from grammps.planner.stop import MaxIterations


@pytest.fixture(scope="module", autouse=True)
def _compiled_kernels() -> None:
    mtsp_module.warmup()


def closed_problem(rng: np.random.Generator, m: int, n: int, metric: str = "minmax") -> _Problem:
    """``m`` identical robots at a depot, closed tours over ``n`` random goals."""
    pts = rng.random((n + 1, 2)) * 100
    D = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    S = np.tile(D[0, 1:], (m, 1))
    tail = np.tile(D[1:, 0], (m, 1))
    return _problem(S, D[1:, 1:], None, None, None, tail, None, metric)


def as_state(routes: list[list[int]], n: int) -> tuple[np.ndarray, np.ndarray]:
    """Routes in the kernels' layout: ``rt[r] = start, goals..., end``, ``ln[r]`` entries."""
    m = len(routes)
    rt = np.zeros((m, n + 2), np.int64)
    ln = np.zeros(m, np.int64)
    for r, seq in enumerate(routes):
        rt[r, 0] = n + r
        rt[r, 1 : len(seq) + 1] = seq
        rt[r, len(seq) + 1] = n + m + r
        ln[r] = len(seq) + 2
    return rt, ln


def random_routes(rng: np.random.Generator, m: int, n: int) -> list[list[int]]:
    owner = rng.integers(0, m, n)
    perm = rng.permutation(n)
    return [[int(g) for g in perm if owner[g] == r] for r in range(m)]


def is_subsequence(a: list[int], b: list[int]) -> bool:
    it = iter(b)
    return all(x in it for x in a)


def test_bad_start_parameters_are_input_errors() -> None:
    with pytest.raises(InputError, match="starts"):
        SearchParams(starts=0)
    with pytest.raises(InputError, match="crossovers"):
        SearchParams(crossovers=-1)


def test_several_starts_only_for_a_min_max_search_with_a_budget() -> None:
    rng = np.random.default_rng(1)
    pb = closed_problem(rng, 3, 20)
    prm = SearchParams()
    assert _starts(prm, pb, "ils", 1.0, None) == STARTS > 1
    assert _starts(SearchParams(max_iterations=100), pb, "ils", None, None) == STARTS
    # a short budget: fewer starts, each with START_ITERATIONS * n iterations at least
    per = START_ITERATIONS * 20
    assert _starts(prm, pb, "ils", 1.0, None, 10 * per) == STARTS
    assert _starts(prm, pb, "ils", 1.0, None, 2 * per + 1) == 2
    assert _starts(prm, pb, "ils", 1.0, None, per - 1) == 1
    assert _starts(SearchParams(starts=3), pb, "ils", 1.0, None, 1) == 3  # as asked
    assert _starts(prm, pb, "ils", None, None) == 1  # no budget: the patience decides
    assert _starts(prm, pb, "ils", 1.0, [[0], [], []]) == 1  # a warm start is kept
    assert _starts(prm, pb, "anneal", 1.0, None) == 1
    assert _starts(prm, closed_problem(rng, 3, 20, "sum"), "ils", 1.0, None) == 1
    assert _starts(prm, closed_problem(rng, 1, 20), "ils", 1.0, None) == 1
    assert _starts(SearchParams(starts=2), pb, "anneal", None, None) == 2


@pytest.mark.parametrize("interchangeable", [True, False])
def test_a_crossover_child_keeps_its_parents_routes_and_each_goal_once(
    interchangeable: bool,
) -> None:
    rng = np.random.default_rng(2)
    for trial in range(30):
        m, n = int(rng.integers(2, 6)), int(rng.integers(2, 40))
        pb = closed_problem(rng, m, n)
        if not interchangeable:
            pb.S[0] += 1.0  # robot 0 starts elsewhere: routes stay with their robot
        ra, rb = random_routes(rng, m, n), random_routes(rng, m, n)
        state = np.array([trial + 1], np.uint64)
        child = _crossover(pb, state, as_state(ra, n), as_state(rb, n))
        assert len(child) == m
        flat = [g for seq in child for g in seq]
        assert len(flat) == len(set(flat)) and set(flat) <= set(range(n))
        for r, seq in enumerate(child):
            sources = ra + rb if interchangeable else [ra[r], rb[r]]
            assert any(is_subsequence(seq, src) for src in sources)
        # a solution crossed with itself gives it back (its routes, possibly among robots)
        same = _crossover(pb, state, as_state(ra, n), as_state(ra, n))
        if interchangeable:
            assert sorted(same) == sorted(ra)
        else:
            assert same == ra


def test_several_starts_return_the_best_of_them() -> None:
    # the first of four starts is exactly a single start on a quarter of the iterations, so
    # four starts never end worse than that one
    rng = np.random.default_rng(3)
    pb = closed_problem(rng, 3, 40)
    one = SearchParams(max_iterations=200, patience=0, starts=1)
    four = SearchParams(max_iterations=800, patience=0, starts=4, crossovers=1)
    r1, it1 = _heuristic(pb, one, "ils", 5, None, None)
    r4, it4 = _heuristic(pb, four, "ils", 5, None, None)
    assert (it1, it4) == (200, 800)
    v1 = _evaluate(pb, r1, optimal=False, method="ils").value
    v4 = _evaluate(pb, r4, optimal=False, method="ils").value
    assert v4 <= v1 * (1 + 1e-12)
    assert sorted(g for seq in r4 for g in seq) == list(range(40))


def test_several_starts_are_reproducible_under_a_counting_stop() -> None:
    rng = np.random.default_rng(4)
    pb = closed_problem(rng, 4, 30)
    cap = STARTS * START_ITERATIONS * 30  # room for every start
    kw = {"tail": pb.tail, "method": "ils", "seed": 3, "stop": MaxIterations(cap)}
    a = solve_mtsp(pb.S, pb.D, **kw)
    b = solve_mtsp(pb.S, pb.D, **kw)
    assert a.routes == b.routes and a.iterations == b.iterations == cap


def test_a_best_a_hair_above_the_bound_is_polished_to_it_and_ends_the_search() -> None:
    # a far city decides the makespan (there and back) and a city just off the way to it: the
    # energy's travel tie-break keeps that city on the far route, a hair above the bound; the
    # makespan-only polish moves it and meets the bound, which ends the search at once (it
    # ran its whole budget before)
    for seed in (11, 12):
        rng = np.random.default_rng(seed)
        pts = rng.random((31, 2)) * 100
        far = np.array([-300.0, 0.0])
        pts = np.vstack([pts, [far, (pts[0] + far) / 2 + [0.0, 0.5]]])
        D = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
        prm = SearchParams(patience=0)
        sol = solve_mtsp_closed(D, 4, method="ils", time_limit=4.0, params=prm)
        assert sol.optimal and sol.makespan == pytest.approx(2 * D[0, 31], rel=1e-12)
        assert sol.seconds < 2.0
