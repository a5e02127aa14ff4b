"""Plain-Python references of the simulator's kernels (:mod:`grammps.sim._kernels`).

Written for clarity, not speed, and independently of the kernels (no numba; numpy where it makes
the rule plain): the tests run one contract class against kernels and references, and compare
each kernel with its reference on the same inputs. Nothing here is used by the simulation.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = [
    "FREE",
    "OBSTACLE",
    "UNKNOWN",
    "arcs_free_reference",
    "footprint_blocked_reference",
    "mark_footprint_reference",
    "perceive_reference",
]

FArr = npt.NDArray[np.float64]
IArr = npt.NDArray[np.int64]
I8Arr = npt.NDArray[np.int8]
U8Arr = npt.NDArray[np.uint8]

#: the local map's states (the kernels' codes)
UNKNOWN = 0
FREE = 1
OBSTACLE = 2


def perceive_reference(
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
) -> set[int]:
    """Plain Python :func:`perceive` (same rays); returns the set of dirty coarse blocks."""
    rows, cols = truth.shape
    bcols = -(-cols // factor)
    full = fov >= 2 * math.pi - 1e-9
    n_rays = max(2, math.ceil(fov * max_range / (0.7 * res)) + 1)
    angles = (
        [heading + 2 * math.pi * i / n_rays for i in range(n_rays)]
        if full
        else [heading - fov / 2 + fov * i / (n_rays - 1) for i in range(n_rays)]
    )
    step = res / 2
    own = (math.floor((y - oy) / res), math.floor((x - ox) / res))

    def robot_at(px: float, py: float) -> bool:
        for rx, ry, rh, hl, hw in rects.tolist():
            lx = math.cos(rh) * (px - rx) + math.sin(rh) * (py - ry)
            ly = -math.sin(rh) * (px - rx) + math.cos(rh) * (py - ry)
            if abs(lx) <= hl and abs(ly) <= hw:
                return True
        return False

    dirty: set[int] = set()
    for a in angles:
        last = None
        for k in range(1, math.ceil(max_range / step) + 1):
            t = min(k * step, max_range)
            px, py = x + t * math.cos(a), y + t * math.sin(a)
            cell = (math.floor((py - oy) / res), math.floor((px - ox) / res))
            if cell == last:
                continue
            last = cell
            r, c = cell
            if not (0 <= r < rows and 0 <= c < cols):
                break
            hit = bool(truth[r, c]) or robot_at(px, py)
            if cell == own and not hit:
                continue
            new = OBSTACLE if hit else FREE
            if state[r, c] != new:
                state[r, c] = new
                dirty.add((r // factor) * bcols + c // factor)
            if hit:
                break
    return dirty


def footprint_blocked_reference(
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
    """Plain numpy :func:`footprint_blocked`: test every cell centre of a padded window."""
    rows, cols = grid.shape
    reach = math.hypot(half_length, half_width) + res
    c0, c1 = math.floor((x - reach - ox) / res), math.floor((x + reach - ox) / res)
    r0, r1 = math.floor((y - reach - oy) / res), math.floor((y + reach - oy) / res)
    rr, cc = np.meshgrid(np.arange(r0, r1 + 1), np.arange(c0, c1 + 1), indexing="ij")
    px = ox + (cc + 0.5) * res - x
    py = oy + (rr + 0.5) * res - y
    lx = math.cos(heading) * px + math.sin(heading) * py
    ly = -math.sin(heading) * px + math.cos(heading) * py
    inside = (np.abs(lx) <= half_length + res / 2) & (np.abs(ly) <= half_width + res / 2)
    if not inside.any():
        return False
    r, c = rr[inside], cc[inside]
    off = (r < 0) | (r >= rows) | (c < 0) | (c >= cols)
    if off.any():
        return True
    return bool((grid[r, c] >= code).any())


def arcs_free_reference(
    grid: I8Arr,
    code: int,
    ox: float,
    oy: float,
    res: float,
    poses: FArr,
    half_length: float,
    half_width: float,
) -> IArr:
    """Plain :func:`arcs_free` over :func:`footprint_blocked_reference`."""
    out = []
    for arc in poses:
        k = 0
        for x, y, h in arc.tolist():
            if footprint_blocked_reference(
                grid, code, ox, oy, res, x, y, h, half_length, half_width
            ):
                break
            k += 1
        out.append(k)
    return np.array(out, dtype=np.int64)


def mark_footprint_reference(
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
    """Plain numpy :func:`mark_footprint` over the whole raster."""
    rows, cols = state.shape
    rr, cc = np.mgrid[0:rows, 0:cols]
    px = ox + (cc + 0.5) * res - x
    py = oy + (rr + 0.5) * res - y
    lx = math.cos(heading) * px + math.sin(heading) * py
    ly = -math.sin(heading) * px + math.cos(heading) * py
    hit = (np.abs(lx) <= half_length) & (np.abs(ly) <= half_width) & (state == from_code)
    state[hit] = to_code
    return int(hit.sum())
