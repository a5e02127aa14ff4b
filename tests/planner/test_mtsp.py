"""MTSP component solver, and the kernel contract run against compiled and plain-Python kernels."""

from __future__ import annotations

import doctest
import functools
import itertools
import math
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from data_dir import DATA_DIR
from grammps.errors import InputError
from grammps.mission.metric import Metric
from grammps.planner import _kernels
from grammps.planner import mtsp as mtsp_module
from grammps.planner.mtsp import (
    SearchParams,
    _build,
    _heuristic,
    _problem,
    solve_mtsp,
    solve_mtsp_closed,
)


@pytest.fixture(scope="module", autouse=True)
def _compiled_kernels() -> None:
    """Compile once per machine (parallel workers wait for each other, then load the cache)."""
    mtsp_module.warmup()


# ---------------------------------------------------------------------------------------------
# brute force


def brute_force_mtsp(
    S: np.ndarray,
    D: np.ndarray,
    speeds: np.ndarray,
    t0: np.ndarray,
    elig: np.ndarray,
    tail: np.ndarray,
    tail_idle: np.ndarray,
    metric: Metric,
) -> float:
    """Least metric value over every assignment of goals to robots and every order."""
    m, n = S.shape

    @functools.cache
    def best_path(r: int, goals: frozenset[int]) -> float:
        if not goals:
            return float(tail_idle[r])
        best = math.inf
        for perm in itertools.permutations(goals):
            c = S[r, perm[0]] + sum(D[a, b] for a, b in itertools.pairwise(perm))
            best = min(best, c + tail[r, perm[-1]])
        return best

    best = math.inf
    for owner in itertools.product(range(m), repeat=n):
        if any(not elig[owner[g], g] for g in range(n)):
            continue
        travel = [
            best_path(r, frozenset(g for g in range(n) if owner[g] == r)) / speeds[r]
            for r in range(m)
        ]
        makespan = max(t0[r] + travel[r] for r in range(m))
        best = min(best, metric.cost(makespan, sum(travel)))
    return best


def random_mtsp(
    rng: np.random.Generator, m: int, n: int, *, asym: bool = False, p_inf: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    pts = rng.random((m + n, 2)) * 10
    D = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    if asym:
        D = D + rng.random(D.shape) * 2
        np.fill_diagonal(D, 0)
    if p_inf:
        mask = rng.random(D.shape) < p_inf
        np.fill_diagonal(mask, False)
        D[mask] = np.inf
    return D[:m, m:].copy(), D[m:, m:].copy()


def features(rng: np.random.Generator, m: int, n: int, k: int) -> dict[str, Any]:
    """Speeds, clocks, eligibility and tails, switched on by the bits of k."""
    kw: dict[str, Any] = {}
    if k & 1:
        kw["speeds"] = 0.5 + rng.random(m)
    if k & 2:
        kw["t0"] = rng.random(m) * 4
    if k & 4:
        el = rng.random((m, n)) < 0.7
        el[rng.integers(0, m, n), np.arange(n)] = True
        kw["eligible"] = el
    if k & 8:
        kw["tail"] = rng.random((m, n)) * 4
        kw["tail_idle"] = rng.random(m) * 4
    return kw


def check_solution(sol: Any, m: int, n: int, kw: dict[str, Any]) -> None:
    assert len(sol.routes) == m
    assert sorted(g for r in sol.routes for g in r) == list(range(n))
    el = kw.get("eligible")
    if el is not None:
        for r, route in enumerate(sol.routes):
            assert all(el[r, g] for g in route)


METRICS = [Metric(1, 0), Metric(0, 1), Metric(1, 0.5)]


@pytest.mark.parametrize("k", range(16))
@pytest.mark.parametrize("metric", METRICS, ids=lambda x: x.name)
def test_exact_matches_brute_force(k: int, metric: Metric) -> None:
    rng = np.random.default_rng(k)
    m, n = 2 + k % 2, 5 + (k % 3 == 0)
    S, D = random_mtsp(rng, m, n, asym=bool(k % 3), p_inf=0.1 * (k % 5 == 0))
    kw = features(rng, m, n, k)
    sol = solve_mtsp(S, D, metric=metric, method="exact", **kw)
    pb = _problem(
        S,
        D,
        kw.get("speeds"),
        kw.get("t0"),
        kw.get("eligible"),
        kw.get("tail"),
        kw.get("tail_idle"),
        metric,
    )
    want = brute_force_mtsp(pb.S, pb.D, pb.speeds, pb.t0, pb.elig, pb.tail, pb.tail_idle, metric)
    assert sol.optimal and sol.method == "exact"
    check_solution(sol, m, n, kw)
    if math.isinf(want):
        assert math.isinf(sol.value)
    else:
        assert sol.value == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("method", ["ils", "anneal"])
@pytest.mark.parametrize("k", range(0, 16, 3))
@pytest.mark.parametrize("metric", METRICS, ids=lambda x: x.name)
def test_heuristic_reaches_exact_optimum(method: str, k: int, metric: Metric) -> None:
    rng = np.random.default_rng(50 + k)
    m, n = 2 + k % 3, 9
    S, D = random_mtsp(rng, m, n, asym=bool(k % 2))
    kw = features(rng, m, n, k)
    ex = solve_mtsp(S, D, metric=metric, method="exact", **kw)
    h = solve_mtsp(S, D, metric=metric, method=method, seed=k, **kw)
    check_solution(h, m, n, kw)
    assert not h.optimal
    assert h.value == pytest.approx(ex.value, rel=1e-9)


def test_values_are_consistent() -> None:
    rng = np.random.default_rng(3)
    S, D = random_mtsp(rng, 3, 8)
    kw = features(rng, 3, 8, 15)
    sol = solve_mtsp(S, D, metric="weighted:2,1", method="exact", **kw)
    speeds, t0, tail, tail_idle = kw["speeds"], kw["t0"], kw["tail"], kw["tail_idle"]
    for r, route in enumerate(sol.routes):
        c = 0.0
        for q, g in enumerate(route):
            c += S[r, g] if q == 0 else D[route[q - 1], g]
            assert sol.times[r][q] == pytest.approx(t0[r] + c / speeds[r])
        c += tail[r, route[-1]] if route else tail_idle[r]
        assert sol.travel[r] == pytest.approx(c / speeds[r])
        assert sol.finish[r] == pytest.approx(t0[r] + c / speeds[r])
    assert sol.makespan == pytest.approx(max(sol.finish))
    assert sol.value == pytest.approx(2 * sol.makespan + sum(sol.travel))
    d = sol.to_dict()
    assert d["routes"] == [list(r) for r in sol.routes] and d["optimal"] is True


def test_closed_tours_known_optimum() -> None:
    # depot at 0; two clusters on opposite sides; with 2 robots each takes one (makespan 24)
    xs = [0.0, 10, 11, 12, -10, -11, -12]
    pts = np.array([(x, 0.0) for x in xs])
    D = np.abs(pts[:, None, 0] - pts[None, :, 0])
    for method in ("exact", "ils", "anneal"):
        sol = solve_mtsp_closed(D, 2, method=method)
        assert sol.value == pytest.approx(24.0)
        assert sorted(map(sorted, sol.routes)) == [[1, 2, 3], [4, 5, 6]]
    # min-sum: one robot does everything and the other stays (48 either way); 3 robots too
    sol = solve_mtsp_closed(D, 3, metric="sum", method="ils")
    assert sol.value == pytest.approx(48.0)


def test_reproducible_and_warm_start() -> None:
    rng = np.random.default_rng(4)
    S, D = random_mtsp(rng, 3, 40)
    prm = SearchParams(max_iterations=80, patience=0)
    a = solve_mtsp(S, D, method="ils", seed=5, params=prm)
    b = solve_mtsp(S, D, method="ils", seed=5, params=prm)
    assert a.routes == b.routes and a.value == b.value
    c = solve_mtsp(S, D, method="anneal", seed=5, max_iterations=30000)
    d = solve_mtsp(S, D, method="anneal", seed=5, max_iterations=30000)
    assert c.routes == d.routes
    w = solve_mtsp(S, D, method="ils", warm_start=a.routes, max_iterations=3)
    assert w.value <= a.value + 1e-9
    half = [list(r[: len(r) // 2]) for r in a.routes]
    w = solve_mtsp(S, D, method="ils", warm_start=half, max_iterations=3)
    check_solution(w, 3, 40, {})


def test_time_limit_is_respected() -> None:
    rng = np.random.default_rng(5)
    S, D = random_mtsp(rng, 4, 120)
    sol = solve_mtsp(S, D, method="ils", time_limit=0.4, params=SearchParams(patience=0))
    assert sol.seconds < 0.4 + 0.3
    check_solution(sol, 4, 120, {})


def test_eligibility_and_unreachable_goals() -> None:
    rng = np.random.default_rng(6)
    S, D = random_mtsp(rng, 3, 30)
    el = np.ones((3, 30), bool)
    el[0, :15] = False
    el[1, 10:] = False
    sol = solve_mtsp(S, D, eligible=el, method="ils", max_iterations=50)
    check_solution(sol, 3, 30, {"eligible": el})
    # goal 3 only reachable by robot 1, which may not take it: infeasible
    S2, D2 = random_mtsp(rng, 2, 5)
    S2[0, 3] = np.inf
    D2[:, 3] = np.inf
    el2 = np.ones((2, 5), bool)
    el2[1, 3] = False
    for method in ("exact", "ils"):
        sol = solve_mtsp(S2, D2, eligible=el2, method=method)
        assert math.isinf(sol.value) and not sol.feasible
        check_solution(sol, 2, 5, {"eligible": el2})
    assert solve_mtsp(S2, D2, eligible=el2, method="exact").optimal


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"S": np.ones((2, 3)), "D": np.ones((2, 2))}, "shape"),
        ({"S": np.ones(3), "D": np.ones((3, 3))}, "2-D"),
        ({"S": np.ones((2, 3)), "D": np.ones((3, 3)), "speeds": [1, 0]}, "speeds"),
        ({"S": np.ones((2, 3)), "D": np.ones((3, 3)), "t0": [1, np.inf]}, "t0"),
        ({"S": np.ones((2, 3)), "D": np.ones((3, 3)), "eligible": np.zeros((2, 3))}, "no robot"),
        ({"S": np.ones((2, 3)), "D": np.ones((3, 3)), "metric": "fastest"}, "metric"),
        ({"S": np.ones((2, 3)), "D": np.ones((3, 3)), "warm_start": [[0]]}, "one route"),
        ({"S": np.ones((2, 3)), "D": np.ones((3, 3)), "warm_start": [[0], [7]]}, "index"),
        ({"S": np.ones((2, 19)), "D": np.ones((19, 19)), "method": "exact"}, "limited"),
    ],
)
def test_bad_input_is_input_error(kwargs: dict[str, Any], match: str) -> None:
    S = kwargs.pop("S")
    D = kwargs.pop("D")
    with pytest.raises(InputError, match=match):
        solve_mtsp(S, D, **kwargs)


def test_docstring_examples() -> None:
    assert doctest.testmod(mtsp_module).failed == 0


# ---------------------------------------------------------------------------------------------
# the kernel contract: one test class, run against the compiled kernels and their plain twin


def _state(
    kern: ModuleType, rng: np.random.Generator, m: int, n: int, *, sym: bool
) -> tuple[Any, Any, Any]:
    S, D = random_mtsp(rng, m, n, asym=not sym)
    pb = _problem(
        S,
        D,
        0.5 + rng.random(m),
        rng.random(m),
        None,
        rng.random((m, n)),
        rng.random(m),
        "minmax",
    )
    P, St, _ = _build(pb, SearchParams(), kern)
    perm = rng.permutation(n)
    cuts = np.sort(rng.integers(0, n + 1, m - 1))
    for r, part in enumerate(np.split(perm, cuts)):
        St[0][r, 1 : 1 + len(part)] = part
        St[0][r, 1 + len(part)] = n + m + r
        St[1][r] = len(part) + 2
        kern.rebuild(P, St, r)
    kern.refresh(P, St)
    return pb, P, St


class KernelContract:
    """What every implementation of the kernels must satisfy."""

    kern: ModuleType
    trials = 20

    def test_held_karp_against_permutations(self) -> None:
        rng = np.random.default_rng(0)
        for trial in range(self.trials // 4):
            n = 4 + trial % 3
            S, D = random_mtsp(rng, 1, n, asym=True, p_inf=0.15)
            pred = np.zeros(n, np.int64)
            if trial % 2:
                pred[2] = 1 << 0  # 0 before 2
                pred[3] = 1 << 2  # 2 before 3
            dp = self.kern.hk_open(S[0], D, pred)
            full = (1 << n) - 1
            out = np.zeros(n, np.int64)
            for j in range(n):
                want = math.inf
                for perm in itertools.permutations(range(n)):
                    pos = {g: q for q, g in enumerate(perm)}
                    if perm[-1] != j or any(
                        pos[i] > pos[k] for k in range(n) for i in range(n) if pred[k] >> i & 1
                    ):
                        continue
                    c = S[0, perm[0]] + sum(D[a, b] for a, b in itertools.pairwise(perm))
                    want = min(want, c)
                got = dp[full * n + j]
                assert got == pytest.approx(want, rel=1e-12) or (math.isinf(want) and got == want)
                k = self.kern.hk_path(dp, D, n, full, j, out)
                if math.isinf(want):
                    assert k == 0
                else:
                    assert k == n and out[-1] == j
                    c = S[0, out[0]] + sum(D[a, b] for a, b in itertools.pairwise(out))
                    assert c == pytest.approx(want, rel=1e-12)

    def test_subset_best_and_partitions(self) -> None:
        rng = np.random.default_rng(1)
        for trial in range(self.trials // 4):
            m, n = 2 + trial % 3, 5
            S, D = random_mtsp(rng, m, n)
            tail = rng.random((m, n))
            size = 1 << n
            F = np.full((m, size), np.inf)
            T = np.full((m, size), np.inf)
            for r in range(m):
                nodes = np.arange(n) if r != 1 else np.array([0, 2, 3])
                dp = self.kern.hk_open(
                    S[r, nodes].copy(),
                    D[np.ix_(nodes, nodes)].copy(),
                    np.zeros(len(nodes), np.int64),
                )
                bits = np.array([1 << int(x) for x in nodes], np.int64)
                best = self.kern.subset_best(dp, len(nodes), tail[r, nodes].copy(), 0.25, bits, n)
                for mask in range(size):
                    goals = [g for g in range(n) if mask >> g & 1]
                    if not set(goals) <= set(nodes.tolist()):
                        assert best[mask] == np.inf
                        continue
                    want = (
                        0.25
                        if not goals
                        else min(
                            S[r, p[0]]
                            + sum(D[a, b] for a, b in itertools.pairwise(p))
                            + tail[r, p[-1]]
                            for p in itertools.permutations(goals)
                        )
                    )
                    assert best[mask] == pytest.approx(want, rel=1e-12)
                T[r] = best / (1.0 + r)
                F[r] = 0.1 * r + T[r]
            # brute force over assignments of goals to robots
            cands = []
            for owner in itertools.product(range(m), repeat=n):
                masks = [sum(1 << g for g in range(n) if owner[g] == r) for r in range(m)]
                Ms = max(F[r, masks[r]] for r in range(m))
                Ss = sum(T[r, masks[r]] for r in range(m))
                cands.append((Ms, Ss, masks))
            mk, _, _ = self.kern.partition_lex(F, T, 0)
            assert mk == pytest.approx(min(c[0] for c in cands), rel=1e-12)
            _, sm, _ = self.kern.partition_lex(F, T, 1)
            assert sm == pytest.approx(min(c[1] for c in cands), rel=1e-12)
            mk, sm, subs = self.kern.partition_pareto(F, T, 1.0, 0.7)
            want = min(c[0] + 0.7 * c[1] for c in cands)
            assert mk + 0.7 * sm == pytest.approx(want, rel=1e-12)
            assert sum(int(x) for x in subs) == size - 1
            assert mk == pytest.approx(max(F[r, subs[r]] for r in range(m)), rel=1e-12)

    def test_move_costs_agree_with_full_recomputation(self) -> None:
        rng = np.random.default_rng(2)
        k = self.kern
        for trial in range(self.trials):
            m, n = 1 + trial % 3, 4 + trial % 5
            _, P, S = _state(k, rng, m, n, sym=trial % 2 == 0)
            buf = np.zeros(n + 2, np.int64)
            buf2 = np.zeros(n + 2, np.int64)
            for r in range(m):
                L = S[k.S_LN][r]
                assert S[k.S_C][r] == pytest.approx(k.route_cost(P, S[k.S_RT][r], L), rel=1e-12)
                for i in range(1, L - 1):
                    for j in range(i, L - 1):
                        if j > i:
                            c = k.ev_reverse(P, S, r, i, j)
                            assert c == pytest.approx(
                                k.route_cost(P, buf, k.mat_reverse(S, r, i, j, buf)), rel=1e-12
                            )
                        for p in range(L - 1):
                            if i - 1 <= p <= j:
                                continue
                            for rev in (0, 1):
                                c = k.ev_intra(P, S, r, i, j, p, rev)
                                Lb = k.mat_intra(S, r, i, j, p, rev, buf)
                                assert c == pytest.approx(k.route_cost(P, buf, Lb), rel=1e-12)
            for a, b in itertools.permutations(range(m), 2):
                La, Lb_ = S[k.S_LN][a], S[k.S_LN][b]
                for i1, j1, i2, j2 in itertools.product(
                    range(1, La), range(La - 1), range(1, Lb_), range(Lb_ - 1)
                ):
                    if j1 < i1 - 1 or j2 < i2 - 1:
                        continue
                    r1, r2 = int(rng.integers(2)), int(rng.integers(2))
                    ca, cb = k.ev_exchange(P, S, a, i1, j1, b, i2, j2, r1, r2)
                    l1, l2 = k.mat_exchange(S, a, i1, j1, b, i2, j2, r1, r2, buf, buf2)
                    assert ca == pytest.approx(k.route_cost(P, buf, l1), rel=1e-12)
                    assert cb == pytest.approx(k.route_cost(P, buf2, l2), rel=1e-12)

    def test_local_search_ends_in_a_local_optimum(self) -> None:
        rng = np.random.default_rng(3)
        k = self.kern
        for trial in range(self.trials // 4):
            m, n = 1 + trial % 2, 9
            _, P, S = _state(k, rng, m, n, sym=trial % 2 == 1)
            qa, qin, qs = np.zeros(n, np.int64), np.zeros(n, np.uint8), np.zeros(2, np.int64)
            buf1, buf2, posb = (
                np.zeros(n + 2, np.int64),
                np.zeros(n + 2, np.int64),
                np.zeros(n, np.int64),
            )
            for u in range(n):
                k.push(u, qa, qin, qs)
            # full check: a true local optimum of the granular neighbourhood
            P[k.P_IP][k.I_FULL_CHECK] = 1
            k.local_search(P, S, qa, qin, qs, buf1, buf2, posb, 10**6)
            E = k.energy(P, S)
            tol = 1e-9 * (1 + abs(E))
            for r in range(m):
                L = S[k.S_LN][r]
                for i in range(1, L - 1):
                    for j in range(i + 1, L - 1):
                        c = k.ev_reverse(P, S, r, i, j)
                        assert k.energy_after(P, S, r, c, -1, 0.0) > E - tol
                    for p in range(L - 1):
                        if not i - 1 <= p <= i:
                            c = k.ev_intra(P, S, r, i, i, p, 0)
                            assert k.energy_after(P, S, r, c, -1, 0.0) > E - tol
            for a, b in itertools.permutations(range(m), 2):
                for i in range(1, S[k.S_LN][a] - 1):
                    for q in range(1, S[k.S_LN][b]):
                        ca, cb = k.ev_exchange(P, S, a, i, i, b, q, q - 1, 0, 0)
                        assert k.energy_after(P, S, a, ca, b, cb) > E - tol

    def test_search_reaches_the_optimum_reproducibly(self) -> None:
        rng = np.random.default_rng(4)
        S, D = random_mtsp(rng, 2, 7, asym=True)
        pb = _problem(S, D, [1.0, 1.5], [0.0, 0.5], None, None, None, "minmax")
        exact = solve_mtsp(S, D, speeds=[1.0, 1.5], t0=[0.0, 0.5], method="exact")
        for method, prm in (
            ("ils", SearchParams(max_iterations=30, patience=0)),
            ("anneal", SearchParams(max_iterations=20000)),
        ):
            r1, _ = _heuristic(pb, prm, method, 1, None, None, kern=self.kern)
            r2, _ = _heuristic(pb, prm, method, 1, None, None, kern=self.kern)
            assert r1 == r2
            sol = mtsp_module._evaluate(pb, r1, optimal=False, method=method)
            assert sol.value == pytest.approx(exact.value, rel=1e-9)


class TestCompiledKernels(KernelContract):
    kern = _kernels


class TestPythonKernels(KernelContract):
    kern = _kernels.python_kernels()
    trials = 8


def test_compiled_and_python_kernels_search_identically() -> None:
    rng = np.random.default_rng(9)
    S, D = random_mtsp(rng, 3, 12)
    pb = _problem(S, D, None, None, None, None, None, "minmax")
    py = _kernels.python_kernels()
    for method, prm in (
        ("ils", SearchParams(max_iterations=15, patience=0)),
        ("anneal", SearchParams(max_iterations=2000)),
    ):
        a = _heuristic(pb, prm, method, 7, None, None, kern=_kernels)
        b = _heuristic(pb, prm, method, 7, None, None, kern=py)
        assert a == b


@pytest.mark.slow
@pytest.mark.skipif(
    not (DATA_DIR / "tsp").exists(),
    reason="benchmark data not available",
)
def test_eil51_three_robots_within_one_percent() -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    import _data

    D = _data.euclidean(_data.mtsplib("eil51", 3).coords)
    sol = solve_mtsp_closed(D, 3, method="ils", time_limit=10, params=SearchParams(patience=0))
    assert sol.value <= 159.57 * 1.01
