"""One stopping-criterion object for every solver: by time, by iterations, combined with |."""

from __future__ import annotations

import itertools
import time
import types

import numpy as np
import pytest

from grammps.errors import InputError
from grammps.mission import parse_mission
from grammps.mission.costs import EuclideanCosts
from grammps.planner import MissionPlanner, PlannerParams
from grammps.planner import mtsp as mtsp_module
from grammps.planner.mtsp import SearchParams, solve_mtsp, solve_mtsp_closed
from grammps.planner.stop import (
    Limits,
    MaxIterations,
    MaxRuntime,
    MultipleCriteria,
    NoImprovement,
    UseBudget,
    check_rule,
    is_deterministic,
    limits,
)
from grammps.planner.tsp import solve_tsp, solve_tsp_closed


def _instance(m: int, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pts = rng.random((m + n, 2)) * 100
    D = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    return D[:m, m:], D[m:, m:]


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    mtsp_module.warmup()


def test_criteria_combine_with_or_and_report_their_limits() -> None:
    crit = MaxRuntime(2.0) | MaxIterations(300) | NoImprovement(iterations=50)
    assert isinstance(crit, MultipleCriteria) and len(crit.criteria) == 3
    assert limits(crit) == Limits(seconds=2.0, iterations=300, stall_iterations=50)
    assert limits(MaxIterations(9) | MaxIterations(4)) == Limits(None, 4, None)
    assert not crit.should_stop(1.0, 0.1, 2.0, iterations=10, stalled_iterations=3)
    assert crit.should_stop(2.0, 0.1, 2.0, iterations=10, stalled_iterations=3)
    assert crit.should_stop(1.0, 0.1, 2.0, iterations=300, stalled_iterations=3)
    assert crit.should_stop(1.0, 0.1, 2.0, iterations=60, stalled_iterations=50)
    assert NoImprovement().fraction == 0.5 and NoImprovement(iterations=5).fraction is None
    assert NoImprovement(0.5) == NoImprovement(fraction=0.5)


def test_only_counting_criteria_are_deterministic() -> None:
    assert is_deterministic(MaxIterations(5))
    assert is_deterministic(MaxIterations(5) | NoImprovement(iterations=2))
    assert not is_deterministic(MaxIterations(5) | MaxRuntime(1.0))
    assert not is_deterministic(NoImprovement(0.5))
    assert not is_deterministic(NoImprovement(0.5, iterations=3))
    assert not is_deterministic(UseBudget())
    assert not is_deterministic(None)


@pytest.mark.parametrize(
    "bad",
    [
        lambda: MaxRuntime(0),
        lambda: MaxRuntime(float("inf")),
        lambda: MaxIterations(0),
        lambda: MaxIterations(2.5),  # type: ignore[arg-type]
        lambda: NoImprovement(iterations=0),
        lambda: NoImprovement(fraction=1.5),
        lambda: MultipleCriteria(()),
    ],
)
def test_bad_criteria_are_refused(bad: object) -> None:
    with pytest.raises(ValueError):
        bad()  # type: ignore[operator]


def test_a_rule_that_cannot_count_iterations_is_refused_clearly() -> None:
    class Old:
        def should_stop(self, elapsed: float, stalled: float, budget: float) -> bool:
            return False

    with pytest.raises(ValueError, match="iterations"):
        check_rule(Old())
    with pytest.raises(ValueError, match="iterations"):
        PlannerParams(stopping=Old())  # type: ignore[arg-type]
    S, D = _instance(2, 8, 0)
    with pytest.raises(InputError, match="iterations"):
        solve_mtsp(S, D, method="ils", stop=Old())  # type: ignore[arg-type]


def test_max_iterations_is_the_same_as_the_shorthand() -> None:
    S, D = _instance(3, 25, 1)
    a = solve_mtsp(S, D, method="ils", seed=3, stop=MaxIterations(40))
    b = solve_mtsp(S, D, method="ils", seed=3, max_iterations=40)
    assert a.routes == b.routes and a.iterations == b.iterations <= 40


class _LoadedClock:
    """A perf_counter whose steps are large and irregular, as on a loaded machine."""

    def __init__(self, seed: int) -> None:
        self.t = 0.0
        self.rng = np.random.default_rng(seed)

    def perf_counter(self) -> float:
        self.t += float(self.rng.exponential(0.05))
        return self.t


@pytest.mark.parametrize("method", ["ils", "anneal"])
def test_a_counting_criterion_gives_the_same_plan_whatever_the_clock(
    method: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    S, D = _instance(2, 30, 2)
    crit = MaxIterations(60 if method == "ils" else 3000) | NoImprovement(iterations=25)
    free = solve_mtsp(S, D, method=method, seed=5, stop=crit)  # type: ignore[arg-type]
    for k in range(3):
        monkeypatch.setattr(mtsp_module, "time", types.SimpleNamespace(
            perf_counter=_LoadedClock(k).perf_counter))  # fmt: skip
        loaded = solve_mtsp(S, D, method=method, seed=5, stop=crit)  # type: ignore[arg-type]
        assert loaded.routes == free.routes
        assert loaded.iterations == free.iterations


def test_no_improvement_by_iterations_stops_the_search_early() -> None:
    S, D = _instance(1, 30, 3)
    sol = solve_tsp(
        S[0], D, method="ils", stop=MaxIterations(100_000) | NoImprovement(iterations=5)
    )
    assert 5 <= sol.iterations < 100_000


def test_max_runtime_caps_a_search_like_time_limit() -> None:
    S, D = _instance(1, 60, 4)
    tic = time.perf_counter()
    sol = solve_tsp(S[0], D, method="ils", stop=MaxRuntime(0.3) | UseBudget(),
                    params=SearchParams(patience=0))  # fmt: skip
    took = time.perf_counter() - tic
    assert sol.iterations > 0 and took < 1.5


def test_the_closed_forms_take_the_criterion() -> None:
    _, D = _instance(1, 12, 5)
    a = solve_tsp_closed(D, method="ils", stop=MaxIterations(7))
    b = solve_mtsp_closed(D, 2, method="ils", stop=MaxIterations(7))
    assert a.iterations <= 7 and b.iterations <= 7


def test_the_planner_takes_a_counting_criterion() -> None:
    rng = np.random.default_rng(6)
    goals = {f"G{i + 1}": tuple(rng.random(2) * 50) for i in range(24)}
    robots = {"R1": (0.0, 0.0), "R2": (50.0, 50.0)}
    text = "(R1 | R2)(" + " & ".join(goals) + ")"
    crit = MaxIterations(30) | NoImprovement(iterations=10)
    plans = [
        MissionPlanner(parse_mission(text), list(robots), EuclideanCosts(dict(robots), goals),
                       params=PlannerParams(time_limit=30.0, stopping=crit)).plan()
        for _ in range(2)
    ]  # fmt: skip
    assert plans[0].routes == plans[1].routes
    assert plans[0].feasible


def test_criteria_are_hashable_frozen_values() -> None:
    crit = MaxIterations(3) | NoImprovement(iterations=2)
    assert hash(crit) == hash(MaxIterations(3) | NoImprovement(iterations=2))
    assert len(set(itertools.repeat(crit, 3))) == 1
