"""The true world: shapes, clutter, map files, priors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from data_dir import DATA_DIR
from grammps.errors import InputError
from grammps.paths.grid import GridMap
from grammps.sim.scenario import SimScenario
from grammps.sim.world import build_prior, build_world

DATA = DATA_DIR


def _scenario(tmp_path: Path, **world: object) -> SimScenario:
    data = {
        "name": "w",
        "world": {"size": [20, 10], **world},
        "robots": [{"name": "R1", "position": [1.5, 1.5]}],
        "goals": [{"name": "G1", "position": [18, 8]}],
        "mission": "R1(G1)",
    }
    p = tmp_path / "w.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return SimScenario.load(p)


def test_shapes_are_rasterized(tmp_path: Path) -> None:
    sc = _scenario(
        tmp_path,
        obstacles=[
            {"type": "circle", "center": [5, 5], "radius": 1},
            {"type": "rect", "center": [10, 5], "size": [2, 4], "angle": 90},
            {"type": "polygon", "points": [[14, 2], [16, 2], [15, 4]]},
        ],
    )
    w = build_world(sc)
    assert w.shape == (40, 80) and w.resolution == 0.25
    assert w.blocked(5, 5) and not w.blocked(5, 6.3)
    assert w.blocked(11.8, 5) and not w.blocked(10, 6.5)  # turned by 90 degrees
    assert w.blocked(15, 2.5) and not w.blocked(14.2, 3.8)
    assert w.blocked(0.1, 5)  # the border is a wall
    area = w.occupancy[1:-1, 1:-1].sum() * 0.25**2
    assert area == pytest.approx(np.pi + 8 + 2, rel=0.08)
    assert len(w.polygons) == 3


def test_clutter_is_seeded_and_keeps_clear(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, clutter={"count": 25, "radius": [0.3, 0.8], "clearance": 2.0})
    a, b = build_world(sc), build_world(sc)
    assert np.array_equal(a.occupancy, b.occupancy)
    c = build_world(sc.with_seed(5))
    assert not np.array_equal(a.occupancy, c.occupancy)
    for x, y in ((1.5, 1.5), (18, 8)):
        r, col = a.cell(x, y)
        assert not a.occupancy[r - 4 : r + 5, col - 4 : col + 5].any()  # 1 m from the point


def test_png_and_movingai_maps(tmp_path: Path) -> None:
    img = np.full((10, 20), 255, dtype=np.uint8)
    img[0:3, 10:12] = 0  # top rows of the image = high y
    Image.fromarray(img).save(tmp_path / "m.png")
    sc = _scenario(tmp_path, map={"file": "m.png", "resolution": 1.0})
    w = build_world(sc)
    assert w.blocked(10.5, 8.5) and not w.blocked(10.5, 1.5)
    maps = sorted(DATA.glob("**/*.map"))
    if not maps:
        pytest.skip("no Moving AI maps in ../shared/data")
    grid = GridMap.from_movingai(maps[0])
    free = np.argwhere(np.isfinite(grid.costs[1:-1, 1:-1])) + 1
    (r0, c0), (r1, c1) = free[0].tolist(), free[-1].tolist()
    data = {
        "name": "m",
        "world": {"map": {"file": str(maps[0]), "resolution": 1.0}, "resolution": 0.5},
        "robots": [{"name": "R1", "position": [c0 + 0.5, r0 + 0.5]}],
        "goals": [{"name": "G1", "position": [c1 + 0.5, r1 + 0.5]}],
        "mission": "R1(G1)",
        "sim": {"map_resolution": 1.0},
    }
    p = tmp_path / "mm.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    w = build_world(SimScenario.load(p))
    assert w.shape == (2 * grid.rows, 2 * grid.cols)
    inner = w.occupancy[1:-1, 1:-1]
    want = np.repeat(np.repeat(grid.obstacles, 2, axis=0), 2, axis=1)[1:-1, 1:-1]
    assert np.array_equal(inner, want)


def test_robot_inside_an_obstacle_is_bad_input(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="inside"):  # refused when the scenario is read
        sc = _scenario(tmp_path, obstacles=[{"type": "circle", "center": [1.5, 1.5], "radius": 1}])
        build_world(sc)


def test_priors(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, obstacles=[{"type": "circle", "center": [5, 5], "radius": 1}])
    w = build_world(sc)
    assert not build_prior(sc, w).any()
    full = build_prior(sc.model_copy(update={"prior": "world"}), w)
    assert np.array_equal(full, w.occupancy)
