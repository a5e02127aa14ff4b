"""The numba kernel of :class:`grammps.paths.dijkstra.DijkstraReplanner` (private).

One whole cost field by Dijkstra's algorithm from the goal, over the grid padded by a ring of
obstacles and flattened (the padding spares every bounds check).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = ["cost_field"]

F = TypeVar("F", bound=Callable[..., Any])
FArr = npt.NDArray[np.float64]


def _jit(f: F) -> F:
    """``numba.njit(cache=True, nogil=True)``, typed for mypy (``nogil``: see
    :func:`grammps.paths._kernels._jit`)."""
    return cast(F, njit(cache=True, nogil=True)(f))


@_jit
def cost_field(cost: FArr, width: int, goal: int, resolution: float) -> FArr:
    """Every padded cell's cost to ``goal`` (``inf``: none): 8-connected moves between
    traversable cells, a diagonal only when both cells beside it are traversable, a move
    costing its length times the mean of its two cells' costs."""
    n = cost.shape[0]
    dist = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    dist[goal] = 0.0
    if not math.isfinite(cost[goal]):
        return dist
    dr = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    dc = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    diag = math.sqrt(2.0)
    heap = [(0.0, goal)]
    while len(heap) > 0:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        for k in range(8):
            v = u + dr[k] * width + dc[k]
            if done[v] or not math.isfinite(cost[v]):
                continue
            step = 1.0
            if dr[k] != 0 and dc[k] != 0:
                if not (math.isfinite(cost[u + dr[k] * width]) and math.isfinite(cost[u + dc[k]])):
                    continue
                step = diag
            nd = d + step * resolution * 0.5 * (cost[u] + cost[v])
            if nd < dist[v]:
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    return dist
