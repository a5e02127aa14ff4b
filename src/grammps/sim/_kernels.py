"""Numba kernels of the simulator (private: arrays and scalars in, arrays out).

Rasters follow :class:`grammps.paths.grid.GridMap`: cell ``(r, c)`` covers
``ox + [c, c + 1) * res`` in ``x`` and ``oy + [r, r + 1) * res`` in ``y``.

Local map states (``int8``): :data:`UNKNOWN`, :data:`FREE`, :data:`OBSTACLE`.

Each kernel has a plain Python reference in :mod:`grammps.sim._reference`, written
independently and simply; the tests run one contract against both and compare them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = [
    "FREE",
    "OBSTACLE",
    "UNKNOWN",
    "arcs_free",
    "footprint_blocked",
    "mark_footprint",
    "perceive",
]

F = TypeVar("F", bound=Callable[..., Any])
FArr = npt.NDArray[np.float64]
IArr = npt.NDArray[np.int64]
I8Arr = npt.NDArray[np.int8]
U8Arr = npt.NDArray[np.uint8]

UNKNOWN = 0
FREE = 1
OBSTACLE = 2


def _jit(f: F) -> F:
    """``numba.njit(cache=True, nogil=True)``, typed for mypy (``nogil``: see
    :func:`grammps.paths._kernels._jit`)."""
    return cast(F, njit(cache=True, nogil=True)(f))


# --------------------------------------------------------------------------- perception


@_jit
def _in_rects(x: float, y: float, rects: FArr) -> bool:
    for k in range(rects.shape[0]):
        dx = x - rects[k, 0]
        dy = y - rects[k, 1]
        c = math.cos(rects[k, 2])
        s = math.sin(rects[k, 2])
        lx = c * dx + s * dy
        ly = -s * dx + c * dy
        if abs(lx) <= rects[k, 3] and abs(ly) <= rects[k, 4]:
            return True
    return False


@_jit
def perceive(
    truth: U8Arr,
    rects: FArr,
    state: I8Arr,
    x: float,
    y: float,
    heading: float,
    fov: float,
    max_range: float,
    ox: float,
    oy: float,
    res: float,
    factor: int,
    stamp: IArr,
    tag: int,
    dirty: IArr,
) -> int:
    """Ray-cast the truth from ``(x, y)`` and write what is seen into ``state``.

    Rays fan out over ``fov`` radians centred on ``heading`` (``fov >= 2 pi``: all around),
    spaced so that neighbouring rays are at most ~0.7 cells apart at ``max_range``. Along a
    ray every cell is seen :data:`FREE` until the first cell that is an obstacle in ``truth``
    (non-zero) or holds a point of one of ``rects`` (other robots: rows ``x, y, heading,
    half_length, half_width``), which is seen :data:`OBSTACLE`; the map's edge ends a ray.

    Returns the number of coarse blocks (``factor`` x ``factor`` cells, flat index
    ``(r // factor) * ceil(cols / factor) + c // factor``) whose cells changed state, written
    to ``dirty`` without repeats (``stamp`` per block, marked with ``tag``).
    """
    rows = truth.shape[0]
    cols = truth.shape[1]
    bcols = (cols + factor - 1) // factor
    full = fov >= 2.0 * math.pi - 1e-9
    n_rays = math.ceil(fov * max_range / (0.7 * res)) + 1
    if n_rays < 2:
        n_rays = 2
    step = 0.5 * res
    n_steps = math.ceil(max_range / step)
    n_dirty = 0
    r0 = math.floor((y - oy) / res)
    c0 = math.floor((x - ox) / res)
    for i in range(n_rays):
        if full:
            a = heading + 2.0 * math.pi * i / n_rays
        else:
            a = heading - 0.5 * fov + fov * i / (n_rays - 1)
        ca = math.cos(a)
        sa = math.sin(a)
        pr = -1
        pc = -1
        for k in range(1, n_steps + 1):
            t = k * step
            if t > max_range:
                t = max_range
            px = x + t * ca
            py = y + t * sa
            r = math.floor((py - oy) / res)
            c = math.floor((px - ox) / res)
            if r == pr and c == pc:
                continue
            pr = r
            pc = c
            if r < 0 or r >= rows or c < 0 or c >= cols:
                break
            hit = truth[r, c] != 0 or _in_rects(px, py, rects)
            if r == r0 and c == c0 and not hit:
                continue
            new = OBSTACLE if hit else FREE
            if state[r, c] != new:
                state[r, c] = new
                b = (r // factor) * bcols + c // factor
                if stamp[b] != tag:
                    stamp[b] = tag
                    dirty[n_dirty] = b
                    n_dirty += 1
            if hit:
                break
    return n_dirty


# --------------------------------------------------------------------------- footprints


@_jit
def footprint_blocked(
    grid: U8Arr | I8Arr,
    code: int,
    ox: float,
    oy: float,
    res: float,
    x: float,
    y: float,
    heading: float,
    half_length: float,
    half_width: float,
) -> bool:
    """Whether the rectangle (centre ``x, y``, ``heading``) touches a cell with ``grid >= code``.

    A cell counts when its centre lies within the rectangle grown by half a cell; cells off the
    grid count as blocked.
    """
    rows = grid.shape[0]
    cols = grid.shape[1]
    c = math.cos(heading)
    s = math.sin(heading)
    hl = half_length + 0.5 * res
    hw = half_width + 0.5 * res
    ex = abs(c) * hl + abs(s) * hw
    ey = abs(s) * hl + abs(c) * hw
    c0 = math.floor((x - ex - ox) / res)
    c1 = math.floor((x + ex - ox) / res)
    r0 = math.floor((y - ey - oy) / res)
    r1 = math.floor((y + ey - oy) / res)
    for r in range(r0, r1 + 1):
        cy = oy + (r + 0.5) * res - y
        for cc in range(c0, c1 + 1):
            cx = ox + (cc + 0.5) * res - x
            lx = c * cx + s * cy
            ly = -s * cx + c * cy
            if abs(lx) > hl or abs(ly) > hw:
                continue
            if r < 0 or r >= rows or cc < 0 or cc >= cols:
                return True
            if grid[r, cc] >= code:
                return True
    return False


@_jit
def arcs_free(
    grid: I8Arr,
    code: int,
    ox: float,
    oy: float,
    res: float,
    poses: FArr,
    half_length: float,
    half_width: float,
) -> IArr:
    """For each arc (``poses[a]`` = its ``(x, y, heading)`` samples), the number of leading
    samples whose footprint is clear of cells ``>= code``."""
    n_arcs = poses.shape[0]
    n_samples = poses.shape[1]
    out = np.empty(n_arcs, dtype=np.int64)
    for a in range(n_arcs):
        k = 0
        while k < n_samples:
            if footprint_blocked(
                grid,
                code,
                ox,
                oy,
                res,
                poses[a, k, 0],
                poses[a, k, 1],
                poses[a, k, 2],
                half_length,
                half_width,
            ):
                break
            k += 1
        out[a] = k
    return out


@_jit
def mark_footprint(
    state: I8Arr,
    from_code: int,
    to_code: int,
    ox: float,
    oy: float,
    res: float,
    x: float,
    y: float,
    heading: float,
    half_length: float,
    half_width: float,
) -> int:
    """Set the cells whose centre lies in the rectangle from ``from_code`` to ``to_code``;
    returns how many changed."""
    rows = state.shape[0]
    cols = state.shape[1]
    c = math.cos(heading)
    s = math.sin(heading)
    ex = abs(c) * half_length + abs(s) * half_width
    ey = abs(s) * half_length + abs(c) * half_width
    c0 = max(0, math.floor((x - ex - ox) / res))
    c1 = min(cols - 1, math.floor((x + ex - ox) / res))
    r0 = max(0, math.floor((y - ey - oy) / res))
    r1 = min(rows - 1, math.floor((y + ey - oy) / res))
    n = 0
    for r in range(r0, r1 + 1):
        cy = oy + (r + 0.5) * res - y
        for cc in range(c0, c1 + 1):
            cx = ox + (cc + 0.5) * res - x
            lx = c * cx + s * cy
            ly = -s * cx + c * cy
            if abs(lx) <= half_length and abs(ly) <= half_width and state[r, cc] == from_code:
                state[r, cc] = to_code
                n += 1
    return n
