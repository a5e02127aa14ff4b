"""D* Lite against a full recomputation by scipy, on random grids and random change sequences."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from paths_oracle import close, path_cost, scipy_field

from grammps.paths import _kernels, _reference, dstar
from grammps.paths.dstar import DStarLite, PathPlanner
from grammps.paths.grid import Changes, GridMap

INF = math.inf
COSTS = st.sampled_from([1.0, 1.0, 1.0, 1.5, 4.0, INF])


def random_grid(rng: np.random.Generator, rows: int, cols: int, p_obst: float = 0.25) -> GridMap:
    costs = rng.choice([1.0, 1.0, 2.0, 3.5], size=(rows, cols))
    costs[rng.random((rows, cols)) < p_obst] = INF
    return GridMap(costs, (0.0, 0.0), float(rng.choice([1.0, 0.25, 2.0])))


def check_cell(p: DStarLite, grid: GridMap, field: np.ndarray, cell: tuple[int, int]) -> None:
    got = p.cost_to_goal(cell)
    assert close(got, field[cell]), (cell, got, field[cell])
    path = p.path_from(cell)
    if math.isinf(field[cell]):
        assert path == []
    else:
        assert path[0] == cell and path[-1] == p.goal
        assert close(path_cost(grid, path), field[cell])


# --------------------------------------------------------------------------- shared contract


class CostFieldContract:
    """Every way of computing a whole cost field must agree with scipy's Dijkstra."""

    def field(self, grid: GridMap, goal: tuple[int, int]) -> np.ndarray:
        raise NotImplementedError

    @pytest.mark.parametrize("seed", range(6))
    def test_random_grids(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        grid = random_grid(rng, int(rng.integers(1, 14)), int(rng.integers(1, 14)))
        goal = (int(rng.integers(grid.rows)), int(rng.integers(grid.cols)))
        got = self.field(grid, goal)
        want = scipy_field(grid, goal)
        assert got.shape == grid.shape
        assert np.array_equal(np.isinf(got), np.isinf(want))
        fin = np.isfinite(want)
        np.testing.assert_allclose(got[fin], want[fin], rtol=1e-9)

    def test_no_corner_cutting(self) -> None:
        # the diagonal from (0, 0) to (1, 1) is closed by the obstacle at (0, 1)
        grid = GridMap(np.array([[1.0, INF], [1.0, 1.0]]))
        f = self.field(grid, (0, 0))
        assert f[1, 1] == pytest.approx(2.0)
        assert math.isinf(f[0, 1])

    def test_move_cost_is_mean_of_cells_times_step(self) -> None:
        grid = GridMap(np.array([[1.0, 3.0, 1.0], [1.0, 1.0, 1.0]]), resolution=0.5)
        f = self.field(grid, (0, 0))
        assert f[0, 1] == pytest.approx(0.5 * 2.0)
        assert f[1, 1] == pytest.approx(0.5 * math.sqrt(2.0))
        assert f[0, 2] == pytest.approx(0.5 * (math.sqrt(2.0) * 2))

    def test_goal_on_obstacle_is_isolated(self) -> None:
        grid = GridMap(np.array([[INF, 1.0], [1.0, 1.0]]))
        f = self.field(grid, (0, 0))
        assert f[0, 0] == 0.0
        assert np.isinf(f[grid.costs == 1.0]).all()


class TestReferenceField(CostFieldContract):
    def field(self, grid: GridMap, goal: tuple[int, int]) -> np.ndarray:
        return _reference.cost_field(grid, goal)


class TestFreshField(CostFieldContract):
    def field(self, grid: GridMap, goal: tuple[int, int]) -> np.ndarray:
        return DStarLite(grid, goal, full_field=True).field()


class TestFocusedField(CostFieldContract):
    """Every cell queried one at a time through the focused search."""

    def field(self, grid: GridMap, goal: tuple[int, int]) -> np.ndarray:
        p = DStarLite(grid, goal)
        p.set_focus([(grid.rows - 1, grid.cols - 1)])
        out = np.empty(grid.shape)
        for r in range(grid.rows):
            for c in range(grid.cols):
                out[r, c] = p.cost_to_goal((r, c))
        return out


class TestBoundedFirstSearch(CostFieldContract):
    """No heuristic: the first search stops at the farthest query and leaves a queue."""

    def field(self, grid: GridMap, goal: tuple[int, int]) -> np.ndarray:
        p = DStarLite(grid, goal)
        p.set_focus([])
        p.cost_to_goal((grid.rows // 2, grid.cols // 2))
        cells = np.argwhere(np.ones(grid.shape, dtype=bool))
        p.update(Changes(cells[:1], grid.costs[:1, :1].reshape(-1)))
        return p.costs_to_goal(cells).reshape(grid.shape)


class TestRepairedField(CostFieldContract):
    """Settled on a different map first, then changed into this one."""

    def field(self, grid: GridMap, goal: tuple[int, int]) -> np.ndarray:
        rng = np.random.default_rng(grid.costs.size)
        other = grid.with_costs(random_grid(rng, grid.rows, grid.cols, 0.4).costs)
        p = DStarLite(other, goal, full_field=True)
        p.field()
        cells = np.argwhere(np.ones(grid.shape, dtype=bool))
        p.update(Changes(cells, grid.costs.reshape(-1)))
        return p.field()


class TestPythonKernels(CostFieldContract):
    """The kernels' own Python code (``py_func``), run by the interpreter."""

    @pytest.fixture(autouse=True)
    def _python_kernels(self, monkeypatch: pytest.MonkeyPatch) -> None:
        names = (
            "compute",
            "apply_changes",
            "set_goal",
            "set_focus",
            "rekey",
            "trace_path",
            "fresh_search",
            "adopt_queue",
        )
        ns = types.SimpleNamespace(**{k: getattr(_kernels, k) for k in _kernels.__all__})
        for n in names:
            setattr(ns, n, getattr(_kernels, n).py_func)
        ns.IST_LEN = _kernels.IST_LEN
        monkeypatch.setattr(dstar, "K", ns)

    def field(self, grid: GridMap, goal: tuple[int, int]) -> np.ndarray:
        rng = np.random.default_rng(1)
        p = DStarLite(grid, goal)
        p.set_focus([(0, 0)], 1.0)
        cells = np.argwhere(np.ones(grid.shape, dtype=bool))
        p.costs_to_goal(cells[: len(cells) // 2])
        flip = cells[rng.random(len(cells)) < 0.2]
        p.update(Changes(flip, np.full(len(flip), 2.0)))
        p.update(Changes(flip, grid.costs[flip[:, 0], flip[:, 1]]))
        p.set_focus([(grid.rows - 1, 0)])
        out = p.costs_to_goal(cells).reshape(grid.shape)
        p.path_from((grid.rows - 1, grid.cols - 1))
        return out


# --------------------------------------------------------------------------- sequences

cell_st = st.tuples(st.integers(0, 9), st.integers(0, 9))


@st.composite
def scenarios(draw: st.DrawFn) -> tuple[GridMap, tuple[int, int], list[tuple]]:
    rows = draw(st.integers(1, 9))
    cols = draw(st.integers(1, 9))
    costs = draw(arrays(np.float64, (rows, cols), elements=COSTS))
    res = draw(st.sampled_from([1.0, 0.5, 3.0]))
    cell = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1))
    goal = draw(cell)
    op = st.one_of(
        st.tuples(st.just("change"), st.lists(st.tuples(cell, COSTS), min_size=1, max_size=6)),
        st.tuples(st.just("block"), st.lists(cell, min_size=1, max_size=4)),
        st.tuples(st.just("unblock"), st.lists(cell, min_size=1, max_size=4)),
        st.tuples(st.just("goal"), cell),
        st.tuples(st.just("robot"), st.lists(cell, min_size=1, max_size=3), st.floats(0, 4)),
        st.tuples(st.just("query"), st.lists(cell, min_size=1, max_size=4)),
    )
    ops = draw(st.lists(op, max_size=14))
    return GridMap(costs, (0.0, 0.0), res), goal, ops


def run_sequence(grid: GridMap, goal: tuple[int, int], ops: list[tuple], full: bool | None) -> None:
    """Run the operations; ``full=None``: focused planner without a heuristic."""
    p = DStarLite(grid, goal, full_field=bool(full))
    if full is None:
        p.set_focus([])
    assert isinstance(p, PathPlanner)
    for op in ops:
        kind = op[0]
        if kind in ("change", "block", "unblock"):
            if kind == "change":
                ch = Changes.of(op[1])
            else:
                ch = Changes.of([(c, INF if kind == "block" else 1.0) for c in op[1]])
            grid = grid.apply(ch)
            p.update(ch)
        elif kind == "robot" and full is None:
            field = scipy_field(grid, goal)
            for cell in op[1]:
                check_cell(p, grid, field, cell)
        elif kind == "goal":
            goal = op[1]
            p.move_goal(goal)
            assert p.goal == goal
        else:
            field = scipy_field(grid, goal)
            if kind == "robot":
                p.set_focus(op[1], op[2])
            for cell in op[1]:
                check_cell(p, grid, field, cell)
    field = scipy_field(grid, goal)
    cells = np.argwhere(np.ones(grid.shape, dtype=bool))
    got = p.costs_to_goal(cells).reshape(grid.shape)
    assert np.array_equal(np.isinf(got), np.isinf(field))
    fin = np.isfinite(field)
    np.testing.assert_allclose(got[fin], field[fin], rtol=1e-9)
    assert np.array_equal(p.grid.costs, grid.costs)


@pytest.mark.parametrize("full", [False, True, None], ids=["focused", "full_field", "no_focus"])
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=scenarios())
def test_sequences_match_scipy(full: bool | None, case: tuple) -> None:
    grid, goal, ops = case
    run_sequence(grid, goal, ops, full)


@pytest.mark.parametrize("full", [False, True], ids=["focused", "full_field"])
def test_long_random_sequence(full: bool) -> None:
    """A 40 x 50 map, a robot walking its path while cells change around it."""
    rng = np.random.default_rng(7)
    grid = random_grid(rng, 40, 50, 0.2)
    goal = (0, 0)
    grid = grid.apply(Changes.of({goal: 1.0}))
    p = DStarLite(grid, goal, full_field=full)
    robot = (39, 49)
    for step in range(40):
        k = int(rng.integers(1, 12))
        cells = np.stack([rng.integers(0, 40, k), rng.integers(0, 50, k)], axis=1)
        ch = Changes(cells, rng.choice([1.0, 2.0, INF], size=k))
        grid = grid.apply(ch)
        p.update(ch)
        if step % 9 == 8:
            goal = (int(rng.integers(40)), int(rng.integers(50)))
            p.move_goal(goal)
        if not grid.traversable(robot):
            robot = (int(rng.integers(40)), int(rng.integers(50)))
        p.set_focus([robot], 2.0)
        field = scipy_field(grid, goal)
        check_cell(p, grid, field, robot)
        for _ in range(3):
            check_cell(p, grid, field, (int(rng.integers(40)), int(rng.integers(50))))
        path = p.path_from(robot)
        if len(path) > 1:
            robot = path[min(3, len(path) - 1)]


def test_change_lists_applied_in_the_kernel_match_scipy() -> None:
    """The kernel pads and applies change lists itself: cells repeated in a list (the last
    entry wins), lists in any array layout, a list with a cell off the map rejected whole
    (nothing of it applied), focus anchors given as arrays with one radius each; after every
    replan the costs and the path equal scipy's on the map built entry by entry here."""
    rng = np.random.default_rng(11)
    rows, cols = 25, 30
    costs = random_grid(rng, rows, cols, 0.2).costs.copy()
    goal = (12, 15)
    costs[goal] = 1.0
    p = DStarLite(GridMap(costs), goal)
    robot = (0, 0)
    for step in range(60):
        k = int(rng.integers(1, 10))
        cells = np.stack([rng.integers(0, rows, k), rng.integers(0, cols, k)], axis=1)
        cells = np.vstack([cells, cells[: k // 2 + 1]])  # repeated cells
        new = rng.choice([1.0, 1.5, 3.0, INF], size=len(cells))
        new[rng.random(len(cells)) < 0.3] = 1.0
        if step % 3 == 1:
            cells = np.asfortranarray(cells)
        p.update(Changes(cells, new))
        for (r, c), v in zip(cells.tolist(), new.tolist(), strict=True):
            costs[r, c] = v
        costs[goal] = costs[goal] if step % 10 else 1.0
        p.update(Changes.of({goal: costs[goal]}))
        if step % 5 == 2:  # a cell off the map after real changes: the list is refused whole
            flip = np.where(np.isinf(costs[:3, 0]), 1.0, INF)
            bad = Changes(np.array([[0, 0], [1, 0], [2, 0], [rows, 0]]), np.append(flip, 1.0))
            with pytest.raises(ValueError, match=r"\(25, 0\) is off the"):
                p.update(bad)
            with pytest.raises(ValueError, match=r"\(-1, 3\) is off the"):
                p.set_focus(np.array([[1, 1], [-1, 3]]))
            with pytest.raises(ValueError, match="radii"):
                p.set_focus([(1, 1), (2, 2)], [1.0, math.nan])
        grid = GridMap(costs)
        assert np.array_equal(p.grid.costs, costs)
        if not grid.traversable(robot):
            free = np.argwhere(np.isfinite(costs))
            robot = tuple(free[rng.integers(len(free))].tolist())
        other = (int(rng.integers(rows)), int(rng.integers(cols)))
        anchors = np.array([[robot[0], other[0]], [robot[1], other[1]]]).T  # not C-contiguous
        p.set_focus(anchors, np.array([0.0, 2.0 * (step % 2)]))
        assert p.focus == [(robot, 0.0), (other, 2.0 * (step % 2))]
        field = scipy_field(grid, goal)
        check_cell(p, grid, field, robot)
        check_cell(p, grid, field, other)
        path = p.path_from(robot, max_cells=3)
        assert path == p.path_from(robot)[:3]
        if len(path) > 1:
            robot = path[1]


def test_a_path_after_a_change_is_searched_again() -> None:
    """A path asked for right after the cost reuses that search; after a change list, a goal
    move or a new focus it is searched again (the change matters to it)."""
    grid = GridMap(np.ones((5, 7)))
    p = DStarLite(grid, (2, 6))
    assert p.cost_to_goal((2, 0)) == 6.0
    assert p.path_from((2, 0)) == [(2, c) for c in range(7)]
    wall = Changes.of({(r, 3): INF for r in range(1, 5)})
    grid = grid.apply(wall)
    p.update(wall)
    path = p.path_from((2, 0))
    assert (0, 3) in path and close(path_cost(grid, path), scipy_field(grid, (2, 6))[2, 0])
    p.cost_to_goal((2, 0))
    p.move_goal((4, 0))
    assert p.path_from((2, 0)) == [(2, 0), (3, 0), (4, 0)]
    p.cost_to_goal((2, 0))
    p.set_focus([(4, 6)], 1.0)
    field = scipy_field(grid, (4, 0))
    path = p.path_from((2, 0))
    assert path[-1] == (4, 0) and close(path_cost(grid, path), field[2, 0])
    check_cell(p, grid, field, (4, 6))


def test_cost_from_goal_and_unreachable() -> None:
    grid = GridMap(np.array([[1.0, INF, 1.0]]))
    p = DStarLite(grid, (0, 0))
    assert p.cost_to_goal((0, 0)) == 0.0
    assert p.path_from((0, 0)) == [(0, 0)]
    assert math.isinf(p.cost_to_goal((0, 2)))
    assert p.path_from((0, 2)) == []
    assert math.isinf(p.cost_to_goal((0, 1)))


def test_bad_cells_raise() -> None:
    p = DStarLite(GridMap(np.ones((3, 3))), (0, 0))
    with pytest.raises(ValueError, match="off the"):
        p.cost_to_goal((3, 0))
    with pytest.raises(ValueError, match="off the"):
        p.update(Changes.of({(0, -1): 2.0}))
    with pytest.raises(ValueError, match="off the"):
        DStarLite(GridMap(np.ones((3, 3))), (5, 5))
    with pytest.raises(ValueError, match="radii"):
        p.set_focus([(1, 1)], -1.0)


def test_focused_search_expands_less_than_full_field() -> None:
    grid = GridMap(np.ones((60, 60)))
    focused = DStarLite(grid, (0, 0))
    focused.set_focus([(5, 5)])
    assert focused.cost_to_goal((5, 5)) == pytest.approx(5 * math.sqrt(2.0))
    full = DStarLite(grid, (0, 0), full_field=True)
    full.cost_to_goal((5, 5))
    assert full.expansions == 3600
    assert 0 < focused.expansions < 400
    assert full.queued == 0 and focused.queued > 0


def test_repair_touches_only_what_the_change_affects() -> None:
    grid = GridMap(np.ones((80, 80)))
    p = DStarLite(grid, (0, 0), full_field=True)
    p.field()
    before = p.expansions
    # a cell far from every shortest path to (0, 0) from its own shadow: only its shadow moves
    p.update(Changes.of({(70, 70): 2.0}))
    p.field()
    assert 0 < p.expansions - before < 80 * 80 // 4
    s = p.stats
    assert s.updates == 1 and s.changed_cells == 1 and s.expansions == p.expansions


def test_focus_only_changes_work_not_answers() -> None:
    rng = np.random.default_rng(3)
    grid = random_grid(rng, 30, 30, 0.15)
    field = scipy_field(grid, (15, 15))
    p = DStarLite(grid, (15, 15))
    for focus in ([(0, 0)], [(29, 29), (0, 29)], [], [(10, 3)]):
        p.set_focus(focus, 3.0)
        for cell in ((0, 0), (29, 29), (7, 20)):
            check_cell(p, grid, field, cell)
    assert [c for c, _ in p.focus] == [(10, 3)]


def test_memory_is_reported() -> None:
    p = DStarLite(GridMap(np.ones((100, 100))), (0, 0))
    assert 100 * 100 * 24 < p.nbytes < 102 * 102 * 60


def test_path_prefix() -> None:
    p = DStarLite(GridMap(np.ones((1, 10))), (0, 9))
    assert p.path_from((0, 0), max_cells=3) == [(0, 0), (0, 1), (0, 2)]
    assert p.path_from((0, 7), max_cells=30) == [(0, 7), (0, 8), (0, 9)]
    assert p.path_from((0, 8), max_cells=2) == [(0, 8), (0, 9)]
    with pytest.raises(ValueError, match="max_cells"):
        p.path_from((0, 0), max_cells=0)
