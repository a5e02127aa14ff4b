"""Map exchange: resolution reduction, per-sender claims, growth, clearing footprints."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grammps.intercom.mapping import (
    MapPublisher,
    SharedMap,
    cells_in_polygon,
    obstacle_map,
    process_raw,
)
from grammps.intercom.messages import ClearFootprint, MapUpdate
from grammps.paths.processing import ProcessingParams, add_caution, grow_obstacles


def _shared() -> SharedMap:
    return SharedMap(
        (10, 12), (0.0, 0.0), 1.0, ["R1", "R2"], grow=1.0, caution=1.0, caution_cost=3.0
    )


def test_publisher_reduces_any_fine_obstacle_to_an_obstacle() -> None:
    fine = np.zeros((5, 7), dtype=bool)
    fine[4, 6] = True  # in the last, clipped block
    fine[0, 1] = True
    pub = MapPublisher("R1", (3, 4), 2)
    upd = pub.update(fine, np.arange(3 * 4), 0.0)
    assert upd is not None
    assert sorted(map(tuple, upd.cells)) == [(0, 0), (2, 3)] and all(upd.obstacle)
    assert pub.claimed.sum() == 2


def test_growth_and_caution_in_the_change_list() -> None:
    m = _shared()
    ch = m.apply(MapUpdate("R1", 0.0, cells=[[5, 5]], obstacle=[True]))
    costs = dict(zip(map(tuple, ch.cells.tolist()), ch.costs.tolist(), strict=True))
    assert math.isinf(costs[(5, 5)]) and math.isinf(costs[(5, 6)]) and math.isinf(costs[(6, 6)])
    assert costs[(5, 7)] == 3.0  # caution zone
    assert (5, 8) not in costs and (5, 9) not in costs
    assert np.array_equal(m.grid.costs, m.costs)


def test_costs_are_the_paths_processing_of_the_claims() -> None:
    """Claims and retractions in any order: the windowed costs equal growing and adding
    caution to the whole raw map with grammps.paths, and the change lists add up."""
    rng = np.random.default_rng(7)
    for grow, caution, res in [(1.0, 1.0, 1.0), (0.4, 0.75, 0.5), (1.0, 0.0, 0.5), (2.2, 1.5, 1.0)]:
        m = SharedMap(
            (30, 25), (-3.0, 2.0), res, ["R1", "R2"], grow=grow, caution=caution, caution_cost=2.5
        )
        params = ProcessingParams(grow + res / 2, caution, 2.5)
        held = np.ones((30, 25))
        for i in range(12):
            k = int(rng.integers(1, 15))
            cells = np.stack([rng.integers(0, 30, k), rng.integers(0, 25, k)], axis=1)
            sender = "R1" if i % 3 else "R2"
            if i % 5 == 4:
                poly = [[-3 + 10 * res, 2 + 10 * res], [-3 + 18 * res, 2 + 10 * res],
                        [-3 + 18 * res, 2 + 16 * res]]  # fmt: skip
                ch = m.clear(ClearFootprint(sender, float(i), polygon=poly))
            else:
                obst = rng.random(k) < 0.7
                ch = m.apply(
                    MapUpdate(sender, float(i), cells=cells.tolist(), obstacle=obst.tolist())
                )
            held[ch.rows, ch.cols] = ch.costs
            raw = obstacle_map(m.raw != 0, m.origin, res)
            want = add_caution(grow_obstacles(raw, params.grow_radius), caution, 2.5).costs
            assert np.array_equal(m.costs, want)
            assert np.array_equal(process_raw(raw, m.params).costs, want)
            assert np.array_equal(held, m.costs)


def test_claims_are_per_sender() -> None:
    m = _shared()
    m.apply(MapUpdate("R1", 0.0, cells=[[2, 2]], obstacle=[True]))
    m.apply(MapUpdate("R2", 0.0, cells=[[2, 2]], obstacle=[True]))
    ch = m.apply(MapUpdate("R2", 1.0, cells=[[2, 2]], obstacle=[False]))
    assert len(ch) == 0 and m.raw[2, 2] == 1  # R1 still says so
    ch = m.apply(MapUpdate("R1", 2.0, cells=[[2, 2]], obstacle=[False]))
    assert m.raw[2, 2] == 0 and len(ch) > 0
    assert (m.costs == 1.0).all()


def test_clear_footprint_removes_every_claim_but_the_prior() -> None:
    m = _shared()
    prior = np.zeros((10, 12), dtype=bool)
    prior[8, 8] = True
    m.set_prior(prior)
    m.apply(MapUpdate("R1", 0.0, cells=[[3, 3], [3, 4], [8, 8]], obstacle=[True, True, True]))
    m.clear(ClearFootprint("R2", 1.0, polygon=[[2.5, 2.5], [5.5, 2.5], [5.5, 4.5], [2.5, 4.5]]))
    assert m.raw[3, 3] == 0 and m.raw[3, 4] == 0
    m.clear(ClearFootprint("R2", 1.0, polygon=[[8.2, 8.2], [8.8, 8.2], [8.8, 8.8]]))
    assert m.raw[8, 8] == 1


def test_every_receiver_of_the_same_messages_holds_the_same_map() -> None:
    rng = np.random.default_rng(3)
    a, b = _shared(), _shared()
    for i in range(30):
        cells = rng.integers(0, 10, (5, 2)).tolist()
        msg = MapUpdate(
            "R1" if i % 2 else "R2",
            float(i),
            cells=cells,
            obstacle=rng.random(5).round().astype(bool).tolist(),
        )
        a.apply(msg)
        b.apply(msg)
    assert np.array_equal(a.costs, b.costs)


def test_bad_sender() -> None:
    with pytest.raises(ValueError, match="unknown sender"):
        _shared().apply(MapUpdate("R9", 0.0, cells=[[1, 1]], obstacle=[True]))


def test_publisher_sends_only_changes() -> None:
    pub = MapPublisher("R1", (3, 3), 2)
    fine = np.zeros((6, 6), dtype=bool)
    assert pub.update(fine, np.array([0, 1]), 0.0) is None
    fine[0, 0] = True
    upd = pub.update(fine, np.array([0, 1]), 1.0)
    assert upd is not None and upd.cells == [[0, 0]] and upd.obstacle == [True]
    assert pub.update(fine, np.array([0, 1]), 2.0) is None
    fine[0, 0] = False
    upd = pub.update(fine, np.array([0]), 3.0)
    assert upd is not None and upd.obstacle == [False]


def test_cells_in_polygon() -> None:
    cells = cells_in_polygon(
        [[1.0, 1.0], [3.0, 1.0], [3.0, 2.0], [1.0, 2.0]], (5, 5), (0.0, 0.0), 1.0
    )
    assert sorted(map(tuple, cells.tolist())) == [(1, 1), (1, 2)]
    wider = cells_in_polygon(
        [[1.0, 1.0], [3.0, 1.0], [3.0, 2.0], [1.0, 2.0]], (5, 5), (0.0, 0.0), 1.0, 0.6
    )
    assert len(wider) > 2
