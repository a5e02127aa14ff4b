"""Numba kernels of the map exchange (private: arrays and scalars in, arrays out)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = ["cell_cost", "regrow", "regrow_reference"]

F = TypeVar("F", bound=Callable[..., Any])
FArr = npt.NDArray[np.float64]
IArr = npt.NDArray[np.int64]
U8Arr = npt.NDArray[np.uint8]


def _jit(f: F) -> F:
    """``numba.njit(cache=True)``, typed for mypy."""
    return cast(F, njit(cache=True)(f))


@_jit
def cell_cost(d: float, grow: float, caution: float, caution_cost: float) -> float:
    """Cost of a cell whose centre is ``d`` cells from the nearest obstacle centre.

    ``inf`` within ``grow`` (the grown obstacle), falling linearly from ``caution_cost`` to 1
    across the next ``caution`` cells (the caution zone), 1 beyond.
    """
    if d <= grow:
        return math.inf
    if caution > 0.0 and d < grow + caution:
        return 1.0 + (caution_cost - 1.0) * (1.0 - (d - grow) / caution)
    return 1.0


@_jit
def regrow(
    raw: U8Arr,
    costs: FArr,
    cells: IArr,
    grow: float,
    caution: float,
    caution_cost: float,
    stamp: IArr,
    tag: int,
    out: IArr,
) -> int:
    """Recompute the grown costs around raw cells that changed; update ``costs`` in place.

    ``raw`` (non-zero = obstacle) and ``costs`` are ``(rows, cols)``; ``cells`` is ``(k, 2)``.
    Every cell within ``grow + caution`` of a changed cell gets the cost of its distance to the
    nearest raw obstacle (:func:`cell_cost`; distances in cells between centres). ``stamp``
    (one per cell, marked with ``tag``) avoids recomputing a cell twice. Writes the flat indexes
    of the cells whose cost changed to ``out``; returns how many.
    """
    rows = raw.shape[0]
    cols = raw.shape[1]
    reach = grow + caution
    w = math.floor(reach)
    n = 0
    for i in range(cells.shape[0]):
        r0 = cells[i, 0]
        c0 = cells[i, 1]
        for r in range(max(0, r0 - w), min(rows, r0 + w + 1)):
            for c in range(max(0, c0 - w), min(cols, c0 + w + 1)):
                f = r * cols + c
                if stamp[f] == tag:
                    continue
                stamp[f] = tag
                best = math.inf
                for rr in range(max(0, r - w), min(rows, r + w + 1)):
                    for cc in range(max(0, c - w), min(cols, c + w + 1)):
                        if raw[rr, cc] != 0:
                            d = math.sqrt((rr - r) * (rr - r) + (cc - c) * (cc - c))
                            if d < best:
                                best = d
                new = cell_cost(best, grow, caution, caution_cost)
                if new != costs[r, c]:
                    costs[r, c] = new
                    out[n] = f
                    n += 1
    return n


def regrow_reference(raw: U8Arr, grow: float, caution: float, caution_cost: float) -> FArr:
    """Plain numpy: the grown costs of a whole raw map, from scratch."""
    rows, cols = raw.shape
    obst = np.argwhere(raw != 0)
    out = np.ones((rows, cols))
    if obst.size == 0:
        return out
    rr, cc = np.mgrid[0:rows, 0:cols]
    best = np.full((rows, cols), np.inf)
    for r, c in obst.tolist():
        best = np.minimum(best, np.sqrt((rr - r) ** 2 + (cc - c) ** 2))
    out = np.where(best <= grow, np.inf, out)
    if caution > 0:
        zone = (best > grow) & (best < grow + caution)
        out = np.where(zone, 1.0 + (caution_cost - 1.0) * (1.0 - (best - grow) / caution), out)
    return out
