"""The Moving AI loaders, and the benchmark optima reproduced."""

from __future__ import annotations

import math

import numpy as np
import pytest
from paths_oracle import MOVINGAI

from grammps.errors import InputError
from grammps.paths.dstar import DStarLite
from grammps.paths.movingai import read_map, read_scen

MAPS = ["Berlin_0_256", "Berlin_0_512", "den520d", "random512-20-0"]


def test_read_small_map(tmp_path) -> None:
    (tmp_path / "m.map").write_text("type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n.@T\r\nGSW\r\n")
    grid = read_map(tmp_path / "m.map")
    assert grid.shape == (2, 3)
    assert np.array_equal(np.isinf(grid.costs), [[False, True, True], [False, False, True]])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("type octile\nheight 1\nwidth 2\n", "no 'map' line"),
        ("type octile\nwidth 2\nmap\n..\n", "height"),
        ("type octile\nheight 2\nwidth 2\nmap\n..\n", "expected 2 map lines"),
        ("type octile\nheight 1\nwidth 2\nmap\n...\n", "expected 2 characters"),
        ("type octile\nheight 1\nwidth 2\nmap\n.x\n", "column 2: unknown terrain 'x'"),
        ("type octile\nbad header line\nmap\n", "line 2"),
    ],
)
def test_bad_maps(tmp_path, text: str, message: str) -> None:
    (tmp_path / "m.map").write_text(text)
    with pytest.raises(InputError, match=message):
        read_map(tmp_path / "m.map")


def test_missing_file(tmp_path) -> None:
    with pytest.raises(InputError, match="cannot read"):
        read_map(tmp_path / "none.map")


def test_read_scen_and_tolerance(tmp_path) -> None:
    (tmp_path / "s.scen").write_text(
        "version 1\n0\tm.map\t3\t2\t0\t0\t2\t1\t2.41421\n1\tm.map\t3\t2\t0\t0\t1\t0\t1\n"
    )
    probs = read_scen(tmp_path / "s.scen")
    assert [p.goal_cell for p in probs] == [(1, 2), (0, 1)]
    assert probs[0].start == (0, 0) and probs[0].expected == pytest.approx(2.41421)
    assert probs[0].tolerance == pytest.approx(1e-5)
    assert probs[1].tolerance == pytest.approx(1e-5)  # "1" is %g for 1.00000
    (tmp_path / "bad.scen").write_text("version 1\n0\tm.map\t3\t2\t0\n")
    with pytest.raises(InputError, match="line 2: expected 9 fields"):
        read_scen(tmp_path / "bad.scen")


def _check_problems(name: str, every: int) -> int:
    grid = read_map(MOVINGAI / f"{name}.map")
    probs = read_scen(MOVINGAI / f"{name}.map.scen")[::every]
    for p in probs:
        assert (p.height, p.width) == grid.shape
        planner = DStarLite(grid, p.goal_cell)
        got = planner.cost_to_goal(p.start_cell)
        assert math.isfinite(got)
        assert abs(got - p.expected) <= p.tolerance, (name, p, got)
    return len(probs)


@pytest.mark.parametrize("name", MAPS)
def test_scenario_sample(name: str) -> None:
    """Every 40th problem of each map (the whole files run in the slow test)."""
    assert _check_problems(name, 40) > 20


@pytest.mark.slow
@pytest.mark.parametrize("name", MAPS)
def test_every_scenario_problem(name: str) -> None:
    assert _check_problems(name, 1) > 800
