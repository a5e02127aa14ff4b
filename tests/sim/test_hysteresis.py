"""Plan adoption hysteresis: the base station keeps the routes being driven unless a new plan
beats them by a margin, and adopts at once when they no longer fit the mission."""

from __future__ import annotations

from typing import Any

import pytest

from grammps.errors import InputError
from grammps.paths.grid import GridMap
from grammps.paths.provider import GridCostProvider
from grammps.sim.base import BaseStation
from grammps.sim.loop import Simulation
from grammps.sim.scenario import SimScenario

ROBOTS = ("R1", "R2")
GOALS = ("G1", "G2", "G3")


# -- the station ------------------------------------------------------------------------------

#: two omni robots, each next to one goal, in an open world
WORLD: dict[str, Any] = {
    "name": "hysteresis",
    "seed": 0,
    "world": {"size": [30, 12]},
    "robots": [
        {"name": "R1", "position": [3.0, 6.0], "kind": "omni", "speed": 1.0},
        {"name": "R2", "position": [27.0, 6.0], "kind": "omni", "speed": 1.0},
    ],
    "goals": [{"name": "G1", "position": [8.0, 6.0]}, {"name": "G2", "position": [22.0, 6.0]}],
    "mission": "(R1 | R2)(G1 & G2)",
    "sim": {"plan_time_limit": 0.2},
}


class Skewed(GridCostProvider):
    """Grid costs with some robot-to-goal legs set by hand."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.legs: dict[tuple[str, str], float] = {}

    def robot_to_goal(self, robot: str, goal: str) -> float:
        return self.legs.get((robot, goal), super().robot_to_goal(robot, goal))


def _station(**sim: float) -> tuple[BaseStation, Skewed]:
    made: list[Skewed] = []

    def factory(grid: GridMap, goals: Any, robots: Any, speeds: Any) -> Skewed:
        made.append(Skewed(grid, goals, robots, speeds))
        return made[-1]

    sc = SimScenario.model_validate({**WORLD, "sim": {**WORLD["sim"], **sim}})
    s = Simulation(sc, cost_provider_factory=factory, record_frames=False)
    s.setup()
    assert s.base.routes == {"R1": ["G1"], "R2": ["G2"]}
    return s.base, made[0]


def _kinds(base: BaseStation, since: int) -> list[str]:
    return [str(e["event"]) for e in base.events[since:]]


@pytest.mark.parametrize("margin", [{}, {"hysteresis_rel": 0.0, "hysteresis_abs": 3.0}])
def test_a_slightly_better_trade_is_not_taken(margin: dict[str, float]) -> None:
    base, costs = _station(**margin)
    # swapping the goals is now 0.1 s better, less than the margin (default: 0.5 s)
    costs.legs.update({("R1", "G1"): 10.0, ("R2", "G2"): 10.0})
    costs.legs.update({("R1", "G2"): 9.9, ("R2", "G1"): 9.9})
    n = len(base.events)
    base.replan(1.0)
    assert base.routes == {"R1": ["G1"], "R2": ["G2"]}
    assert "trade" not in _kinds(base, n) and "keep" in _kinds(base, n)
    keep = next(e for e in base.events[n:] if e["event"] == "keep")
    assert keep["cost"] == pytest.approx(10.0) and keep["new_cost"] == pytest.approx(9.9)
    # the planner follows the routes kept, not its newest plan
    assert base.planner is not None and base.planner.adopted_plan is not None
    adopted = base.planner.adopted_plan.routes
    assert {r: list(adopted.get(r, [])) for r in base.routes} == base.routes
    plan = next(e for e in base.events[n:] if e["event"] == "plan")
    assert plan["adopted"] is False and plan["routes"] == {"R1": ["G2"], "R2": ["G1"]}


def test_without_hysteresis_every_plan_is_adopted() -> None:
    base, costs = _station(hysteresis_rel=0.0, hysteresis_abs=0.0)
    costs.legs.update({("R1", "G1"): 10.0, ("R2", "G2"): 10.0})
    costs.legs.update({("R1", "G2"): 9.0, ("R2", "G1"): 9.0})
    n = len(base.events)
    base.replan(1.0)
    assert base.routes == {"R1": ["G2"], "R2": ["G1"]}
    assert _kinds(base, n).count("trade") == 2


def test_a_trade_better_by_more_than_the_margin_is_taken() -> None:
    base, costs = _station(hysteresis_rel=0.1, hysteresis_abs=0.5)
    costs.legs.update({("R1", "G1"): 10.0, ("R2", "G2"): 10.0})
    costs.legs.update({("R1", "G2"): 8.9, ("R2", "G1"): 8.9})  # 1.1 > max(1.0, 0.5)
    n = len(base.events)
    base.replan(1.0)
    assert base.routes == {"R1": ["G2"], "R2": ["G1"]}
    assert _kinds(base, n).count("trade") == 2 and "keep" not in _kinds(base, n)


def test_routes_made_unreachable_are_replaced_at_once() -> None:
    base, costs = _station(hysteresis_rel=1.0, hysteresis_abs=1e6)
    costs.legs.update({("R1", "G1"): float("inf")})
    n = len(base.events)
    base.replan(1.0)
    assert "G1" in base.routes["R2"]
    assert "keep" not in _kinds(base, n)


def test_a_failure_takes_over_at_once() -> None:
    base, _ = _station(hysteresis_rel=1.0, hysteresis_abs=1e6)
    n = len(base.events)
    base._failure("R1", 1.0)
    assert base.routes["R1"] == [] and sorted(base.routes["R2"]) == ["G1", "G2"]
    assert "takeover" in _kinds(base, n) and "keep" not in _kinds(base, n)


def test_routes_set_from_outside_are_not_kept() -> None:
    """A station resumed with routes it did not plan (a new leader) adopts its own plan."""
    base, _ = _station(hysteresis_rel=1.0, hysteresis_abs=1e6)
    base.routes = {"R1": ["G2"], "R2": ["G1"]}
    base.replan(1.0)
    assert base.routes == {"R1": ["G1"], "R2": ["G2"]}


@pytest.mark.parametrize(
    "changes",
    [
        {"hysteresis_rel": -0.1},
        {"hysteresis_rel": 1.5},
        {"hysteresis_abs": -1.0},
        {"hysteresis_abs": float("nan")},
    ],
)
def test_hysteresis_params_validate(changes: dict[str, float]) -> None:
    sc = SimScenario.model_validate(WORLD)
    with pytest.raises(InputError, match="hysteresis"):
        sc.with_sim(**changes)


def test_a_station_refuses_negative_hysteresis() -> None:
    with pytest.raises(ValueError, match="hysteresis"):
        BaseStation(*([None] * 10), hysteresis=(-1.0, 0.0))  # type: ignore[arg-type]
