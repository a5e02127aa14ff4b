"""The CostProvider contract, run against every shipped cost provider: the grid cost provider
over each shipped path planner (D* Lite focused and full-field, the from-scratch Dijkstra),
checked against scipy's Dijkstra on the same grid."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

from grammps.errors import InputError
from grammps.paths import CostProvider, CostProviderFactory, GridCostProvider
from grammps.paths.dijkstra import DijkstraReplanner
from grammps.paths.grid import Changes, GridMap, Point
from paths.paths_oracle import close, path_cost, scipy_field

INF = math.inf

#: every shipped cost provider (name -> factory)
PROVIDERS: dict[str, CostProviderFactory] = {
    "grid-dstar": GridCostProvider,
    "grid-dstar-full-field": partial(GridCostProvider, full_field=True),
    "grid-dijkstra": partial(GridCostProvider, planner_factory=DijkstraReplanner),
}


@pytest.fixture(params=sorted(PROVIDERS))
def make(request: pytest.FixtureRequest) -> CostProviderFactory:
    return PROVIDERS[request.param]


def world(seed: int) -> tuple[GridMap, dict[str, Point], dict[str, Point]]:
    rng = np.random.default_rng(seed)
    costs = rng.choice([1.0, 1.0, 2.0], size=(14, 16))
    costs[rng.random(costs.shape) < 0.2] = INF
    grid = GridMap(costs, (0.0, 0.0), 0.5)
    free = np.argwhere(np.isfinite(costs))
    pick = free[rng.choice(len(free), 6, replace=False)]
    pts = [grid.cell_to_world((int(r), int(c))) for r, c in pick]
    return grid, {f"G{i}": pts[i] for i in range(3)}, {f"R{i}": pts[3 + i] for i in range(3)}


def check(prov: CostProvider, grid: GridMap, goals: dict[str, Point], robots: dict[str, Point]):
    for g, gxy in goals.items():
        field = scipy_field(grid, grid.world_to_cell(gxy))
        for r, rxy in robots.items():
            want = field[grid.world_to_cell(rxy)]
            assert close(prov.robot_to_goal(r, g), want), (r, g)
            path = prov.robot_path(r, g)
            if math.isinf(want):
                assert path == []
            else:
                assert path[0] == grid.world_to_cell(rxy) and path[-1] == grid.world_to_cell(gxy)
                assert close(path_cost(grid, path), want)
        for a, axy in goals.items():
            want = 0.0 if a == g else field[grid.world_to_cell(axy)]
            assert close(prov.goal_to_goal(a, g), want)


def test_every_shipped_path_planner_has_a_provider_here() -> None:
    from grammps.sim import parts

    assert {n.split("-")[1] for n in PROVIDERS} >= set(parts.PATH_PLANNERS)


@pytest.mark.parametrize("seed", range(4))
def test_costs_and_paths_match_scipy(make: CostProviderFactory, seed: int) -> None:
    grid, goals, robots = world(seed)
    prov = make(grid, goals, robots, {"R0": 2.0})
    assert isinstance(prov, CostProvider)
    check(prov, grid, goals, robots)
    assert prov.speed("R0") == 2.0 and prov.speed("R1") == 1.0
    assert prov.planner("G0").cost_to_goal(grid.world_to_cell(goals["G0"])) == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_changes_moves_and_version(make: CostProviderFactory, seed: int) -> None:
    grid, goals, robots = world(10 + seed)
    prov = make(grid, goals, robots, {})
    rng = np.random.default_rng(seed)
    v = prov.version
    prov.settle()
    assert prov.version == v  # settling changes nothing
    prov.set_speed("R1", 3.0)
    assert prov.version == v and prov.speed("R1") == 3.0
    for _ in range(4):
        k = 10
        cells = np.stack([rng.integers(0, 14, k), rng.integers(0, 16, k)], axis=1)
        # robots and goals stay on traversable cells (how a provider treats a robot on an
        # obstacle is its own business: the grid provider lets it escape to the nearest cell)
        keep = {grid.world_to_cell(p) for p in [*goals.values(), *robots.values()]}
        cells = np.array([c for c in cells.tolist() if tuple(c) not in keep]).reshape(-1, 2)
        changes = Changes(cells, rng.choice([1.0, 3.0, INF], size=len(cells)))
        prov.apply(changes)
        grid = grid.apply(changes)
        assert prov.version > v
        v = prov.version
        assert np.array_equal(prov.grid.costs, grid.costs)
        check(prov, grid, goals, robots)
    prov.apply(Changes.empty())
    assert prov.version == v
    # a robot and a goal move to other cells
    prov.apply(Changes.of({(0, 0): 1.0, (13, 15): 1.0}))
    grid = grid.apply(Changes.of({(0, 0): 1.0, (13, 15): 1.0}))
    v = prov.version
    new_r = grid.cell_to_world((0, 0))
    prov.set_robot_position("R2", new_r)
    robots["R2"] = new_r
    assert prov.version > v
    v = prov.version
    new_g = grid.cell_to_world((13, 15))
    prov.set_goal_position("G1", new_g)
    goals["G1"] = new_g
    assert prov.version > v
    check(prov, grid, goals, robots)


def test_bad_names_positions_and_speeds_are_input_errors(make: CostProviderFactory) -> None:
    grid = GridMap(np.ones((4, 4)))
    prov = make(grid, {"G": (0.5, 0.5)}, {"R": (3.5, 3.5)}, {})
    for call in (
        lambda: prov.robot_to_goal("X", "G"),
        lambda: prov.robot_to_goal("R", "X"),
        lambda: prov.goal_to_goal("G", "X"),
        lambda: prov.speed("X"),
        lambda: prov.robot_path("X", "G"),
        lambda: prov.planner("X"),
        lambda: prov.set_robot_position("R", (9.0, 0.5)),
        lambda: prov.set_goal_position("G", (math.nan, 0.5)),
        lambda: prov.set_speed("R", 0.0),
        lambda: make(grid, {"G": (9.0, 0.5)}, {}, {}),
        lambda: make(grid, {}, {"R": (0.5, 0.5)}, {"R": -1.0}),
    ):
        with pytest.raises(InputError):
            call()
