"""Map exchange: per-robot obstacle claims over the map processing of :mod:`grammps.paths`.

The pipeline from a robot's sensor to every path planner:

1. the robot's perception marks cells of its fine local map free or obstacle;
2. :class:`MapPublisher` reduces the fine blocks that changed to shared-map cells
   (:func:`grammps.paths.processing.reduce_resolution`: a cell is an obstacle when any fine cell
   in it is) and sends, as a :class:`~grammps.intercom.messages.MapUpdate`, only the cells
   whose state differs from what this robot said before;
3. each receiver's :class:`SharedMap` records the claim and derives the planning costs with
   :func:`~grammps.paths.processing.grow_obstacles` and
   :func:`~grammps.paths.processing.add_caution`, and the cost change list for its path
   planners with :func:`~grammps.paths.processing.diff` (a
   :class:`grammps.paths.grid.Changes`).

What the Intercom adds to :mod:`grammps.paths` is the claims. They are kept per sender: a cell
is an obstacle while some robot (or the prior) says so, and a robot retracts only its own
claims. So a robot that glimpses half a cell cannot erase what another robot saw in the other
half, and every receiver that gets the same messages holds the same map.
:class:`~grammps.intercom.messages.ClearFootprint` removes every claim under a robot that is
leaving (it had been mapped by the others while it stood still). That is also why the shared
map does not use :func:`~grammps.paths.processing.process_perception`, which only ever adds
obstacles: here obstacles are also taken back, and the costs around them are derived again
(only in the window that a change can reach).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from grammps.intercom.messages import ClearFootprint, MapUpdate
from grammps.paths.grid import Changes, GridMap
from grammps.paths.processing import (
    ProcessingParams,
    add_caution,
    diff,
    grow_obstacles,
    reduce_resolution,
)

__all__ = ["MapPublisher", "SharedMap", "cells_in_polygon", "obstacle_map", "process_raw"]

BArr = npt.NDArray[np.bool_]
IArr = npt.NDArray[np.int64]
FArr = npt.NDArray[np.float64]

#: the claim bit of the prior map (robots use bits 0..61)
PRIOR_BIT = 62


def obstacle_map(
    obstacle: BArr, origin: tuple[float, float] = (0.0, 0.0), resolution: float = 1.0
) -> GridMap:
    """A :class:`GridMap` of free cells (cost 1) and obstacles (``inf``) from a boolean mask."""
    return GridMap(np.where(np.asarray(obstacle, dtype=bool), math.inf, 1.0), origin, resolution)


def process_raw(raw: GridMap, params: ProcessingParams) -> GridMap:
    """The planning map of a raw obstacle map: obstacles grown, then the caution zone."""
    grown = grow_obstacles(raw, params.grow_radius)
    return add_caution(grown, params.caution_width, params.caution_cost)


def cells_in_polygon(
    polygon: Sequence[Sequence[float]],
    shape: tuple[int, int],
    origin: tuple[float, float],
    resolution: float,
    margin: float = 0.0,
) -> IArr:
    """``(k, 2)`` cells whose centre lies within ``margin`` of a convex polygon (or inside)."""
    pts = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    rows, cols = shape
    ox, oy = origin
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    c0, c1 = (
        max(0, math.floor((lo[0] - ox) / resolution)),
        min(cols - 1, math.floor((hi[0] - ox) / resolution)),
    )
    r0, r1 = (
        max(0, math.floor((lo[1] - oy) / resolution)),
        min(rows - 1, math.floor((hi[1] - oy) / resolution)),
    )
    if c0 > c1 or r0 > r1:
        return np.zeros((0, 2), dtype=np.int64)
    rr, cc = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
    px = ox + (cc + 0.5) * resolution
    py = oy + (rr + 0.5) * resolution
    # signed distance outside a convex polygon: max over edges of the outward offset
    n = pts.shape[0]
    area = sum(pts[i, 0] * pts[(i + 1) % n, 1] - pts[(i + 1) % n, 0] * pts[i, 1] for i in range(n))
    sign = 1.0 if area > 0 else -1.0
    worst = np.full(px.shape, -np.inf)
    for i in range(n):
        (x1, y1), (x2, y2) = pts[i], pts[(i + 1) % n]
        ex, ey = x2 - x1, y2 - y1
        ln = math.hypot(ex, ey) or 1.0
        out = sign * ((px - x1) * ey - (py - y1) * ex) / ln
        worst = np.maximum(worst, out)
    inside = worst <= margin
    return np.stack([rr[inside], cc[inside]], axis=1).astype(np.int64)


class SharedMap:
    """The shared map as one receiver holds it: per-sender obstacle claims and planning costs.

    Parameters
    ----------
    shape, origin, resolution
        Geometry of the shared map (see :class:`grammps.paths.grid.GridMap`).
    senders
        Names of the robots that may send claims (at most 62).
    grow
        Obstacles are grown by this many metres (the widest vehicle's half-width): cells whose
        centre is within ``grow + resolution / 2`` of an obstacle cell's centre are impassable
        (the half cell stands for the obstacle cell's own extent).
    caution, caution_cost
        Width (metres) of the caution zone beyond the grown obstacles, and the cost of its
        cells.

    The costs are always :func:`process_raw` of :attr:`raw` (the claimed obstacles); they are
    derived again only in the window a change can reach.
    """

    def __init__(
        self,
        shape: tuple[int, int],
        origin: tuple[float, float],
        resolution: float,
        senders: Sequence[str],
        *,
        grow: float,
        caution: float,
        caution_cost: float,
    ) -> None:
        if len(senders) > PRIOR_BIT:
            raise ValueError(f"a shared map takes at most {PRIOR_BIT} senders")
        self.shape = shape
        self.origin = origin
        self.resolution = resolution
        self.bits = {s: i for i, s in enumerate(senders)}
        self.params = ProcessingParams(
            grow_radius=grow + 0.5 * resolution, caution_width=caution, caution_cost=caution_cost
        )
        #: how far (cells) a changed raw cell can change costs
        self._reach = math.ceil((self.params.grow_radius + caution) / resolution) + 1
        self.claims = np.zeros(shape, dtype=np.int64)
        self.raw = np.zeros(shape, dtype=np.uint8)
        self.costs = np.ones(shape)
        self.updates = 0

    @property
    def grid(self) -> GridMap:
        """The planning map as a :class:`GridMap` (a copy)."""
        return GridMap(self.costs, self.origin, self.resolution)

    def _claim(self, cells: IArr, obstacle: BArr, bit: int) -> Changes:
        if cells.shape[0] == 0:
            return Changes.empty()
        r, c = cells[:, 0], cells[:, 1]
        mask = np.int64(1) << np.int64(bit)
        new = np.where(obstacle, self.claims[r, c] | mask, self.claims[r, c] & ~mask)
        self.claims[r, c] = new
        return self._refresh(cells)

    def _refresh(self, cells: IArr) -> Changes:
        r, c = cells[:, 0], cells[:, 1]
        raw = (self.claims[r, c] != 0).astype(np.uint8)
        changed = raw != self.raw[r, c]
        if not changed.any():
            return Changes.empty()
        ch = cells[changed]
        self.raw[ch[:, 0], ch[:, 1]] = raw[changed]
        self.updates += 1
        return self._recost(ch)

    def _window(self, lo: int, hi: int, margin: int, size: int) -> tuple[int, int]:
        return max(0, lo - margin), min(size, hi + margin + 1)

    def _recost(self, changed: IArr) -> Changes:
        """Derive the costs again around raw cells that changed; the change list."""
        rows, cols = self.shape
        m = self._reach
        # the cells whose cost may change, and the raw cells their costs depend on
        r0, r1 = self._window(int(changed[:, 0].min()), int(changed[:, 0].max()), m, rows)
        c0, c1 = self._window(int(changed[:, 1].min()), int(changed[:, 1].max()), m, cols)
        R0, R1 = self._window(r0, r1 - 1, m, rows)
        C0, C1 = self._window(c0, c1 - 1, m, cols)
        res = self.resolution
        ox, oy = self.origin
        raw = obstacle_map(self.raw[R0:R1, C0:C1] != 0, (ox + C0 * res, oy + R0 * res), res)
        new = process_raw(raw, self.params).costs[r0 - R0 : r1 - R0, c0 - C0 : c1 - C0]
        at = (ox + c0 * res, oy + r0 * res)
        ch = diff(GridMap(self.costs[r0:r1, c0:c1], at, res), GridMap(new, at, res))
        self.costs[r0:r1, c0:c1] = new
        return Changes(ch.cells + np.array([r0, c0]), ch.costs)

    def apply(self, update: MapUpdate) -> Changes:
        """Record a robot's claims; returns the cost change list (empty when nothing changed)."""
        bit = self.bits.get(update.sender)
        if bit is None:
            raise ValueError(f"map update from unknown sender {update.sender!r}")
        cells = np.asarray(update.cells, dtype=np.int64).reshape(-1, 2)
        ok = (
            (cells[:, 0] >= 0)
            & (cells[:, 0] < self.shape[0])
            & (cells[:, 1] >= 0)
            & (cells[:, 1] < self.shape[1])
        )
        obst = np.asarray(update.obstacle, dtype=bool).reshape(-1)
        return self._claim(cells[ok], obst[ok], bit)

    def set_prior(self, obstacle: BArr) -> Changes:
        """Claim the prior map's obstacle cells (a boolean array of the map's shape)."""
        cells = np.argwhere(obstacle).astype(np.int64)
        return self._claim(cells, np.ones(cells.shape[0], dtype=bool), PRIOR_BIT)

    def clear(self, message: ClearFootprint, margin: float | None = None) -> Changes:
        """Remove every robot's claims under a robot's footprint (and within ``margin``)."""
        m = 0.75 * self.resolution if margin is None else margin
        cells = cells_in_polygon(message.polygon, self.shape, self.origin, self.resolution, m)
        if cells.shape[0] == 0:
            return Changes.empty()
        prior = np.int64(1) << np.int64(PRIOR_BIT)
        self.claims[cells[:, 0], cells[:, 1]] &= prior
        return self._refresh(cells)


class MapPublisher:
    """One robot's side of the exchange: what it has claimed, and the updates to send.

    Parameters
    ----------
    robot
        The robot's name (the sender of its updates).
    shape
        The shared map's shape.
    factor
        Fine cells per shared-map cell along each side.
    """

    def __init__(self, robot: str, shape: tuple[int, int], factor: int) -> None:
        self.robot = robot
        self.factor = factor
        self.claimed = np.zeros(shape, dtype=bool)

    def update(self, fine_obstacle: BArr, blocks: IArr, time: float) -> MapUpdate | None:
        """The update for the fine blocks that changed (None when no claim changes).

        ``blocks`` are flat block indexes ``br * ceil(cols / factor) + bc`` of the fine map
        ``fine_obstacle``; block ``(br, bc)`` is shared-map cell ``(br, bc)``.
        """
        if blocks.shape[0] == 0:
            return None
        f = self.factor
        bcols = -(-fine_obstacle.shape[1] // f)
        b = np.asarray(blocks, dtype=np.int64)
        br, bc = b // bcols, b % bcols
        r0, c0 = int(br.min()), int(bc.min())
        r1, c1 = int(br.max()) + 1, int(bc.max()) + 1
        window = obstacle_map(fine_obstacle[r0 * f : r1 * f, c0 * f : c1 * f])
        coarse = reduce_resolution(window, f).costs
        cells = np.stack([br, bc], axis=1)
        obst = np.isinf(coarse[br - r0, bc - c0])
        inside = (br < self.claimed.shape[0]) & (bc < self.claimed.shape[1])
        cells, obst = cells[inside], obst[inside]
        changed = self.claimed[cells[:, 0], cells[:, 1]] != obst
        if not changed.any():
            return None
        cells, obst = cells[changed], obst[changed]
        self.claimed[cells[:, 0], cells[:, 1]] = obst
        return MapUpdate(self.robot, time, cells=cells.tolist(), obstacle=obst.tolist())

    def forget(self, cells: IArr) -> None:
        """Drop the claims on these cells (after a :class:`ClearFootprint` removed them)."""
        if cells.shape[0]:
            self.claimed[cells[:, 0], cells[:, 1]] = False
