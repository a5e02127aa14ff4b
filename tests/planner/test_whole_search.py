"""The whole-mission search: one contract, run against the numba kernels and the plain-Python
reference (``whole_reference.py``), with the reference's full enumeration as the oracle."""

from __future__ import annotations

import itertools
import math
import random
from typing import Any, ClassVar

import numpy as np
import pytest
from whole_reference import ReferenceWholeSearch, energy, improving_move

from grammps.mission.metric import Metric
from grammps.planner import _whole_kernels
from grammps.planner.whole import WholeModel, WholeParams, WholeSearch, warmup

METRICS = (Metric(), Metric.parse("sum"), Metric(1.0, 0.5))


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    warmup()


def random_model(seed: int, unknown: bool = True) -> tuple[WholeModel, list[list[int]]]:
    """A chain of two or three stages over random goals (duplicates, asymmetric costs, a few
    unknown legs), robots with their own speeds, clocks and eligibility; and a feasible
    random plan of it (stage by stage per robot)."""
    rng = random.Random(seed)
    m = rng.randint(1, 3)
    K = rng.randint(3, 7)
    pts = np.array([[rng.uniform(0, 10), rng.uniform(0, 10)] for _ in range(K + m)])
    E = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    G = E[:K, :K] * np.array([[rng.uniform(1.0, 1.3) for _ in range(K)] for _ in range(K)])
    np.fill_diagonal(G, 0.0)
    SC = E[K:, :K].copy()
    stages = rng.randint(1, 3)
    sizes = [rng.randint(1, 4) for _ in range(stages)]
    vg: list[int] = []
    el_rows: list[list[bool]] = []
    stage_of: list[int] = []
    for s, n in enumerate(sizes):
        for _ in range(n):
            vg.append(rng.randrange(K))
            row = [rng.random() < 0.7 for _ in range(m)]
            if not any(row):
                row[rng.randrange(m)] = True
            el_rows.append(row)
            stage_of.append(s)
    V = len(vg)
    preds: list[list[int]] = [[] for _ in range(V)]
    for s in range(stages - 1):  # a barrier after each stage but the last
        b = len(preds)
        preds.append([x for x in range(V) if stage_of[x] == s] + ([b - 1] if s else []))
        for x in range(V):
            if stage_of[x] == s + 1:
                preds[x].append(b)
    if rng.random() < 0.3:  # an order inside the first stage
        first = [x for x in range(V) if stage_of[x] == 0]
        if len(first) >= 2:
            preds[first[1]].append(first[0])
    # an unknown leg, never between two goals of consecutive visits of the random plan
    routes: list[list[int]] = [[] for _ in range(m)]
    for x in range(V):
        routes[rng.choice([r for r in range(m) if el_rows[x][r]])].append(x)
    for rt in routes:
        rt.sort(key=lambda x: (stage_of[x], preds[x] != [], x))
    used = {(vg[a], vg[b]) for rt in routes for a, b in itertools.pairwise(rt)}
    a, b = rng.randrange(K), rng.randrange(K)
    if unknown and a != b and (a, b) not in used and rng.random() < 0.5:
        G[a, b] = np.nan
    model = WholeModel(
        goal_cost=G,
        start_cost=SC,
        visit_goal=np.array(vg, np.int64),
        eligible=np.array(el_rows, bool),
        preds=preds,
        speed=np.array([rng.choice([0.5, 1.0, 2.0]) for _ in range(m)]),
        entry_clock=np.array([rng.choice([0.0, 0.0, 3.0]) for _ in range(m)]),
    )
    return model, routes


class WholeContract:
    """What every implementation of the whole-mission search keeps."""

    impl: ClassVar[Any]

    def make(self, model: WholeModel, metric: Metric, **kw: Any) -> Any:
        return self.impl(model, metric, WholeParams(**kw), seed=0)

    @pytest.mark.parametrize("seed", range(40))
    def test_energy_is_the_timeline(self, seed: int) -> None:
        model, routes = random_model(seed)
        metric = METRICS[seed % 3]
        s = self.make(model, metric)
        e = s.set_routes(routes)
        want = energy(model, metric, routes, {x for rt in routes for x in rt}, 0.01)
        assert e == pytest.approx(want[0], rel=1e-12, abs=1e-12) or e == want[0] == math.inf
        assert s.cost == pytest.approx(want[1], rel=1e-12, abs=1e-12) or s.cost == want[1]

    def test_a_wait_cycle_is_infinite(self) -> None:
        model, _ = random_model(0)
        G = np.zeros((2, 2))
        model = WholeModel(G, np.zeros((1, 2)), np.array([0, 1]), np.ones((2, 1), bool),
                           [[1], []], np.ones(1), np.zeros(1))  # fmt: skip
        s = self.make(model, Metric())
        assert s.set_routes([[0, 1]]) == math.inf  # 0 waits for 1, which comes after it
        assert s.set_routes([[1, 0]]) == 0.0

    @pytest.mark.parametrize("seed", range(40))
    def test_local_search_ends_in_a_local_optimum(self, seed: int) -> None:
        model, routes = random_model(seed)
        metric = METRICS[seed % 3]
        s = self.make(model, metric)
        e0 = s.set_routes(routes)
        s.local_search()
        out = s.routes()
        assert sorted(x for rt in out for x in rt) == sorted(x for rt in routes for x in rt)
        assert all(model.eligible[x, r] for r, rt in enumerate(out) for x in rt)
        assert s.energy <= e0 + 1e-12 * (1 + abs(e0)) or math.isinf(e0)
        want = energy(model, metric, out, {x for rt in out for x in rt}, 0.01)[0]
        assert s.energy == pytest.approx(want, rel=1e-12, abs=1e-12)
        if math.isfinite(s.energy):
            assert improving_move(model, metric, out) is None

    @pytest.mark.parametrize("seed", range(20))
    def test_insertion_places_every_visit_feasibly(self, seed: int) -> None:
        """(Without unknown legs a stage-ordered place always exists.)"""
        model, routes = random_model(seed, unknown=False)
        s = self.make(model, METRICS[seed % 3])
        s.set_routes(routes)
        gone = [x for rt in routes for x in rt][::2]
        s.remove(gone)
        assert s.insert(gone)
        out = s.routes()
        assert sorted(x for rt in out for x in rt) == sorted(x for rt in routes for x in rt)
        assert math.isfinite(s.energy)
        assert all(model.eligible[x, r] for r, rt in enumerate(out) for x in rt)

    @pytest.mark.parametrize("seed", range(20))
    def test_a_switch_is_kept_only_when_it_pays(self, seed: int) -> None:
        model, routes = random_model(seed)
        metric = METRICS[seed % 3]
        s = self.make(model, metric)
        s.set_routes(routes)
        s.local_search()
        before, e0 = s.routes(), s.energy
        x = before[0][0] if before[0] else next(x for rt in before for x in rt)
        kept = s.switch([x], [x])  # the same choice: only a better placement is kept
        if kept:
            assert s.energy < e0
        else:
            assert s.routes() == before and s.energy == e0

    def test_a_move_across_a_barrier_into_another_robot(self) -> None:
        """Two stages, the second a visit of either robot: the search gives it to the robot
        whose first-stage route ends next to it, though another stage lies between."""
        G = np.array([[0, 10, 1], [10, 0, 10], [1, 10, 0.0]])
        model = WholeModel(G, np.array([[0.0, 9, 9], [9, 0.0, 9]]), np.array([0, 1, 2]),
                           np.array([[1, 0], [0, 1], [1, 1]], bool), [[], [], [3], [0, 1]],
                           np.ones(2), np.zeros(2))  # fmt: skip
        s = self.make(model, Metric())
        s.set_routes([[0], [1, 2]])
        s.local_search()
        assert s.routes() == [[0, 2], [1]]
        assert s.cost == pytest.approx(1.0)


class TestKernels(WholeContract):
    impl = WholeSearch


class TestReference(WholeContract):
    impl = ReferenceWholeSearch


def test_the_reference_is_not_the_compiled_search() -> None:
    import whole_reference

    assert hasattr(_whole_kernels.evaluate, "py_func")  # a numba dispatcher
    assert hasattr(_whole_kernels.local_search, "py_func")
    plain = [v for v in vars(whole_reference).values() if hasattr(v, "py_func")]
    assert plain == []
    assert "grammps.planner._whole_kernels" not in whole_reference.__dict__.values()


def test_ruin_and_recreate_never_returns_worse() -> None:
    for seed in range(10):
        model, routes = random_model(seed + 100)
        s = WholeSearch(model, METRICS[seed % 3], seed=seed)
        s.set_routes(routes)
        s.local_search()
        e0 = s.energy
        s.iterate(0.05)
        assert s.energy <= e0 + 1e-12 * (1 + abs(e0))
        want = energy(model, METRICS[seed % 3], s.routes(), {x for rt in routes for x in rt}, 0.01)
        assert s.energy == pytest.approx(want[0], rel=1e-12, abs=1e-12)
