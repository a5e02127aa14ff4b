"""Costs near the float range: right answers while the plan's values fit, a clear error beyond.

A sum of finite costs that overflows to ``inf`` used to look like an unreachable leg: every goal
"infeasible", reported as proved. Now costs up to ~1e300 plan exactly as their scaled-down
copies do, and costs, speeds or weights whose plan values cannot be represented raise
:class:`~grammps.planner.flat.CostRangeError` (a ``ValueError`` and an ``InputError``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grammps.errors import InputError
from grammps.mission.costs import TableCosts
from grammps.mission.metric import Metric
from grammps.mission.parser import parse_mission
from grammps.planner import MissionPlanner
from grammps.planner.flat import CostRangeError
from grammps.planner.mtsp import solve_mtsp
from grammps.planner.tsp import solve_tsp

N = 8
GOALS = [f"G{i}" for i in range(N)]


def _matrices(seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    S = rng.random((2, N)) + 0.1
    D = rng.random((N, N)) + 0.1
    np.fill_diagonal(D, 0.0)
    D[0, 1] = np.inf  # one leg is unreachable: the heuristics' penalty must stay finite
    return S, D


def _costs(scale: float, speeds: dict[str, float] | None = None) -> TableCosts:
    S, D = _matrices()
    S, D = S * scale, D * scale
    rc = {r: {g: float(S[k, i]) for i, g in enumerate(GOALS)} for k, r in enumerate(["R1", "R2"])}
    gc = {
        a: {b: float(D[i, j]) for j, b in enumerate(GOALS) if i != j} for i, a in enumerate(GOALS)
    }
    return TableCosts(rc, gc, speeds=speeds or {})


MISSIONS = [
    f"(R1 | R2)({' & '.join(GOALS)})",
    "R1(G0 & G2) -> R2(G3 & G4)",
    f"R1({' & '.join(GOALS)})",
    "R1(G0) & R2(G1)",
    "(R1 | R2)(G0 -> G2 -> G3)",
]
METRICS = [Metric(), Metric(0, 1), Metric(1, 1), Metric(1000, 1)]


@pytest.mark.parametrize("text", MISSIONS)
@pytest.mark.parametrize("metric", METRICS, ids=lambda m: f"{m.alpha:g},{m.beta:g}")
def test_costs_of_1e300_plan_as_their_scaled_down_copy(text: str, metric: Metric) -> None:
    mission = parse_mission(text)
    small = MissionPlanner(mission, ["R1", "R2"], _costs(1.0), metric).plan()
    big = MissionPlanner(mission, ["R1", "R2"], _costs(1e300), metric).plan()
    assert small.feasible and big.feasible and not big.unreachable
    assert big.routes == small.routes
    assert big.optimal == small.optimal
    assert big.cost is not None and small.cost is not None
    assert big.cost == pytest.approx(small.cost * 1e300, rel=1e-9)


@pytest.mark.parametrize("text", MISSIONS)
@pytest.mark.parametrize("scale", [1e307, 1.5e308])
def test_costs_whose_sums_overflow_are_refused_not_infeasible(text: str, scale: float) -> None:
    planner = MissionPlanner(parse_mission(text), ["R1", "R2"], _costs(scale), Metric(1, 1))
    with pytest.raises(CostRangeError, match="float range") as e:
        planner.plan()
    assert isinstance(e.value, ValueError) and isinstance(e.value, InputError)


def test_weights_that_overflow_with_the_costs_are_refused() -> None:
    planner = MissionPlanner(
        parse_mission("R1(G0) & R2(G1)"), ["R1", "R2"], _costs(1e303), Metric(1e6, 1)
    )
    with pytest.raises(CostRangeError, match="metric weights"):
        planner.plan()


def test_a_tiny_speed_is_not_an_unreachable_goal() -> None:
    costs = _costs(1.0, speeds={"R1": 1e-308, "R2": 1.0})
    with pytest.raises(CostRangeError, match="speed"):
        MissionPlanner(parse_mission("R1(G0)"), ["R1", "R2"], costs).plan()
    with pytest.raises(CostRangeError):
        MissionPlanner(parse_mission("R1(G0 & G2 & G3)"), ["R1", "R2"], costs).plan()


def test_a_sequence_whose_total_overflows_is_refused() -> None:
    """Each piece fits, their chain does not."""
    text = " -> ".join(f"R{1 + k % 2}(G{k})" for k in range(N))
    planner = MissionPlanner(parse_mission(text), ["R1", "R2"], _costs(2e307 / 1.1), Metric())
    with pytest.raises(CostRangeError, match="float range"):
        planner.plan()


@pytest.mark.parametrize("method", ["exact", "ils", "anneal"])
@pytest.mark.parametrize("scale", [1e300, 1e305, 2.0**-900])
def test_solvers_are_scale_invariant(method: str, scale: float) -> None:
    S, D = _matrices(2)
    for metric in ("minmax", "sum", "weighted:1,1"):
        ref = solve_mtsp(S, D, method=method, metric=metric, max_iterations=300)
        got = solve_mtsp(S * scale, D * scale, method=method, metric=metric, max_iterations=300)
        assert got.routes == ref.routes and got.feasible
        assert got.value == pytest.approx(ref.value * scale, rel=1e-9)
    ref1 = solve_tsp(S[0], D, method=method, max_iterations=300)
    got1 = solve_tsp(S[0] * scale, D * scale, method=method, max_iterations=300)
    assert got1.routes == ref1.routes and got1.feasible
    assert got1.value == pytest.approx(ref1.value * scale, rel=1e-9)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"S": np.full((2, 4), 1e308), "D": np.ones((4, 4))},
        {"S": np.ones((2, 4)), "D": np.ones((4, 4)), "speeds": [1e-308, 1.0]},
        {"S": np.ones((2, 4)), "D": np.ones((4, 4)), "t0": [1e308, 0.0]},
        {"S": np.full((2, 4), 1e303), "D": np.ones((4, 4)), "alpha": 1e6, "beta": 1.0},
    ],
)
def test_solvers_refuse_values_beyond_the_float_range(kwargs: dict[str, object]) -> None:
    for method in ("exact", "ils"):
        with pytest.raises(CostRangeError):
            solve_mtsp(method=method, **kwargs)  # type: ignore[arg-type]
    assert math.isfinite(solve_mtsp(np.ones((2, 4)), np.ones((4, 4))).value)
