"""The cost provider for the mission planner."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from paths_oracle import close, scipy_field

from grammps.errors import InputError
from grammps.mission.metric import TravelCosts
from grammps.paths.grid import Changes, GridMap
from grammps.paths.provider import GridCostProvider

INF = math.inf


def make(
    full: bool = False, focus_robots: bool = False, focus_radius: float = 0.0
) -> tuple[GridMap, GridCostProvider]:
    rng = np.random.default_rng(11)
    costs = rng.choice([1.0, 1.0, 2.0], size=(30, 40))
    costs[rng.random((30, 40)) < 0.2] = INF
    grid = GridMap(costs, origin=(-5.0, 0.0), resolution=0.5)
    free = np.argwhere(np.isfinite(costs))
    pick = free[rng.choice(len(free), 5, replace=False)]
    pts = [grid.cell_to_world((int(r), int(c))) for r, c in pick]
    goals = {"G1": pts[0], "G2": pts[1], "G3": pts[2]}
    robots = {"R1": pts[3], "R2": pts[4]}
    prov = GridCostProvider(
        grid,
        goals,
        robots,
        {"R2": 2.0},
        full_field=full,
        focus_robots=focus_robots,
        focus_radius=focus_radius,
    )
    return grid, prov


def expected(grid: GridMap, prov: GridCostProvider) -> dict[tuple[str, str], float]:
    out = {}
    for g in prov.goals:
        field = scipy_field(grid, prov.goal_cell(g))
        for r in prov.robots:
            out[(r, g)] = field[prov.robot_cell(r)]
        for a in prov.goals:
            out[(a, g)] = 0.0 if a == g else field[prov.goal_cell(a)]
    return out


def check(grid: GridMap, prov: GridCostProvider) -> None:
    want = expected(grid, prov)
    for g in prov.goals:
        for r in prov.robots:
            if grid.traversable(prov.robot_cell(r)):
                assert close(prov.robot_to_goal(r, g), want[(r, g)])
        for a in prov.goals:
            assert close(prov.goal_to_goal(a, g), want[(a, g)])


@pytest.mark.parametrize(("full", "focus_robots"), [(False, False), (False, True), (True, False)])
def test_costs_match_scipy_through_changes_and_moves(full: bool, focus_robots: bool) -> None:
    grid, prov = make(full, focus_robots, focus_radius=2.0)
    assert isinstance(prov, TravelCosts)
    assert prov.speed("R1") == 1.0 and prov.speed("R2") == 2.0
    check(grid, prov)
    rng = np.random.default_rng(1)
    seen = {prov.version}
    for step in range(8):
        k = int(rng.integers(1, 30))
        cells = np.stack([rng.integers(0, 30, k), rng.integers(0, 40, k)], axis=1)
        ch = Changes(cells, rng.choice([1.0, 3.0, INF], size=k))
        grid = grid.apply(ch)
        prov.apply(ch)
        seen.add(prov.version)
        free = np.argwhere(np.isfinite(grid.costs))
        r, c = free[rng.integers(len(free))]
        prov.set_robot_position("R1", grid.cell_to_world((int(r), int(c))))
        if step == 4:
            r, c = free[rng.integers(len(free))]
            prov.set_goal_position("G2", grid.cell_to_world((int(r), int(c))))
        check(grid, prov)
        assert np.array_equal(prov.grid.costs, grid.costs)
    assert len(seen) == 9 and prov.version > 8


def test_version_only_moves_when_costs_may_change() -> None:
    _grid, prov = make()
    v = prov.version
    prov.apply(Changes.empty())
    x, y = prov.robots["R1"]
    prov.set_robot_position("R1", (x + 0.1, y - 0.1))  # same cell
    prov.set_speed("R1", 3.0)
    assert prov.version == v and prov.speed("R1") == 3.0
    prov.set_robot_position("R1", (x + 1.0 if x < 10 else x - 1.0, y))
    assert prov.version == v + 1
    prov.apply(Changes.of({(0, 0): 2.0}))
    assert prov.version == v + 2


def test_robot_inside_obstacle_escapes_to_nearest_free_cell() -> None:
    costs = np.ones((7, 7))
    costs[2:5, 2:5] = INF  # the robot at (3, 3) is buried one cell deep
    grid = GridMap(costs)
    prov = GridCostProvider(grid, {"G": (6.5, 3.5)}, {"R": (3.5, 3.5)})
    field = scipy_field(grid, (3, 6))
    # nearest free cells are two cells away: (3, 1), (1, 3), (3, 5), (5, 3)
    assert prov.robot_to_goal("R", "G") == pytest.approx(2.0 + field[3, 5])
    prov.apply(Changes.of({(3, 5): INF}))
    grid = grid.apply(Changes.of({(3, 5): INF}))
    field = scipy_field(grid, (3, 6))
    best = min(
        math.hypot(i - 3, j - 3) + field[i, j]
        for i in range(7)
        for j in range(7)
        if grid.traversable((i, j)) and math.hypot(i - 3, j - 3) <= 2 + math.sqrt(2) + 1e-9
    )
    assert prov.robot_to_goal("R", "G") == pytest.approx(best)
    everything = GridCostProvider(
        GridMap(np.full((3, 3), INF)), {"G": (0.5, 0.5)}, {"R": (2.5, 2.5)}
    )
    assert math.isinf(everything.robot_to_goal("R", "G"))


def test_goal_inside_obstacle_is_unreachable() -> None:
    grid = GridMap(np.ones((4, 4))).apply(Changes.of({(0, 0): INF}))
    prov = GridCostProvider(grid, {"A": (0.5, 0.5), "B": (3.5, 3.5)}, {"R": (2.5, 2.5)})
    assert math.isinf(prov.robot_to_goal("R", "A"))
    assert math.isinf(prov.goal_to_goal("B", "A"))
    assert math.isinf(prov.goal_to_goal("A", "B"))
    assert prov.goal_to_goal("A", "A") == 0.0
    assert prov.robot_to_goal("R", "B") == pytest.approx(math.sqrt(2.0))


def test_bad_input() -> None:
    grid = GridMap(np.ones((4, 4)))
    with pytest.raises(InputError, match="off the map"):
        GridCostProvider(grid, {"G": (9.0, 0.5)}, {})
    with pytest.raises(InputError, match="off the map"):
        GridCostProvider(grid, {"G": (math.inf, 0.5)}, {})
    with pytest.raises(InputError, match="two numbers"):
        GridCostProvider(grid, {"G": ("a", 0.5)}, {})  # type: ignore[dict-item]
    with pytest.raises(InputError, match="speed"):
        GridCostProvider(grid, {}, {"R": (0.5, 0.5)}, {"R": 0.0})
    with pytest.raises(InputError, match="unknown robot"):
        GridCostProvider(grid, {}, {"R": (0.5, 0.5)}, {"X": 1.0})
    prov = GridCostProvider(grid, {"G": (0.5, 0.5)}, {"R": (3.5, 3.5)})
    with pytest.raises(InputError, match="unknown robot"):
        prov.robot_to_goal("X", "G")
    with pytest.raises(InputError, match="unknown goal"):
        prov.robot_to_goal("R", "X")
    with pytest.raises(InputError, match="unknown goal"):
        prov.planner("X")
    with pytest.raises(InputError, match="speed"):
        prov.set_speed("R", -1.0)
    with pytest.raises(ValueError, match="off the map"):
        prov.apply(Changes.of({(4, 4): 2.0}))
    assert prov.planner("G").goal == (0, 0)


def test_robot_path_has_the_robot_to_goal_cost() -> None:
    grid, prov = make()
    for r in prov.robots:
        for g in prov.goals:
            path = prov.robot_path(r, g)
            assert path[0] == prov.robot_cell(r) and path[-1] == prov.goal_cell(g)
            cost = sum(
                grid.resolution
                * math.hypot(a[0] - b[0], a[1] - b[1])
                * (grid.costs[a] + grid.costs[b])
                / 2
                for a, b in itertools.pairwise(path)
            )
            assert close(cost, prov.robot_to_goal(r, g))


def test_robot_path_escapes_an_obstacle_cell_first() -> None:
    costs = np.ones((6, 8))
    costs[2:5, 2:5] = INF
    grid = GridMap(costs)
    prov = GridCostProvider(grid, {"G": (7.5, 0.5)}, {"R": (3.5, 3.5)})
    path = prov.robot_path("R", "G")
    assert path[0] == (3, 3) and grid.traversable(path[1]) and path[-1] == (0, 7)
    escape = math.hypot(path[1][0] - 3, path[1][1] - 3)
    rest = prov.planner("G").cost_to_goal(path[1])
    assert close(escape + rest, prov.robot_to_goal("R", "G"))
    walled = costs.copy()
    walled[:, 6] = INF
    prov = GridCostProvider(GridMap(walled), {"G": (7.5, 0.5)}, {"R": (3.5, 3.5)})
    assert prov.robot_path("R", "G") == []


def test_settle_computes_every_cost_at_once() -> None:
    grid, prov = make()
    before = {g: prov.planner(g).stats.searches for g in prov.goals}
    prov.settle()
    after = {g: prov.planner(g).stats.searches for g in prov.goals}
    assert all(after[g] == before[g] + 1 for g in prov.goals)
    check(grid, prov)  # every query now is a look-up
    assert {g: prov.planner(g).stats.searches for g in prov.goals} == after
