"""Grid maps, change lists and the loaders."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from paths_oracle import scipy_graph

from grammps.errors import InputError
from grammps.paths.grid import Changes, GridMap, grid_edges

INF = math.inf


def test_world_cell_round_trip() -> None:
    grid = GridMap(np.ones((4, 6)), origin=(-2.0, 10.0), resolution=0.5)
    assert grid.shape == (4, 6) and grid.rows == 4 and grid.cols == 6
    assert grid.world_to_cell((-2.0, 10.0)) == (0, 0)
    assert grid.world_to_cell((-1.01, 10.49)) == (0, 1)
    assert grid.world_to_cell((0.99, 11.99)) == (3, 5)
    assert grid.cell_to_world((3, 5)) == (0.75, 11.75)
    assert not grid.in_bounds(grid.world_to_cell((1.0, 10.0)))
    assert not grid.contains((-2.01, 10.0)) and grid.contains((-2.0, 10.0))
    assert grid.extent == (-2.0, 1.0, 10.0, 12.0)
    pts = grid.cells_to_world([[0, 0], [3, 5]])
    np.testing.assert_array_equal(grid.world_to_cells(pts), [[0, 0], [3, 5]])


def test_map_is_immutable_and_apply_returns_new_map() -> None:
    a = np.ones((3, 3))
    grid = GridMap(a)
    a[0, 0] = 5.0
    assert grid.costs[0, 0] == 1.0  # copied
    with pytest.raises(ValueError):
        grid.costs[0, 0] = 2.0
    new = grid.apply(Changes.of({(1, 1): INF, (0, 2): 2.0}))
    assert grid.costs[1, 1] == 1.0
    assert math.isinf(new.costs[1, 1]) and new.cost((0, 2)) == 2.0
    assert not new.traversable((1, 1)) and new.traversable((0, 0))
    assert new.same_geometry(grid)
    c = new.copy()
    assert c.costs is not new.costs and np.array_equal(c.costs, new.costs)
    with pytest.raises(ValueError, match="off the map"):
        grid.apply(Changes.of({(3, 0): 2.0}))


@pytest.mark.parametrize(
    ("costs", "message"),
    [
        (np.array([[0.5]]), ">= 1"),
        (np.array([[math.nan]]), "NaN"),
        (np.ones(3), "2-D"),
        (np.ones((0, 3)), "2-D"),
    ],
)
def test_invalid_costs(costs: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        GridMap(costs)


def test_invalid_geometry() -> None:
    with pytest.raises(ValueError, match="resolution"):
        GridMap(np.ones((2, 2)), resolution=0.0)
    with pytest.raises(ValueError, match="origin"):
        GridMap(np.ones((2, 2)), origin=(math.inf, 0.0))


def test_from_array() -> None:
    grid = GridMap.from_array(np.array([[True, False]]), resolution=2.0)
    assert math.isinf(grid.costs[0, 0]) and grid.costs[0, 1] == 1.0 and grid.resolution == 2.0
    grid = GridMap.from_array([[1, 3]])
    assert grid.costs.dtype == np.float64 and grid.costs[0, 1] == 3.0
    assert np.array_equal(grid.obstacles, [[False, False]])


def test_from_png(tmp_path) -> None:
    from PIL import Image

    img = np.full((3, 4), 255, dtype=np.uint8)
    img[0, 1] = 0  # top row of the image = highest y = last map row
    img[2, 3] = 100
    Image.fromarray(img).save(tmp_path / "m.png")
    grid = GridMap.from_png(tmp_path / "m.png", resolution=0.5, origin=(1.0, 2.0))
    assert grid.shape == (3, 4) and grid.resolution == 0.5 and grid.origin == (1.0, 2.0)
    assert sorted(map(tuple, np.argwhere(grid.obstacles).tolist())) == [(0, 3), (2, 1)]
    (tmp_path / "bad.png").write_text("not an image")
    with pytest.raises(InputError, match="cannot read"):
        GridMap.from_png(tmp_path / "bad.png")


def test_changes_json_round_trip() -> None:
    ch = Changes.of([((1, 2), INF), ((0, 0), 2.5)])
    assert len(ch) == 2
    text = json.dumps(ch.to_dict())
    back = Changes.from_dict(json.loads(text))
    np.testing.assert_array_equal(back.cells, ch.cells)
    np.testing.assert_array_equal(back.costs, ch.costs)
    assert json.loads(text) == {"cells": [[1, 2], [0, 0]], "costs": [None, 2.5]}
    assert len(Changes.from_dict({"cells": [], "costs": []})) == 0
    assert len(Changes.empty()) == 0 and len(Changes.of({})) == 0


@pytest.mark.parametrize(
    "data",
    [
        {},
        {"cells": [[1, 2]]},
        {"cells": [[1]], "costs": [1.0]},
        {"cells": [[1, 2]], "costs": ["x"]},
    ],
)
def test_changes_malformed(data: dict) -> None:
    with pytest.raises(ValueError, match="malformed"):
        Changes.from_dict(data)


def test_changes_validation_and_merge() -> None:
    with pytest.raises(ValueError, match="2 cells but 1"):
        Changes(np.array([[0, 0], [1, 1]]), np.array([1.0]))
    with pytest.raises(ValueError, match=">= 1"):
        Changes.of({(0, 0): 0.0})
    a = Changes.of({(0, 0): 2.0})
    b = Changes.of({(0, 0): 3.0})
    grid = GridMap(np.ones((1, 1))).apply(a.merge(b))
    assert grid.costs[0, 0] == 3.0  # the later entry wins
    np.testing.assert_array_equal(a.merge(b).rows, [0, 0])
    np.testing.assert_array_equal(a.merge(b).cols, [0, 0])


def test_grid_edges_match_reference_moves() -> None:
    rng = np.random.default_rng(5)
    for _ in range(5):
        costs = rng.choice([1.0, 2.0, INF], size=(int(rng.integers(1, 9)), int(rng.integers(1, 9))))
        grid = GridMap(costs, resolution=0.7)
        src, dst, w = grid_edges(grid)
        n = grid.costs.size
        import scipy.sparse as sp

        mine = sp.csr_matrix((w, (src, dst)), shape=(n, n))
        ref = scipy_graph(grid)
        assert (mine != ref).nnz == 0
