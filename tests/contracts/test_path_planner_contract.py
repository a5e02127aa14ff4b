"""The PathPlanner contract, run against every shipped path planner.

Each implementation is checked against scipy's Dijkstra on the same grid (``paths_oracle``):
exact costs, paths that cost exactly that, answers that follow change lists and moved goals,
and a focus that never changes an answer.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

import numpy as np
import pytest

from grammps.paths import PathPlanner, PathPlannerFactory
from grammps.paths.dijkstra import DijkstraReplanner
from grammps.paths.dstar import DStarLite
from grammps.paths.grid import Changes, GridMap
from paths.paths_oracle import close, path_cost, scipy_field

INF = math.inf

#: every shipped path planner (name -> factory)
PLANNERS: dict[str, PathPlannerFactory] = {
    "dstar": DStarLite,
    "dstar-full-field": partial(DStarLite, full_field=True),
    "dijkstra": DijkstraReplanner,
}


def random_grid(rng: np.random.Generator, rows: int, cols: int, p_obst: float = 0.25) -> GridMap:
    costs = rng.choice([1.0, 1.0, 2.0, 3.5], size=(rows, cols))
    costs[rng.random((rows, cols)) < p_obst] = INF
    return GridMap(costs, (0.0, 0.0), float(rng.choice([1.0, 0.25, 2.0])))


def check_against_scipy(p: PathPlanner, grid: GridMap, cells: list[tuple[int, int]]) -> None:
    """Costs (one at a time and all at once) and paths of ``cells`` against scipy."""
    want = scipy_field(grid, p.goal)
    together = p.costs_to_goal(np.array(cells, dtype=np.int64).reshape(-1, 2))
    for cell, both in zip(cells, together.tolist(), strict=True):
        got = p.cost_to_goal(cell)
        assert close(got, want[cell]), (cell, got, want[cell])
        assert close(both, want[cell])
        path = p.path_from(cell)
        if math.isinf(want[cell]):
            assert path == []
        else:
            assert path[0] == cell and path[-1] == p.goal
            assert close(path_cost(grid, path), want[cell])


@pytest.fixture(params=sorted(PLANNERS))
def factory(request: pytest.FixtureRequest) -> Callable[[GridMap, tuple[int, int]], PathPlanner]:
    return PLANNERS[request.param]


def test_every_shipped_planner_is_checked() -> None:
    from grammps.sim import parts

    assert set(parts.PATH_PLANNERS) <= {n.split("-")[0] for n in PLANNERS}


def test_is_a_path_planner(factory: PathPlannerFactory) -> None:
    p = factory(GridMap(np.ones((3, 3))), (1, 1))
    assert isinstance(p, PathPlanner)
    assert p.goal == (1, 1)


@pytest.mark.parametrize("seed", range(8))
def test_costs_and_paths_match_scipy(factory: PathPlannerFactory, seed: int) -> None:
    rng = np.random.default_rng(seed)
    grid = random_grid(rng, int(rng.integers(1, 16)), int(rng.integers(1, 16)))
    goal = (int(rng.integers(grid.rows)), int(rng.integers(grid.cols)))
    p = factory(grid, goal)
    cells = [(int(r), int(c)) for r, c in np.argwhere(np.ones(grid.shape, dtype=bool))]
    rng.shuffle(cells)  # type: ignore[arg-type]
    check_against_scipy(p, grid, cells)


@pytest.mark.parametrize("seed", range(6))
def test_change_lists_and_moved_goals(factory: PathPlannerFactory, seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    grid = random_grid(rng, 12, 14)
    goal = (int(rng.integers(12)), int(rng.integers(14)))
    p = factory(grid, goal)
    probe = [(int(rng.integers(12)), int(rng.integers(14))) for _ in range(6)]
    check_against_scipy(p, grid, probe)
    for step in range(8):
        k = int(rng.integers(1, 12))
        cells = np.stack([rng.integers(0, 12, k), rng.integers(0, 14, k)], axis=1)
        costs = rng.choice([1.0, 2.0, 4.0, INF, INF], size=k)
        changes = Changes(cells, costs)
        p.update(changes)
        grid = grid.apply(changes)
        if step % 3 == 2:
            p.move_goal((int(rng.integers(12)), int(rng.integers(14))))
        check_against_scipy(p, grid, probe)


def test_goal_on_an_obstacle_is_reachable_from_nowhere_else(factory: PathPlannerFactory) -> None:
    grid = GridMap(np.array([[INF, 1.0], [1.0, 1.0]]))
    p = factory(grid, (0, 0))
    assert p.cost_to_goal((0, 0)) == 0.0
    assert math.isinf(p.cost_to_goal((1, 1)))
    assert p.path_from((1, 1)) == []


def test_no_corner_cutting_and_move_costs(factory: PathPlannerFactory) -> None:
    p = factory(GridMap(np.array([[1.0, INF], [1.0, 1.0]])), (0, 0))
    assert p.cost_to_goal((1, 1)) == pytest.approx(2.0)
    q = factory(GridMap(np.array([[1.0, 3.0, 1.0], [1.0, 1.0, 1.0]]), resolution=0.5), (0, 0))
    assert q.cost_to_goal((0, 1)) == pytest.approx(0.5 * 2.0)
    assert q.cost_to_goal((1, 1)) == pytest.approx(0.5 * math.sqrt(2.0))


def test_focus_changes_no_answer(factory: PathPlannerFactory) -> None:
    rng = np.random.default_rng(7)
    grid = random_grid(rng, 15, 15, 0.2)
    plain, focused = factory(grid, (7, 7)), factory(grid, (7, 7))
    focused.set_focus([(0, 0), (14, 14)], [2.0, 0.0])
    cells = np.argwhere(np.ones(grid.shape, dtype=bool))
    a, b = plain.costs_to_goal(cells), focused.costs_to_goal(cells)
    assert np.array_equal(np.isinf(a), np.isinf(b))
    np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], rtol=1e-9)
    with pytest.raises(ValueError):
        focused.set_focus([(1, 1)], -1.0)


def test_path_prefix(factory: PathPlannerFactory) -> None:
    p = factory(GridMap(np.ones((6, 6))), (0, 0))
    full = p.path_from((5, 5))
    assert p.path_from((5, 5), max_cells=3) == full[:3]
    with pytest.raises(ValueError):
        p.path_from((5, 5), max_cells=0)


def test_cells_off_the_grid_raise(factory: PathPlannerFactory) -> None:
    p = factory(GridMap(np.ones((3, 4))), (0, 0))
    with pytest.raises(ValueError):
        p.cost_to_goal((3, 0))
    with pytest.raises(ValueError):
        p.costs_to_goal([[0, 0], [0, -1]])
    with pytest.raises(ValueError):
        p.path_from((0, 4))
    with pytest.raises(ValueError):
        p.update(Changes.of({(5, 5): 2.0}))
    with pytest.raises(ValueError):
        p.move_goal((-1, 0))
    with pytest.raises(ValueError):
        factory(GridMap(np.ones((3, 4))), (3, 0))
