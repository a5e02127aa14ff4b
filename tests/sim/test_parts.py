"""The replaceable parts: chosen by name in a scenario (validated), or passed from Python."""

from __future__ import annotations

from pathlib import Path
from typing import Any, get_args

import numpy as np
import pytest
import yaml

from grammps.errors import InputError
from grammps.intercom.transport import InProcessTransport
from grammps.paths.dijkstra import DijkstraReplanner
from grammps.paths.dstar import DStarLite
from grammps.paths.grid import Cell, GridMap
from grammps.paths.planner import PathPlanner
from grammps.paths.provider import GridCostProvider
from grammps.sim import parts
from grammps.sim.base import BaseStation
from grammps.sim.loop import Simulation, start_costs
from grammps.sim.navigator import ArcNavigator, LocalNavigator
from grammps.sim.scenario import (
    NavigatorName,
    PathPlannerName,
    SimRobotSpec,
    SimScenario,
    TransportName,
    is_simulation_data,
)
from grammps.sim.vehicle import Car, Omni, Vehicle

SMALL: dict[str, Any] = {
    "name": "parts",
    "seed": 1,
    "world": {
        "size": [24, 14],
        "obstacles": [{"type": "rect", "center": [12, 5], "size": [1.5, 8]}],
    },
    "robots": [
        {"name": "R1", "position": [2, 4], "kind": "omni", "speed": 1.5},
        {"name": "R2", "position": [2, 10], "kind": "omni", "speed": 1.5},
    ],
    "goals": [
        {"name": "G1", "position": [20, 3]},
        {"name": "G2", "position": [20, 11]},
        {"name": "G3", "position": [8, 12]},
    ],
    "mission": "(R1 | R2)(G1 & G2 & G3)",
    "sim": {"max_time": 120},
}


def _load(tmp_path: Path, data: dict[str, Any]) -> SimScenario:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return SimScenario.load(p)


def test_the_schema_names_exactly_the_built_in_parts() -> None:
    assert set(get_args(PathPlannerName)) == set(parts.PATH_PLANNERS)
    assert set(get_args(NavigatorName)) == set(parts.NAVIGATORS)
    assert set(get_args(TransportName)) == set(parts.TRANSPORTS)


def test_defaults_are_d_star_lite_the_arc_navigator_and_in_process(tmp_path: Path) -> None:
    sc = _load(tmp_path, SMALL)
    assert sc.parts.path_planner == "dstar"
    sim = Simulation(sc, record_frames=False)
    sim.setup()
    try:
        assert isinstance(sim.transport, InProcessTransport) and not sim.transport.serialize
        assert all(isinstance(r.navigator, ArcNavigator) for r in sim.robots)
        assert all(isinstance(r.vehicle, Omni) for r in sim.robots)
        assert sim.base.costs is not None
        assert isinstance(sim.base.costs.planner("G1"), DStarLite)
    finally:
        sim.shutdown()


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("path_planner", "astar", "parts.path_planner: Input should be 'dstar' or 'dijkstra'"),
        ("navigator", "mine.Nav", "parts.navigator: Input should be 'arc'"),
        ("transport", "zenoh", "parts.transport: Input should be 'in-process' or 'serialized'"),
        ("vehicle", "car", "parts.vehicle: unknown field"),
    ],
)
def test_bad_part_names_are_bad_input_naming_the_field(
    tmp_path: Path, field: str, value: str, message: str
) -> None:
    with pytest.raises(InputError) as err:
        _load(tmp_path, {**SMALL, "parts": {field: value}})
    assert message in str(err.value)


def test_a_module_path_is_refused_not_imported(tmp_path: Path) -> None:
    """A scenario names built-in parts only: a dotted path is not imported."""
    with pytest.raises(InputError) as err:
        _load(tmp_path, {**SMALL, "parts": {"path_planner": "os.system"}})
    assert "parts.path_planner" in str(err.value)


def test_parts_makes_a_file_a_simulation_scenario() -> None:
    assert is_simulation_data({"parts": {}})


def test_a_scenario_picks_dijkstra_and_the_serialized_transport(tmp_path: Path) -> None:
    plain = Simulation(_load(tmp_path, SMALL), record_frames=False).run().summary
    chosen = _load(
        tmp_path, {**SMALL, "parts": {"path_planner": "dijkstra", "transport": "serialized"}}
    )
    sim = Simulation(chosen, record_frames=False)
    sim.setup()
    assert sim.base.costs is not None
    assert isinstance(sim.base.costs.planner("G1"), DijkstraReplanner)
    assert isinstance(sim.transport, InProcessTransport) and sim.transport.serialize
    s = sim.run().summary
    assert s["completed"] and plain["completed"]
    assert sorted(g["goal"] for g in s["goals_reached"]) == ["G1", "G2", "G3"]
    # the same costs: the first plan is the same
    first = next(e for e in sim.events if e["event"] == "plan")
    assert first["cost"] == pytest.approx(plain_first_cost(tmp_path))


def plain_first_cost(tmp_path: Path) -> float:
    sim = Simulation(_load(tmp_path, SMALL), record_frames=False)
    sim.setup()
    sim.shutdown()
    return float(next(e for e in sim.events if e["event"] == "plan")["cost"])


def test_start_costs_use_the_scenarios_path_planner(tmp_path: Path) -> None:
    sc = _load(tmp_path, {**SMALL, "parts": {"path_planner": "dijkstra"}})
    costs = start_costs(sc)
    assert isinstance(costs.planner("G2"), DijkstraReplanner)
    d = start_costs(_load(tmp_path, SMALL))
    assert costs.robot_to_goal("R1", "G2") == pytest.approx(d.robot_to_goal("R1", "G2"))


class CountingPlanner:
    """A path planner that counts its queries (D* Lite underneath)."""

    made: list[CountingPlanner]

    def __init__(self, grid: GridMap, goal: Cell, made: list[CountingPlanner]) -> None:
        self._inner = DStarLite(grid, goal)
        self.queries = 0
        made.append(self)

    @property
    def goal(self) -> Cell:
        return self._inner.goal

    def cost_to_goal(self, cell: Cell) -> float:
        self.queries += 1
        return self._inner.cost_to_goal(cell)

    def costs_to_goal(self, cells: Any) -> Any:
        self.queries += 1
        return self._inner.costs_to_goal(cells)

    def path_from(self, cell: Cell, max_cells: int | None = None) -> list[Cell]:
        return self._inner.path_from(cell, max_cells)

    def update(self, changes: Any) -> None:
        self._inner.update(changes)

    def move_goal(self, goal: Cell) -> None:
        self._inner.move_goal(goal)

    def set_focus(self, cells: Any, radius: Any = 0.0) -> None:
        self._inner.set_focus(cells, radius)


def test_python_callers_pass_their_own_factories(tmp_path: Path) -> None:
    made: list[CountingPlanner] = []
    navs: list[str] = []
    vehicles: list[str] = []
    transports: list[InProcessTransport] = []

    def navigator(spec: SimRobotSpec) -> LocalNavigator:
        navs.append(spec.name)
        return ArcNavigator()

    def vehicle(spec: SimRobotSpec) -> Vehicle:
        vehicles.append(spec.name)
        return parts.default_vehicle(spec)

    def transport() -> InProcessTransport:
        transports.append(InProcessTransport(serialize=True))
        return transports[-1]

    sim = Simulation(
        _load(tmp_path, SMALL),
        navigator_factory=navigator,
        vehicle_factory=vehicle,
        transport_factory=transport,
        path_planner_factory=lambda grid, goal: CountingPlanner(grid, goal, made),
        record_frames=False,
    )
    s = sim.run().summary
    assert s["completed"]
    assert sorted(navs) == sorted(vehicles) == ["R1", "R2"]
    assert len(transports) == 1 and sim.transport is transports[0] and transports[0].sent > 0
    assert len(made) == 3 and all(isinstance(p, PathPlanner) for p in made)
    assert all(p.queries > 0 for p in made)


def test_a_cost_provider_factory_reaches_the_base_station(tmp_path: Path) -> None:
    built: list[GridCostProvider] = []

    def costs(grid: GridMap, goals: Any, robots: Any, speeds: Any) -> GridCostProvider:
        built.append(GridCostProvider(grid, goals, robots, speeds, full_field=True))
        return built[-1]

    sim = Simulation(_load(tmp_path, SMALL), cost_provider_factory=costs, record_frames=False)
    sim.setup()
    sim.shutdown()
    assert len(built) == 1 and sim.base.costs is built[0]
    assert isinstance(sim.base, BaseStation) and sim.base.cost_factory is costs


def test_conflicting_factories_are_refused(tmp_path: Path) -> None:
    sc = _load(tmp_path, SMALL)
    with pytest.raises(ValueError, match="not both"):
        Simulation(sc, transport=InProcessTransport(), transport_factory=InProcessTransport)
    with pytest.raises(ValueError, match="not both"):
        Simulation(sc, path_planner_factory=DStarLite, cost_provider_factory=GridCostProvider)


def test_vehicles_by_kind(tmp_path: Path) -> None:
    data = {**SMALL, "robots": [{"name": "R1", "position": [3, 4], "kind": "car"}]}
    data["mission"] = "R1(G1)"
    data["goals"] = [SMALL["goals"][0]]
    sc = _load(tmp_path, data)
    v = parts.default_vehicle(sc.robots[0])
    assert isinstance(v, Car) and isinstance(v, Vehicle)
    assert v.pose == (3.0, 4.0, 0.0)
    with pytest.raises(ValueError):
        Omni(v.params, 0.0, 0.0, 0.0)
    assert np.isclose(v.params.turn_radius, sc.robots[0].turn_radius)
