"""Map exchange: resolution reduction, obstacle growth and caution zones, change lists.

The pipeline from a robot's sensor to every path planner:

1. the robot's perception marks cells of its fine local map free or obstacle;
2. :func:`reduce_resolution` turns the fine blocks that changed into shared-map cells (a cell is
   an obstacle when any fine cell in it is);
3. :class:`MapPublisher` sends, as a :class:`~grammps.intercom.messages.MapUpdate`, only the
   cells whose state differs from what this robot said before;
4. each receiver's :class:`SharedMap` records the claim, grows obstacles by the vehicles'
   half-width, surrounds them with a caution zone, and returns the cost change list
   (:class:`grammps.paths.grid.Changes`) for its path planners.

Claims are kept per sender: a cell is an obstacle while some robot (or the prior) says so, and
a robot retracts only its own claims. So a robot that glimpses half a cell cannot erase what
another robot saw in the other half, and every receiver that gets the same messages holds the
same map. :class:`~grammps.intercom.messages.ClearFootprint` removes every claim under a robot
that is leaving (it had been mapped by the others while it stood still).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from grammps.intercom import _kernels as K
from grammps.intercom.messages import ClearFootprint, MapUpdate
from grammps.paths.grid import Changes, GridMap

__all__ = ["MapPublisher", "SharedMap", "cells_in_polygon", "reduce_resolution"]

BArr = npt.NDArray[np.bool_]
IArr = npt.NDArray[np.int64]
FArr = npt.NDArray[np.float64]

#: the claim bit of the prior map (robots use bits 0..61)
PRIOR_BIT = 62


def reduce_resolution(fine_obstacle: BArr, blocks: IArr, factor: int) -> tuple[IArr, BArr]:
    """Shared-map cells for some fine blocks: ``(cells (k, 2), obstacle (k,))``.

    ``blocks`` are flat block indexes ``br * ceil(cols / factor) + bc``; block ``(br, bc)``
    covers fine rows ``br * factor ...`` and columns ``bc * factor ...`` (the last ones may be
    cut by the map's edge). A block is an obstacle when any of its fine cells is.

    >>> fine = np.zeros((4, 4), dtype=bool); fine[3, 0] = True
    >>> reduce_resolution(fine, np.array([0, 1, 2, 3]), 2)[1].tolist()
    [False, False, True, False]
    """
    rows, cols = fine_obstacle.shape
    bcols = -(-cols // factor)
    b = np.asarray(blocks, dtype=np.int64)
    br, bc = b // bcols, b % bcols
    off = np.arange(factor)
    rr = br[:, None, None] * factor + off[None, :, None]
    cc = bc[:, None, None] * factor + off[None, None, :]
    valid = (rr < rows) & (cc < cols)
    vals = fine_obstacle[np.minimum(rr, rows - 1), np.minimum(cc, cols - 1)] & valid
    return np.stack([br, bc], axis=1), vals.any(axis=(1, 2))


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
    """The shared map as one receiver holds it: per-sender obstacle claims and grown costs.

    Parameters
    ----------
    shape, origin, resolution
        Geometry of the shared map (see :class:`grammps.paths.grid.GridMap`).
    senders
        Names of the robots that may send claims (at most 62).
    grow
        Obstacles are grown by this many metres (the widest vehicle's half-width): cells whose
        centre is closer than ``grow + resolution / 2`` to an obstacle cell's centre are
        impassable.
    caution, caution_cost
        Width (metres) of the caution zone beyond, and the cost at its inner edge.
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
        self._grow = grow / resolution + 0.5
        self._caution = caution / resolution
        self._caution_cost = caution_cost
        self.claims = np.zeros(shape, dtype=np.int64)
        self.raw = np.zeros(shape, dtype=np.uint8)
        self.costs = np.ones(shape)
        self._stamp = np.zeros(shape[0] * shape[1], dtype=np.int64)
        self._tag = 0
        self.updates = 0

    @property
    def grid(self) -> GridMap:
        """The grown map as a :class:`GridMap` (a copy)."""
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
        self._tag += 1
        out = np.empty(self._stamp.shape[0], dtype=np.int64)
        n = K.regrow(
            self.raw,
            self.costs,
            np.ascontiguousarray(ch),
            self._grow,
            self._caution,
            self._caution_cost,
            self._stamp,
            self._tag,
            out,
        )
        self.updates += 1
        flat = out[:n]
        cols = self.shape[1]
        cells_out = np.stack([flat // cols, flat % cols], axis=1)
        return Changes(cells_out, self.costs[cells_out[:, 0], cells_out[:, 1]])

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
        """The update for the fine blocks that changed (None when no claim changes)."""
        if blocks.shape[0] == 0:
            return None
        cells, obst = reduce_resolution(fine_obstacle, blocks, self.factor)
        r, c = cells[:, 0], cells[:, 1]
        inside = (r < self.claimed.shape[0]) & (c < self.claimed.shape[1])
        cells, obst = cells[inside], obst[inside]
        diff = self.claimed[cells[:, 0], cells[:, 1]] != obst
        if not diff.any():
            return None
        cells, obst = cells[diff], obst[diff]
        self.claimed[cells[:, 0], cells[:, 1]] = obst
        return MapUpdate(self.robot, time, cells=cells.tolist(), obstacle=obst.tolist())

    def forget(self, cells: IArr) -> None:
        """Drop the claims on these cells (after a :class:`ClearFootprint` removed them)."""
        if cells.shape[0]:
            self.claimed[cells[:, 0], cells[:, 1]] = False
