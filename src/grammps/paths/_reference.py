"""Plain-Python reference implementations of the kernels, for tests and debugging.

Written for clarity, not speed, and independently of :mod:`grammps.paths._kernels` (no padding,
no flat indexes): the test suite checks kernels and references against the same contracts.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import numpy.typing as npt

from grammps.paths.grid import Cell, GridMap

__all__ = ["arc_cells_sampled", "cost_field", "moves"]

FArr = npt.NDArray[np.float64]
IArr = npt.NDArray[np.int64]

_SQRT2 = math.sqrt(2.0)


def moves(grid: GridMap, cell: Cell) -> list[tuple[Cell, float]]:
    """The moves out of ``cell``: ``(neighbour, cost)``, by the rules of the grid module."""
    r, c = cell
    costs = grid.costs
    if not grid.traversable(cell):
        return []
    out = []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            t = (r + dr, c + dc)
            if not grid.traversable(t):
                continue
            if dr and dc and not (grid.traversable((r + dr, c)) and grid.traversable((r, c + dc))):
                continue
            step = _SQRT2 if dr and dc else 1.0
            out.append((t, step * grid.resolution * 0.5 * (costs[cell] + costs[t])))
    return out


def cost_field(grid: GridMap, goal: Cell) -> FArr:
    """Every cell's cost to ``goal`` by Dijkstra's algorithm with :mod:`heapq` (``inf``: none)."""
    dist = np.full(grid.shape, math.inf)
    dist[goal] = 0.0
    heap = [(0.0, goal)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for v, w in moves(grid, u):
            if d + w < dist[v]:
                dist[v] = d + w
                heapq.heappush(heap, (d + w, v))
    return dist


def arc_cells_sampled(
    pose: tuple[float, float, float],
    curvature: float,
    length: float,
    grid: GridMap,
    samples: int = 20000,
) -> dict[Cell, float]:
    """Length of an arc inside each cell, by summing ``samples`` equal pieces by midpoint.

    Each cell's length is off by at most two pieces per time the arc enters it.
    """
    x, y, th = pose
    s = (np.arange(samples) + 0.5) * (length / samples)
    if abs(curvature) * length < 1e-9:
        px = x + s * math.cos(th)
        py = y + s * math.sin(th)
    else:
        k = curvature
        px = x + (np.sin(th + k * s) - math.sin(th)) / k
        py = y - (np.cos(th + k * s) - math.cos(th)) / k
    cells = grid.world_to_cells(np.stack([px, py], axis=1))
    out: dict[Cell, float] = {}
    piece = length / samples
    for r, c in cells.tolist():
        out[(r, c)] = out.get((r, c), 0.0) + piece
    return out
