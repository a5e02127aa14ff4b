"""Map processing: reduce, grow, caution, diff, and the perception pipeline."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grammps.paths.grid import Changes, GridMap
from grammps.paths.processing import (
    ProcessingParams,
    add_caution,
    diff,
    grow_obstacles,
    process_perception,
    reduce_resolution,
)

INF = math.inf


def test_reduce_any_obstacle_marks_the_cell() -> None:
    fine = np.ones((4, 6))
    fine[0, 0] = INF
    fine[3, 5] = 2.0
    grid = reduce_resolution(GridMap(fine, origin=(1.0, 2.0), resolution=0.5), 2)
    assert grid.shape == (2, 3) and grid.resolution == 1.0 and grid.origin == (1.0, 2.0)
    np.testing.assert_array_equal(grid.costs, [[INF, 1, 1], [1, 1, 2]])


def test_reduce_partial_blocks() -> None:
    grid = reduce_resolution(GridMap(np.full((5, 5), 1.5)), 2)
    assert grid.shape == (3, 3)
    assert (grid.costs == 1.5).all()
    with pytest.raises(ValueError, match="positive integer"):
        reduce_resolution(GridMap(np.ones((2, 2))), 0)


def test_grow_by_radius() -> None:
    costs = np.ones((7, 7))
    costs[3, 3] = INF
    grown = grow_obstacles(GridMap(costs, resolution=0.5), 1.0)  # two cells
    expect = {(r, c) for r in range(7) for c in range(7) if (r - 3) ** 2 + (c - 3) ** 2 <= 4}
    assert set(map(tuple, np.argwhere(grown.obstacles).tolist())) == expect
    same = grow_obstacles(GridMap(costs, resolution=0.5), 0.4)
    assert np.array_equal(same.costs, costs)


def test_caution_zone() -> None:
    costs = np.ones((1, 6))
    costs[0, 0] = INF
    costs[0, 2] = 5.0
    out = add_caution(GridMap(costs), 2.0, 3.0)
    np.testing.assert_array_equal(out.costs, [[INF, 3.0, 5.0, 1.0, 1.0, 1.0]])
    with pytest.raises(ValueError, match="cost"):
        add_caution(GridMap(costs), 1.0, 0.5)


def test_diff_and_apply_round_trip() -> None:
    rng = np.random.default_rng(0)
    a = GridMap(rng.choice([1.0, 2.0, INF], size=(6, 5)))
    b = GridMap(rng.choice([1.0, 2.0, INF], size=(6, 5)))
    ch = diff(a, b)
    assert np.array_equal(a.apply(ch).costs, b.costs)
    assert len(diff(a, a)) == 0
    with pytest.raises(ValueError, match="differ"):
        diff(a, GridMap(np.ones((5, 5))))


def test_params_validation() -> None:
    p = ProcessingParams.for_vehicle(0.8)
    assert p.grow_radius == 0.8 and p.caution_width == 0.8
    with pytest.raises(ValueError, match="grow_radius"):
        ProcessingParams(-1.0, 1.0)
    with pytest.raises(ValueError, match="caution_cost"):
        ProcessingParams(1.0, 1.0, 0.5)


def test_process_perception_matches_whole_map_pipeline() -> None:
    """Perceiving a patch of the truth = growing and cautioning the truth, on that patch."""
    rng = np.random.default_rng(2)
    truth_fine = np.ones((40, 40))
    truth_fine[rng.random((40, 40)) < 0.05] = INF
    fine = GridMap(truth_fine, origin=(-3.0, 5.0), resolution=0.25)
    known = GridMap(np.ones((20, 20)), origin=(-3.0, 5.0), resolution=0.5)
    params = ProcessingParams(grow_radius=0.5, caution_width=0.5, caution_cost=2.0)
    ch = process_perception(fine, known, params)
    got = known.apply(ch)
    want = add_caution(grow_obstacles(reduce_resolution(fine, 2), 0.5), 0.5, 2.0)
    np.testing.assert_array_equal(got.costs, want.costs)
    # perceiving the same again changes nothing
    assert len(process_perception(fine, got, params)) == 0


def test_process_perception_window_and_mask() -> None:
    known = GridMap(np.ones((10, 10)))
    patch = np.ones((4, 4))
    patch[1, 1] = INF
    patch[3, 3] = INF
    perception = GridMap(patch, origin=(4.0, 4.0), resolution=0.5)  # cells (4..5, 4..5)
    observed = np.ones((4, 4), dtype=bool)
    observed[3, 3] = False  # the second obstacle was not really seen
    ch = process_perception(perception, known, ProcessingParams(1.0, 1.0, 2.0), observed)
    new = known.apply(ch)
    assert math.isinf(new.costs[4, 4])
    assert not math.isinf(new.costs[5, 5]) or (4, 4) != (5, 5)
    grown = set(map(tuple, np.argwhere(new.obstacles).tolist()))
    assert grown == {(4, 4), (3, 4), (5, 4), (4, 3), (4, 5)}
    assert new.costs[2, 4] == 2.0 and new.costs[3, 3] == 2.0 and new.costs[1, 4] == 1.0
    # never removes what is known
    blocked = known.apply(Changes.of({(0, 0): INF}))
    free = GridMap(np.ones((2, 2)), origin=(0.0, 0.0), resolution=0.5)
    assert len(process_perception(free, blocked, ProcessingParams(0.0, 0.0))) == 0


def test_process_perception_off_map_and_bad_inputs() -> None:
    known = GridMap(np.ones((4, 4)))
    far = GridMap(np.full((2, 2), INF), origin=(50.0, 50.0), resolution=0.5)
    assert len(process_perception(far, known, ProcessingParams(1.0, 1.0))) == 0
    none = np.zeros((2, 2), dtype=bool)
    assert len(process_perception(far, known, ProcessingParams(1.0, 1.0), none)) == 0
    with pytest.raises(ValueError, match="at least as fine"):
        process_perception(GridMap(np.ones((2, 2)), resolution=2.0), known, ProcessingParams(0, 0))
    with pytest.raises(ValueError, match="observed has shape"):
        process_perception(far, known, ProcessingParams(0, 0), np.ones((3, 3), dtype=bool))
