"""Vote vectors: exact arc-cell lengths, preferences, vetoes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grammps.paths import _kernels, _reference
from grammps.paths.dstar import DStarLite
from grammps.paths.grid import Changes, GridMap
from grammps.paths.votes import arc_cells, arc_votes, curvature_fan, heading_votes, votes

INF = math.inf


class ArcCellsContract:
    """Arc-cell lengths, whichever way they are computed."""

    #: how far a length may be off
    tol = 1e-9

    def cells(self, pose, curvature, length, grid) -> dict[tuple[int, int], float]:
        raise NotImplementedError

    def test_straight_along_a_row(self) -> None:
        grid = GridMap(np.ones((4, 8)))
        got = self.cells((0.5, 1.5, 0.0), 0.0, 3.0, grid)
        want = {(1, 0): 0.5, (1, 1): 1.0, (1, 2): 1.0, (1, 3): 0.5}
        assert got.keys() == want.keys()
        for k, v in want.items():
            assert got[k] == pytest.approx(v, abs=self.tol)

    def test_diagonal_through_corners(self) -> None:
        grid = GridMap(np.ones((4, 4)), resolution=0.5)
        got = self.cells((0.25, 0.25, math.pi / 4), 0.0, 0.5 * math.sqrt(2.0), grid)
        assert sum(got.values()) == pytest.approx(0.5 * math.sqrt(2.0), abs=self.tol)
        assert got[(0, 0)] == pytest.approx(0.25 * math.sqrt(2.0), abs=10 * self.tol + 1e-6)
        assert got[(1, 1)] == pytest.approx(0.25 * math.sqrt(2.0), abs=10 * self.tol + 1e-6)

    def test_quarter_circle(self) -> None:
        # a quarter circle of radius 2 from (0.5, 0.5) heading +x, turning left
        grid = GridMap(np.ones((6, 6)))
        length = math.pi
        got = self.cells((0.5, 0.5, 0.0), 0.5, length, grid)
        assert sum(got.values()) == pytest.approx(length, abs=1e-6)
        assert (2, 2) in got and (0, 0) in got
        # the arc ends at (2.5, 2.5) heading +y; the last piece is inside cell (2, 2)
        assert got[(0, 0)] == pytest.approx(2 * math.asin(0.25), abs=20 * self.tol + 1e-6)

    @pytest.mark.parametrize("seed", range(10))
    def test_random_arcs_against_each_other(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        grid = GridMap(np.ones((30, 30)), (rng.uniform(-1, 1), rng.uniform(-1, 1)), 0.4)
        pose = (rng.uniform(4, 8), rng.uniform(4, 8), rng.uniform(-math.pi, math.pi))
        k = float(rng.choice([0.0, rng.uniform(-4, 4)]))
        length = rng.uniform(0.2, 4.0)
        got = self.cells(pose, k, length, grid)
        other = _reference.arc_cells_sampled(pose, k, length, grid, samples=40000)
        assert sum(got.values()) == pytest.approx(length, abs=1e-6)
        for cell in set(got) | set(other):
            assert got.get(cell, 0.0) == pytest.approx(other.get(cell, 0.0), abs=5e-4)


def _as_dict(cells, lengths) -> dict[tuple[int, int], float]:
    out: dict[tuple[int, int], float] = {}
    for (r, c), v in zip(cells.tolist(), lengths.tolist(), strict=True):
        out[(r, c)] = out.get((r, c), 0.0) + v
    return out


class TestArcCellsKernel(ArcCellsContract):
    def cells(self, pose, curvature, length, grid):
        return _as_dict(*arc_cells(pose, curvature, length, grid))


class TestArcCellsPython(ArcCellsContract):
    """The kernel's Python code run by the interpreter."""

    def cells(self, pose, curvature, length, grid):
        buf = np.empty(4096)
        r = np.empty(2048, dtype=np.int64)
        c = np.empty(2048, dtype=np.int64)
        ln = np.empty(2048)
        x, y, th = pose
        n = _kernels.arc_cells.py_func(
            x, y, th, curvature, length, *grid.origin, grid.resolution, buf, r, c, ln
        )
        return _as_dict(np.stack([r[:n], c[:n]], axis=1), ln[:n])


class TestArcCellsReference(ArcCellsContract):
    tol = 2e-4  # a few sample pieces

    def cells(self, pose, curvature, length, grid):
        return _reference.arc_cells_sampled(pose, curvature, length, grid, samples=40000)


def test_arc_cells_are_in_order() -> None:
    cells, _ = arc_cells((0.5, 0.5, 0.0), 0.0, 4.0, GridMap(np.ones((3, 3))))
    assert cells.tolist() == [[0, 0], [0, 1], [0, 2], [0, 3], [0, 4]]  # off the map at the end


def test_curvature_fan() -> None:
    np.testing.assert_allclose(curvature_fan(0.5, 5), [-0.5, -0.25, 0, 0.25, 0.5])
    assert curvature_fan(0.5, 1).tolist() == [0.0]
    with pytest.raises(ValueError):
        curvature_fan(-1.0)
    with pytest.raises(ValueError):
        curvature_fan(1.0, 0)


def test_vote_is_length_weighted_mean_cost() -> None:
    """Two straight arcs: the one towards the goal wins; values follow the definition."""
    grid = GridMap(np.ones((3, 10)))
    p = DStarLite(grid, (1, 9))
    v = heading_votes(p, (4.5, 1.5), [0.0, math.pi], 2.0, grid)
    assert v.tolist() == [1.0, -1.0]
    # the definition, by hand: cells (1,4) 0.5, (1,5) 1, (1,6) 0.5
    g = [p.cost_to_goal((1, c)) for c in (4, 5, 6)]
    east = (0.5 * g[0] + 1.0 * g[1] + 0.5 * g[2]) / 2.0
    west = (0.5 * g[0] + 1.0 * p.cost_to_goal((1, 3)) + 0.5 * p.cost_to_goal((1, 2))) / 2.0
    v = heading_votes(p, (4.5, 1.5), [0.0, math.pi], 2.0, grid, scale=2 * (west - east))
    assert v.tolist() == pytest.approx([1.0, 0.0])


def test_obstacles_and_map_edge_veto() -> None:
    grid = GridMap(np.ones((9, 9))).apply(Changes.of({(4, 6): INF}))
    p = DStarLite(grid, (4, 8))
    v = votes(p, (4.5, 4.5, 0.0), curvature_fan(1.2, 5), 3.0, grid)
    assert math.isnan(v[2])  # straight ahead hits the obstacle
    assert np.isfinite(v[[0, 1, 3, 4]]).all()
    assert np.nanmax(v) == 1.0 and np.nanmin(v) == -1.0
    v = heading_votes(p, (0.5, 4.5), [math.pi, math.pi / 2], 2.0, grid)
    assert math.isnan(v[0]) and v[1] == 0.0  # off the map / the only live arc


def test_robot_inside_grown_obstacle_is_not_trapped() -> None:
    costs = np.ones((9, 9))
    costs[3:6, 3:6] = INF  # the robot at (4, 4) stands in a grown obstacle
    grid = GridMap(costs)
    p = DStarLite(grid, (4, 8))
    v = heading_votes(p, (4.5, 4.5), [0.0, math.pi, math.pi / 2], 3.5, grid)
    assert np.isfinite(v).all()
    assert v[0] == 1.0 and v[1] == -1.0
    v = heading_votes(p, (4.5, 4.5), [0.0], 1.0, grid)  # never gets out
    assert math.isnan(v[0])


def test_unreachable_cells_vote_minus_one() -> None:
    costs = np.ones((5, 9))
    costs[:, 4] = INF
    grid = GridMap(costs)
    p = DStarLite(grid, (2, 8))
    v = heading_votes(p, (5.5, 2.5), [0.0, math.pi / 2], 2.0, grid)
    assert np.isfinite(v).all()
    v = heading_votes(p, (1.5, 2.5), [math.pi / 2, -math.pi / 2, 0.0], 2.2, grid)
    assert v.tolist() == [-1.0, -1.0, -1.0]  # on the wrong side of the wall
    v = heading_votes(p, (1.5, 2.5), [0.0], 3.0, grid)
    assert math.isnan(v[0])  # into the wall


def test_bad_arguments() -> None:
    grid = GridMap(np.ones((3, 3)))
    p = DStarLite(grid, (0, 0))
    with pytest.raises(ValueError, match="length"):
        votes(p, (1.5, 1.5, 0.0), [0.0], 0.0, grid)
    with pytest.raises(ValueError, match="finite"):
        votes(p, (1.5, 1.5, 0.0), [math.nan], 1.0, grid)
    with pytest.raises(ValueError, match="pose"):
        votes(p, (math.inf, 1.5, 0.0), [0.0], 1.0, grid)
    with pytest.raises(ValueError, match="scale"):
        votes(p, (1.5, 1.5, 0.0), [0.0, 1.0], 1.0, grid, scale=0.0)


def test_arc_votes_equal_lengths_match_votes_and_heading_votes() -> None:
    rng = np.random.default_rng(5)
    costs = rng.choice([1.0, 1.0, 2.0, INF], size=(20, 20), p=[0.5, 0.3, 0.1, 0.1])
    costs[8:12, 8:12] = 1.0
    grid = GridMap(costs, resolution=0.5)
    p = DStarLite(grid, (19, 19) if math.isfinite(costs[19, 19]) else (10, 10))
    pose = (5.1, 4.9, 0.7)
    ks = curvature_fan(0.8, 9)
    want = votes(p, pose, ks, 2.5, grid, scale=3.0)
    got = arc_votes(p, pose[:2], np.full(9, pose[2]), ks, np.full(9, 2.5), grid, scale=3.0)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_array_equal(got[~np.isnan(got)], want[~np.isnan(want)])
    hs = np.linspace(-3.0, 3.0, 7)
    want = heading_votes(p, pose[:2], hs, 1.5, grid)
    got = arc_votes(p, pose[:2], hs, np.zeros(7), np.full(7, 1.5), grid)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_array_equal(got[~np.isnan(got)], want[~np.isnan(want)])


def test_arc_votes_mixed_lengths_follow_the_definition() -> None:
    """Arcs of different lengths are normalised together; each one's mean is its own."""
    grid = GridMap(np.ones((3, 12)))
    p = DStarLite(grid, (1, 11))
    # east 2 m (cells 4.5..6.5), west 1 m (4.5..3.5), east 1 m
    v = arc_votes(p, (4.5, 1.5), [0.0, math.pi, 0.0], [0.0, 0.0, 0.0], [2.0, 1.0, 1.0], grid)
    g = {c: p.cost_to_goal((1, c)) for c in range(12)}
    east2 = (0.5 * g[4] + g[5] + 0.5 * g[6]) / 2.0
    west1 = (0.5 * g[4] + 0.5 * g[3]) / 1.0
    east1 = (0.5 * g[4] + 0.5 * g[5]) / 1.0
    best, worst = min(east2, west1, east1), max(east2, west1, east1)
    want = [1.0 - 2.0 * (a - best) / (worst - best) for a in (east2, west1, east1)]
    assert v.tolist() == pytest.approx(want)
    # a car backing up along curvature k from heading h traces heading h + pi, curvature -k
    grid = GridMap(np.ones((12, 12)))
    p = DStarLite(grid, (0, 0))
    k = 0.4
    back = arc_votes(p, (6.0, 6.0), [0.3 + math.pi, 0.3], [-k, k], [2.0, 4.0], grid)
    cells, _ = arc_cells((6.0, 6.0, 0.3 + math.pi), -k, 2.0, grid)
    # a bicycle backing up s = 2 along curvature k: its heading becomes h - k s
    s = 2.0
    x = 6.0 + (math.sin(0.3 - k * s) - math.sin(0.3)) / k
    y = 6.0 - (math.cos(0.3 - k * s) - math.cos(0.3)) / k
    assert tuple(cells[-1]) == grid.world_to_cell((x, y))
    assert back[0] == 1.0 and back[1] == -1.0  # backing off towards (0, 0) is better


def test_arc_votes_bad_arguments() -> None:
    grid = GridMap(np.ones((3, 3)))
    p = DStarLite(grid, (0, 0))
    with pytest.raises(ValueError, match="same length"):
        arc_votes(p, (1.5, 1.5), [0.0, 1.0], [0.0], [1.0, 1.0], grid)
    with pytest.raises(ValueError, match="length"):
        arc_votes(p, (1.5, 1.5), [0.0, 1.0], [0.0, 0.0], [1.0, 0.0], grid)
    assert arc_votes(p, (1.5, 1.5), [], [], [], grid).shape == (0,)


@pytest.mark.parametrize("seed", range(4))
def test_arc_votes_mixed_lengths_match_arc_cells(seed: int) -> None:
    """Random fans with interleaved lengths: each arc's vote is its own mean, by arc_cells."""
    rng = np.random.default_rng(seed)
    grid = GridMap(rng.choice([1.0, 1.5, 3.0], size=(25, 25)), (1.0, -2.0), 0.5)
    p = DStarLite(grid, (20, 3))
    pos = (1.0 + 12.5 * 0.5 + rng.uniform(-1, 1), -2.0 + 12.5 * 0.5 + rng.uniform(-1, 1))
    n = 9
    heads = rng.uniform(-math.pi, math.pi, n)
    ks = rng.uniform(-0.8, 0.8, n)
    lens = rng.choice([1.0, 2.5, 4.0], n)
    got = arc_votes(p, pos, heads, ks, lens, grid, scale=10.0)
    means = []
    for h, k, ln in zip(heads, ks, lens, strict=True):
        cells, part = arc_cells((pos[0], pos[1], h), k, ln, grid)
        means.append(float((p.costs_to_goal(cells) * part).sum() / part.sum()))
    best = min(means)
    want = np.clip([1.0 - 2.0 * (m - best) / 10.0 for m in means], -1.0, 1.0)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
