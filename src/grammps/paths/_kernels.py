"""Numba kernels of the path planners (private: arrays and scalars in, arrays out).

The grid is stored *padded*: a border of obstacle cells around the map, so that every cell of
the map has its 8 neighbours in the array and no loop needs a bounds check. A padded grid of
``rows x cols`` map cells has ``W = cols + 2`` columns; map cell ``(r, c)`` is flat index
``(r + 1) * W + (c + 1)``.

The graph (the same everywhere in :mod:`grammps.paths`): 8-connected, the move from ``s`` to a
neighbour ``t`` costs ``step * resolution * (cost[s] + cost[t]) / 2`` with ``step`` 1 or
``sqrt(2)``; no move touches an obstacle (``inf``) cell, and a diagonal move needs both cells
beside it traversable. ``wst[k]`` holds ``step_k * resolution / 2`` and every kernel computes a
move as ``wst[k] * (cost[s] + cost[t])`` with the same operands, so the same move always has
bit-identical cost — D* Lite relies on that when it tests ``rhs(s) == c(s, u) + g(u)``.

D* Lite state (one set of arrays per goal planner):

``cost, g, rhs``   float64, one per padded cell;
``pos``            int32, the cell's position in the heap, -1 when not queued;
``hn, hk1, hk2``   the indexed binary heap: node, key part 1, key part 2 (capacity may be less
                   than the number of cells; kernels return :data:`NEED_ROOM` before running out);
``ist``            int64 state: see the ``I_*`` indexes;
``fst``            float64 state: ``[km, heuristic scale]``;
``anc, arad``      focus anchors (``(k, 2)`` padded row and column) and their radii, in cost
                   units. The heuristic
                   of a cell is ``min_a max(0, octile(a, cell) * scale - arad[a])``, 0 without
                   anchors (then the search is a Dijkstra).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = [
    "FOCUS_BAD_RADIUS",
    "FOCUS_KEPT",
    "FOCUS_MOVED",
    "I_EXPANSIONS",
    "I_GOAL",
    "I_POPS",
    "I_SIZE",
    "I_W",
    "NEED_ROOM",
    "OK",
    "adopt_queue",
    "apply_changes",
    "arc_cells",
    "arc_fan",
    "compute",
    "directions",
    "fan_average",
    "fan_mask",
    "focus_shift",
    "fresh_search",
    "rekey",
    "set_focus",
    "set_goal",
    "trace_path",
]

F = TypeVar("F", bound=Callable[..., Any])

FArr = npt.NDArray[np.float64]
IArr = npt.NDArray[np.int64]
I32Arr = npt.NDArray[np.int32]
U8Arr = npt.NDArray[np.uint8]


def _jit(f: F) -> F:
    """``numba.njit(cache=True, nogil=True)``, typed for mypy.

    ``nogil``: a kernel releases the interpreter lock while it runs, so that the transport's
    receiving thread (a Zenoh callback) stamps and queues messages meanwhile instead of
    waiting for the kernel to return (the message latency of a node that plans)."""
    return cast(F, njit(cache=True, nogil=True, error_model="numpy")(f))


INF = math.inf
SQRT2M1 = math.sqrt(2.0) - 1.0

#: kernel status: finished
OK = 0
#: kernel status: the heap needs more capacity; grow it and call again (the state is consistent)
NEED_ROOM = 1

I_SIZE = 0  # heap size
I_GOAL = 1  # flat index of the goal
I_W = 2  # padded width
I_EXPANSIONS = 3  # vertices expanded (cumulative)
I_POPS = 4  # heap tops looked at (expansions + re-keyed stale entries, cumulative)
IST_LEN = 5


def directions(width: int, resolution: float) -> tuple[IArr, IArr, IArr, FArr]:
    """Neighbour offsets for a padded width: ``(off, off_row, off_col, wst)``.

    Direction ``k``: the flat offset ``off[k] = off_row[k] + off_col[k]``; for a diagonal
    (``k >= 4``) the cells beside the move are ``s + off_row[k]`` and ``s + off_col[k]``.
    """
    dr = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
    dc = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)
    step = np.array([1.0] * 4 + [math.sqrt(2.0)] * 4)
    return dr * width + dc, dr * width, dc.copy(), step * resolution * 0.5


# --------------------------------------------------------------------------- heap


@_jit
def _less(a1: float, a2: float, b1: float, b2: float) -> bool:
    return a1 < b1 or (a1 == b1 and a2 < b2)


@_jit
def _sift_up(i: int, hn: I32Arr, hk1: FArr, hk2: FArr, pos: I32Arr) -> None:
    n = hn[i]
    a = hk1[i]
    b = hk2[i]
    while i > 0:
        p = (i - 1) >> 1
        pa = hk1[p]
        if pa < a or (pa == a and hk2[p] <= b):
            break
        hn[i] = hn[p]
        hk1[i] = pa
        hk2[i] = hk2[p]
        pos[hn[i]] = i
        i = p
    hn[i] = n
    hk1[i] = a
    hk2[i] = b
    pos[n] = i


@_jit
def _sift_down(i: int, size: int, hn: I32Arr, hk1: FArr, hk2: FArr, pos: I32Arr) -> None:
    n = hn[i]
    a = hk1[i]
    b = hk2[i]
    while True:
        m = 2 * i + 1
        if m >= size:
            break
        r = m + 1
        if r < size and (hk1[r] < hk1[m] or (hk1[r] == hk1[m] and hk2[r] < hk2[m])):
            m = r
        if hk1[m] < a or (hk1[m] == a and hk2[m] < b):
            hn[i] = hn[m]
            hk1[i] = hk1[m]
            hk2[i] = hk2[m]
            pos[hn[i]] = i
            i = m
        else:
            break
    hn[i] = n
    hk1[i] = a
    hk2[i] = b
    pos[n] = i


@_jit
def _push(
    n: int, a: float, b: float, hn: I32Arr, hk1: FArr, hk2: FArr, pos: I32Arr, ist: IArr
) -> None:
    i = ist[I_SIZE]
    ist[I_SIZE] = i + 1
    hn[i] = n
    hk1[i] = a
    hk2[i] = b
    _sift_up(i, hn, hk1, hk2, pos)


@_jit
def _remove(n: int, hn: I32Arr, hk1: FArr, hk2: FArr, pos: I32Arr, ist: IArr) -> None:
    i = pos[n]
    pos[n] = -1
    last = ist[I_SIZE] - 1
    ist[I_SIZE] = last
    if i == last:
        return
    a = hk1[last]
    b = hk2[last]
    hn[i] = hn[last]
    hk1[i] = a
    hk2[i] = b
    pos[hn[i]] = i
    if i > 0:
        p = (i - 1) >> 1
        if _less(a, b, hk1[p], hk2[p]):
            _sift_up(i, hn, hk1, hk2, pos)
            return
    _sift_down(i, last, hn, hk1, hk2, pos)


@_jit
def _rekey_at(
    i: int, a: float, b: float, hn: I32Arr, hk1: FArr, hk2: FArr, pos: I32Arr, size: int
) -> None:
    lower = _less(a, b, hk1[i], hk2[i])
    hk1[i] = a
    hk2[i] = b
    if lower:
        _sift_up(i, hn, hk1, hk2, pos)
    else:
        _sift_down(i, size, hn, hk1, hk2, pos)


# --------------------------------------------------------------------------- D* Lite


@_jit
def _h(s: int, w: int, anc: IArr, arad: FArr, scale: float) -> float:
    na = anc.shape[0]
    if na == 0:
        return 0.0
    r = s // w
    c = s - r * w
    best = INF
    for i in range(na):
        dr = abs(r - anc[i, 0])
        dc = abs(c - anc[i, 1])
        d = (dr + SQRT2M1 * dc) if dr > dc else (dc + SQRT2M1 * dr)
        d = d * scale - arad[i]
        if d < best:
            best = d
    return best if best > 0.0 else 0.0


@_jit
def _rhs_of(s: int, cost: FArr, g: FArr, off: IArr, offr: IArr, offc: IArr, wst: FArr) -> float:
    cs = cost[s]
    if cs == INF:
        return INF
    best = INF
    for k in range(8):
        t = s + off[k]
        ct = cost[t]
        if ct == INF:
            continue
        if k >= 4 and (cost[s + offr[k]] == INF or cost[s + offc[k]] == INF):
            continue
        v = g[t] + wst[k] * (cs + ct)
        if v < best:
            best = v
    return best


@_jit
def _update_vertex(
    u: int,
    g: FArr,
    rhs: FArr,
    hn: I32Arr,
    hk1: FArr,
    hk2: FArr,
    pos: I32Arr,
    ist: IArr,
    km: float,
    anc: IArr,
    arad: FArr,
    scale: float,
) -> None:
    gu = g[u]
    ru = rhs[u]
    if gu != ru:
        k2 = gu if gu < ru else ru
        k1 = k2 + _h(u, ist[I_W], anc, arad, scale) + km
        i = pos[u]
        if i >= 0:
            _rekey_at(i, k1, k2, hn, hk1, hk2, pos, ist[I_SIZE])
        else:
            _push(u, k1, k2, hn, hk1, hk2, pos, ist)
    elif pos[u] >= 0:
        _remove(u, hn, hk1, hk2, pos, ist)


@_jit
def compute(
    cost: FArr,
    g: FArr,
    rhs: FArr,
    hn: I32Arr,
    hk1: FArr,
    hk2: FArr,
    pos: I32Arr,
    ist: IArr,
    fst: FArr,
    off: IArr,
    offr: IArr,
    offc: IArr,
    wst: FArr,
    anc: IArr,
    arad: FArr,
    queries: IArr,
    isq: U8Arr,
    exhaust: bool,
) -> int:
    """D* Lite's ComputeShortestPath, until every query cell is settled (or the heap is empty).

    A query cell ``q`` is settled when it is locally consistent (``g == rhs``) and its key is
    not above the heap's top key; then ``g[q]`` is its exact cost to the goal. With
    ``exhaust`` the loop runs until the heap is empty: every cell settled. Returns :data:`OK`,
    or :data:`NEED_ROOM` when the heap must grow first (the state stays consistent).
    """
    w = ist[I_W]
    goal = ist[I_GOAL]
    km = fst[0]
    scale = fst[1]
    cap = hn.shape[0]
    nq = queries.shape[0]
    for i in range(nq):
        isq[queries[i]] = 1
    dirty = True
    kc1 = -INF
    kc2 = -INF
    status = OK
    expansions = 0
    pops = 0
    while ist[I_SIZE] > 0:
        if ist[I_SIZE] + 9 > cap and cap < pos.shape[0]:
            status = NEED_ROOM
            break
        t1 = hk1[0]
        t2 = hk2[0]
        if not exhaust and (dirty or not (t1 < kc1 or (t1 == kc1 and t2 < kc2))):
            settled = True
            m1 = -INF
            m2 = -INF
            for i in range(nq):
                q = queries[i]
                gq = g[q]
                rq = rhs[q]
                if gq != rq:
                    settled = False
                q2 = gq if gq < rq else rq
                q1 = q2 + _h(q, w, anc, arad, scale) + km
                if q1 > m1 or (q1 == m1 and q2 > m2):
                    m1 = q1
                    m2 = q2
            dirty = False
            if settled and not (t1 < m1 or (t1 == m1 and t2 < m2)):
                break
            kc1 = m1
            kc2 = m2
        u = hn[0]
        pops += 1
        gu = g[u]
        ru = rhs[u]
        n2 = gu if gu < ru else ru
        n1 = n2 + _h(u, w, anc, arad, scale) + km
        if t1 < n1 or (t1 == n1 and t2 < n2):
            _rekey_at(0, n1, n2, hn, hk1, hk2, pos, ist[I_SIZE])
            continue
        expansions += 1
        if isq[u]:
            dirty = True
        cu = cost[u]
        if gu > ru:
            g[u] = ru
            _remove(u, hn, hk1, hk2, pos, ist)
            for k in range(8):
                s = u + off[k]
                cs = cost[s]
                if cs == INF:
                    continue
                if k >= 4 and (cost[u + offr[k]] == INF or cost[u + offc[k]] == INF):
                    continue
                v = ru + wst[k] * (cs + cu)
                if v < rhs[s]:
                    rhs[s] = v
                    _update_vertex(s, g, rhs, hn, hk1, hk2, pos, ist, km, anc, arad, scale)
                    if isq[s]:
                        dirty = True
        else:
            g[u] = INF
            _update_vertex(u, g, rhs, hn, hk1, hk2, pos, ist, km, anc, arad, scale)
            if cu == INF:
                continue
            for k in range(8):
                s = u + off[k]
                cs = cost[s]
                if cs == INF or s == goal:
                    continue
                if k >= 4 and (cost[u + offr[k]] == INF or cost[u + offc[k]] == INF):
                    continue
                if rhs[s] == gu + wst[k] * (cs + cu):
                    rhs[s] = _rhs_of(s, cost, g, off, offr, offc, wst)
                    _update_vertex(s, g, rhs, hn, hk1, hk2, pos, ist, km, anc, arad, scale)
                    if isq[s]:
                        dirty = True
    for i in range(nq):
        isq[queries[i]] = 0
    ist[I_EXPANSIONS] += expansions
    ist[I_POPS] += pops
    return status


@_jit
def fresh_search(
    cost: FArr,
    g: FArr,
    rhs: FArr,
    pos: I32Arr,
    hn: I32Arr,
    hk: FArr,
    off: IArr,
    offr: IArr,
    offc: IArr,
    wst: FArr,
    goal: int,
    queries: IArr,
    isq: U8Arr,
    exhaust: bool,
) -> tuple[int, int]:
    """A fresh planner's first search, by Dijkstra's algorithm with one key per entry.

    For a planner that has not searched yet (every ``g`` is ``inf``) and has no heuristic,
    this leaves exactly a state D* Lite's own search could: cells taken off the queue have
    ``g == rhs == `` their exact cost (``rhs(s) = min_t c(s, t) + g(t)`` is then ``g(s)`` bit
    for bit, the minimum being the very sum Dijkstra settled ``s`` with); cells still queued
    keep their tentative cost as ``rhs`` with ``g = inf`` — D* Lite's open list, already
    heap-ordered by its keys ``(rhs, rhs)``. It stops after expanding the last query cell (with
    ``exhaust``, when the queue is empty). Runs at a plain Dijkstra's speed.

    ``pos`` must be all -1 on entry; ``hn`` and ``hk`` are scratch with room for every cell and
    hold the queue on return (``pos`` indexes into it). Returns ``(expansions, queued)``.
    """
    remaining = 0
    if not exhaust:
        for i in range(queries.shape[0]):
            q = queries[i]
            if isq[q] == 0:
                isq[q] = 1
                remaining += 1
    g[goal] = 0.0
    hn[0] = goal
    hk[0] = 0.0
    pos[goal] = 0
    size = 1
    expansions = 0
    while size > 0:
        u = hn[0]
        gu = hk[0]
        pos[u] = -1
        size -= 1
        if size > 0:
            n = hn[size]
            a = hk[size]
            i = 0
            while True:
                m = 2 * i + 1
                if m >= size:
                    break
                if m + 1 < size and hk[m + 1] < hk[m]:
                    m += 1
                if hk[m] < a:
                    hn[i] = hn[m]
                    hk[i] = hk[m]
                    pos[hn[i]] = i
                    i = m
                else:
                    break
            hn[i] = n
            hk[i] = a
            pos[n] = i
        expansions += 1
        cu = cost[u]
        for k in range(8):
            s = u + off[k]
            cs = cost[s]
            if cs == INF:
                continue
            if k >= 4 and (cost[u + offr[k]] == INF or cost[u + offc[k]] == INF):
                continue
            v = gu + wst[k] * (cs + cu)
            if v < g[s]:
                g[s] = v
                i = pos[s]
                if i < 0:
                    i = size
                    size += 1
                while i > 0:
                    p = (i - 1) >> 1
                    if hk[p] <= v:
                        break
                    hn[i] = hn[p]
                    hk[i] = hk[p]
                    pos[hn[i]] = i
                    i = p
                hn[i] = s
                hk[i] = v
                pos[s] = i
        if isq[u]:
            isq[u] = 0
            remaining -= 1
            if remaining == 0:
                break
    rhs[:] = g
    for i in range(size):
        g[hn[i]] = INF
    for i in range(queries.shape[0]):
        isq[queries[i]] = 0
    return expansions, size


@_jit
def _off_map(cells: IArr, rows: int, cols: int) -> int:
    """The index of the first of ``cells`` (``(k, 2)`` rows and columns) off a ``rows`` x
    ``cols`` map, or -1."""
    for i in range(cells.shape[0]):
        r = cells[i, 0]
        c = cells[i, 1]
        if r < 0 or r >= rows or c < 0 or c >= cols:
            return i
    return -1


@_jit
def adopt_queue(
    src_n: I32Arr, src_k: FArr, size: int, hn: I32Arr, hk1: FArr, hk2: FArr, ist: IArr
) -> None:
    """Take :func:`fresh_search`'s queue as D* Lite's (keys ``(k, k)``; same positions)."""
    for i in range(size):
        hn[i] = src_n[i]
        hk1[i] = src_k[i]
        hk2[i] = src_k[i]
    ist[I_SIZE] = size


@_jit
def apply_changes(
    cost: FArr,
    g: FArr,
    rhs: FArr,
    hn: I32Arr,
    hk1: FArr,
    hk2: FArr,
    pos: I32Arr,
    ist: IArr,
    fst: FArr,
    off: IArr,
    offr: IArr,
    offc: IArr,
    wst: FArr,
    anc: IArr,
    arad: FArr,
    cells: IArr,
    costs: FArr,
    seen: U8Arr,
) -> int:
    """Set new cell costs and make every vertex whose moves changed consistent in ``rhs``.

    ``cells`` is a change list's ``(k, 2)`` map ``(row, col)`` array (padding them is done
    here), ``costs`` its ``k`` new costs; the last entry wins when a cell appears twice.
    Returns -1 once applied, or the index of the first cell off the map — then nothing has
    been changed.

    A changed cell changes its own moves, its neighbours' moves to it, and (when its
    traversability changes) the diagonal moves it stands beside — all between cells of its
    3 x 3 block. Their ``rhs`` is recomputed and they are queued when inconsistent; the search
    itself is left to :func:`compute`. The heap needs room for ``9 * len(cells)`` more entries.
    ``seen`` is an all-zero scratch array with one entry per padded cell, zero again on return.
    """
    w = ist[I_W]
    cols = w - 2
    rows = cost.shape[0] // w - 2
    n = cells.shape[0]
    bad = _off_map(cells, rows, cols)
    if bad >= 0:
        return bad
    km = fst[0]
    scale = fst[1]
    goal = ist[I_GOAL]
    for i in range(n):
        cost[(cells[i, 0] + 1) * w + cells[i, 1] + 1] = costs[i]
    for i in range(n):
        x = (cells[i, 0] + 1) * w + cells[i, 1] + 1
        for k in range(9):
            s = x if k == 8 else x + off[k]
            if seen[s] or s == goal:
                continue
            seen[s] = 1
            r = _rhs_of(s, cost, g, off, offr, offc, wst)
            if r != rhs[s] or g[s] != r:
                rhs[s] = r
                _update_vertex(s, g, rhs, hn, hk1, hk2, pos, ist, km, anc, arad, scale)
    for i in range(n):
        x = (cells[i, 0] + 1) * w + cells[i, 1] + 1
        for k in range(9):
            seen[x if k == 8 else x + off[k]] = 0
    return -1


@_jit
def set_goal(
    cost: FArr,
    g: FArr,
    rhs: FArr,
    hn: I32Arr,
    hk1: FArr,
    hk2: FArr,
    pos: I32Arr,
    ist: IArr,
    fst: FArr,
    off: IArr,
    offr: IArr,
    offc: IArr,
    wst: FArr,
    anc: IArr,
    arad: FArr,
    new_goal: int,
) -> None:
    """Move the goal: the old goal's ``rhs`` is no longer pinned at 0, the new one's is.

    (The goal is the source of a virtual 0-cost move; moving it is an edge change like any
    other.) The heap needs room for 2 more entries.
    """
    km = fst[0]
    scale = fst[1]
    old = ist[I_GOAL]
    if old == new_goal:
        return
    ist[I_GOAL] = new_goal
    rhs[old] = _rhs_of(old, cost, g, off, offr, offc, wst)
    _update_vertex(old, g, rhs, hn, hk1, hk2, pos, ist, km, anc, arad, scale)
    rhs[new_goal] = 0.0
    _update_vertex(new_goal, g, rhs, hn, hk1, hk2, pos, ist, km, anc, arad, scale)


@_jit
def rekey(
    g: FArr,
    rhs: FArr,
    hn: I32Arr,
    hk1: FArr,
    hk2: FArr,
    pos: I32Arr,
    ist: IArr,
    fst: FArr,
    anc: IArr,
    arad: FArr,
) -> None:
    """Recompute every queued key with the current heuristic and ``km = fst[0]``; re-heapify."""
    km = fst[0]
    scale = fst[1]
    w = ist[I_W]
    size = ist[I_SIZE]
    for i in range(size):
        u = hn[i]
        gu = g[u]
        ru = rhs[u]
        k2 = gu if gu < ru else ru
        hk1[i] = k2 + _h(u, w, anc, arad, scale) + km
        hk2[i] = k2
    for i in range(size // 2 - 1, -1, -1):
        _sift_down(i, size, hn, hk1, hk2, pos)


@_jit
def focus_shift(old: IArr, orad: FArr, new: IArr, nrad: FArr, scale: float) -> float:
    """The smallest ``d`` with ``h_old(s) <= h_new(s) + d`` for every cell ``s``.

    With ``b`` a new anchor of radius ``R``: ``h_old(s) <= h_b(s) + min_a max(0,
    octile(a, b) * scale - r_a + R)`` by the triangle inequality, so ``d`` is the largest of
    those minima. Adding ``d`` to ``km`` keeps every queued key a lower bound (D* Lite's trick
    for a moving start, here for a moving set of query cells). ``inf`` when ``new`` is empty
    and ``old`` is not.
    """
    if old.shape[0] == 0:
        return 0.0
    if new.shape[0] == 0:
        return INF
    worst = 0.0
    for j in range(new.shape[0]):
        best = INF
        for i in range(old.shape[0]):
            dr = abs(new[j, 0] - old[i, 0])
            dc = abs(new[j, 1] - old[i, 1])
            d = (dr + SQRT2M1 * dc) if dr > dc else (dc + SQRT2M1 * dr)
            d = d * scale - orad[i] + nrad[j]
            if d < 0.0:
                d = 0.0
            if d < best:
                best = d
        if best > worst:
            worst = best
    return worst


#: :func:`set_focus` status: the anchors and radii are the ones the planner had
FOCUS_KEPT = -1
#: :func:`set_focus` status: new anchors or radii (the queue's keys have been adjusted)
FOCUS_MOVED = -2
#: :func:`set_focus` status: a radius is negative, infinite or NaN (nothing changed)
FOCUS_BAD_RADIUS = -3


@_jit
def set_focus(
    g: FArr,
    rhs: FArr,
    hn: I32Arr,
    hk1: FArr,
    hk2: FArr,
    pos: I32Arr,
    ist: IArr,
    fst: FArr,
    anc: IArr,
    arad: FArr,
    cells: IArr,
    radius: float,
    radii: FArr,
    new_anc: IArr,
    new_rad: FArr,
    adjust: bool,
    rekey_work: int,
) -> int:
    """Validate and pad new focus anchors; with ``adjust``, make the queue's keys fit them.

    ``cells`` are the ``(k, 2)`` map cells, their radii ``radii`` (``k`` of them) or, when
    ``radii`` is empty, ``radius`` for all. ``new_anc`` (``(k, 2)``) and ``new_rad`` (``k``)
    receive the padded anchors and radii. Returns the index of the first cell off the map, or
    :data:`FOCUS_BAD_RADIUS` (nothing changed either way), :data:`FOCUS_KEPT` (the same as
    ``anc, arad``) or :data:`FOCUS_MOVED`. When moved and ``adjust``: either ``km`` (``fst[0]``)
    rises by :func:`focus_shift` — the keys stay lower bounds — or, when that is infinite or a
    re-key costs at most ``rekey_work`` heuristic evaluations, ``km`` is reset and the whole
    queue re-keyed (:func:`rekey`) with the new anchors.
    """
    w = ist[I_W]
    cols = w - 2
    rows = pos.shape[0] // w - 2
    k = cells.shape[0]
    bad = _off_map(cells, rows, cols)
    if bad >= 0:
        return bad
    per_cell = radii.shape[0] > 0
    same = anc.shape[0] == k
    for i in range(k):
        rad = radii[i] if per_cell else radius
        if not (rad >= 0.0 and rad < INF):
            return FOCUS_BAD_RADIUS
        new_anc[i, 0] = cells[i, 0] + 1
        new_anc[i, 1] = cells[i, 1] + 1
        new_rad[i] = rad
        if same and (anc[i, 0] != new_anc[i, 0] or anc[i, 1] != new_anc[i, 1] or arad[i] != rad):
            same = False
    if same:
        return FOCUS_KEPT
    if adjust:
        shift = focus_shift(anc, arad, new_anc, new_rad, fst[1])
        work = ist[I_SIZE] * (k if k > 1 else 1)
        if shift == INF or work <= rekey_work:
            fst[0] = 0.0
            rekey(g, rhs, hn, hk1, hk2, pos, ist, fst, new_anc, new_rad)
        else:
            fst[0] += shift
    return FOCUS_MOVED


@_jit
def trace_path(
    cost: FArr,
    g: FArr,
    off: IArr,
    offr: IArr,
    offc: IArr,
    wst: FArr,
    w: int,
    start: int,
    goal: int,
    limit: int,
) -> tuple[int, IArr]:
    """Follow the best move ``argmin_t c(s, t) + g(t)`` from ``start`` to ``goal``.

    Returns ``(n, cells)``: the path's first ``n`` cells (at most ``limit``) as map ``(row,
    col)`` in ``cells[:n]`` (an array that grows as the path does: nothing sized by the map is
    allocated for a short path); ``n`` is 0 when there is no path. Valid when ``start`` is
    settled: every cell of the descent then is too, so the path has cost ``g[start]``.
    """
    cap = 64 if limit > 64 else limit
    out = np.empty((cap, 2), dtype=np.int64)
    s = start
    r = s // w
    out[0, 0] = r - 1
    out[0, 1] = s - r * w - 1
    n = 1
    while s != goal and n < limit:
        if g[s] == INF:
            return 0, out
        cs = cost[s]
        best = INF
        bt = -1
        for k in range(8):
            t = s + off[k]
            ct = cost[t]
            if ct == INF:
                continue
            if k >= 4 and (cost[s + offr[k]] == INF or cost[s + offc[k]] == INF):
                continue
            v = g[t] + wst[k] * (cs + ct)
            if v < best:
                best = v
                bt = t
        if bt < 0:
            return 0, out
        s = bt
        if n == cap:
            cap = 2 * cap if 2 * cap < limit else limit
            grown = np.empty((cap, 2), dtype=np.int64)
            grown[:n] = out[:n]
            out = grown
        r = s // w
        out[n, 0] = r - 1
        out[n, 1] = s - r * w - 1
        n += 1
    return n, out


# --------------------------------------------------------------------------- arcs


@_jit
def _cross_straight(
    x0: float, ux: float, length: float, ox: float, res: float, buf: FArr, n: int
) -> int:
    """Parameters in (0, length) where ``x0 + s ux`` crosses a grid line ``ox + i res``."""
    if ux == 0.0:
        return n
    x1 = x0 + length * ux
    lo = min(x0, x1)
    hi = max(x0, x1)
    i0 = math.floor((lo - ox) / res)
    i1 = math.ceil((hi - ox) / res)
    for i in range(i0, i1 + 1):
        s = (ox + i * res - x0) / ux
        if 0.0 < s < length:
            buf[n] = s
            n += 1
    return n


@_jit
def _cross_circle(
    cx: float,
    radius: float,
    phi0: float,
    kappa: float,
    length: float,
    lo: float,
    hi: float,
    ox: float,
    res: float,
    use_sin: bool,
    buf: FArr,
    n: int,
) -> int:
    """Parameters in (0, length) where ``cx + R cos(phi0 + kappa s)`` (or ``sin``) crosses a
    grid line ``ox + i res`` with ``lo <= line <= hi``."""
    two_pi = 2.0 * math.pi
    sweep = kappa * length
    a_lo = min(phi0, phi0 + sweep)
    a_hi = max(phi0, phi0 + sweep)
    i0 = math.floor((lo - ox) / res)
    i1 = math.ceil((hi - ox) / res)
    for i in range(i0, i1 + 1):
        u = (ox + i * res - cx) / radius
        if u < -1.0 or u > 1.0:
            continue
        base = math.acos(u)
        if use_sin:  # sin(phi) = u  <=>  phi = pi/2 -+ acos(u)
            b1 = 0.5 * math.pi - base
            b2 = 0.5 * math.pi + base
        else:
            b1 = base
            b2 = -base
        for b in (b1, b2):
            m = math.ceil((a_lo - b) / two_pi)
            phi = b + m * two_pi
            while phi <= a_hi:
                s = (phi - phi0) / kappa
                if 0.0 < s < length:
                    buf[n] = s
                    n += 1
                phi += two_pi
    return n


@_jit
def arc_cells(
    x0: float,
    y0: float,
    theta: float,
    kappa: float,
    length: float,
    ox: float,
    oy: float,
    res: float,
    buf: FArr,
    out_r: IArr,
    out_c: IArr,
    out_len: FArr,
) -> int:
    """The cells an arc crosses, in order, with the length of the arc inside each.

    The arc starts at ``(x0, y0)`` heading ``theta`` and turns with curvature ``kappa``
    (``> 0`` to the left); cells are ``floor((x - ox) / res)`` columns and
    ``floor((y - oy) / res)`` rows, possibly outside the map. The arc is cut exactly where it
    crosses grid lines. ``buf`` is scratch space for the crossing parameters; ``out_*`` receive
    the cells. Returns the number of cells, or -1 when a buffer is too small.
    """
    n = 0
    buf[n] = 0.0
    n += 1
    ct = math.cos(theta)
    st = math.sin(theta)
    straight = abs(kappa) * length < 1e-9
    if straight:
        n = _cross_straight(x0, ct, length, ox, res, buf, n)
        n = _cross_straight(y0, st, length, oy, res, buf, n)
    else:
        radius = 1.0 / abs(kappa)
        cx = x0 - st / kappa
        cy = y0 + ct / kappa
        phi0 = math.atan2(y0 - cy, x0 - cx)
        n = _cross_circle(
            cx,
            radius,
            phi0,
            kappa,
            length,
            max(cx - radius, x0 - length),
            min(cx + radius, x0 + length),
            ox,
            res,
            False,
            buf,
            n,
        )
        n = _cross_circle(
            cy,
            radius,
            phi0,
            kappa,
            length,
            max(cy - radius, y0 - length),
            min(cy + radius, y0 + length),
            oy,
            res,
            True,
            buf,
            n,
        )
    if n + 1 > buf.shape[0]:
        return -1
    buf[n] = length
    n += 1
    params = np.sort(buf[:n])
    m = 0
    for i in range(n - 1):
        a = params[i]
        b = params[i + 1]
        if b <= a:
            continue
        s = 0.5 * (a + b)
        if straight:
            x = x0 + s * ct
            y = y0 + s * st
        else:
            x = x0 + (math.sin(theta + kappa * s) - st) / kappa
            y = y0 - (math.cos(theta + kappa * s) - ct) / kappa
        r = math.floor((y - oy) / res)
        c = math.floor((x - ox) / res)
        if m > 0 and out_r[m - 1] == r and out_c[m - 1] == c:
            out_len[m - 1] += b - a
            continue
        if m >= out_r.shape[0]:
            return -1
        out_r[m] = r
        out_c[m] = c
        out_len[m] = b - a
        m += 1
    return m


@_jit
def arc_fan(
    x0: float,
    y0: float,
    thetas: FArr,
    kappas: FArr,
    length: float,
    ox: float,
    oy: float,
    res: float,
    buf: FArr,
    out_r: IArr,
    out_c: IArr,
    out_len: FArr,
    starts: IArr,
) -> int:
    """:func:`arc_cells` for arcs ``i`` (heading ``thetas[i]``, curvature ``kappas[i]``) into one
    set of arrays: arc ``i``'s cells are ``starts[i]:starts[i + 1]``. Returns the total, or -1
    when a buffer is too small."""
    m = 0
    starts[0] = 0
    for i in range(thetas.shape[0]):
        k = arc_cells(
            x0,
            y0,
            thetas[i],
            kappas[i],
            length,
            ox,
            oy,
            res,
            buf,
            out_r[m:],
            out_c[m:],
            out_len[m:],
        )
        if k < 0:
            return -1
        m += k
        starts[i + 1] = m
    return m


@_jit
def fan_mask(rr: IArr, cc: IArr, starts: IArr, costs: FArr, counted: U8Arr, vetoed: U8Arr) -> None:
    """Which arc cells count towards an arc's vote, and which arcs are vetoed.

    ``costs`` is the ``(rows, cols)`` map. An arc's leading cells that are not traversable
    (obstacle or off the map: the robot stands in a grown obstacle) are skipped; after its
    first traversable cell, any cell that is not traversable vetoes the arc, as does never
    reaching one.
    """
    rows = costs.shape[0]
    cols = costs.shape[1]
    for i in range(starts.shape[0] - 1):
        out = True
        veto = False
        for j in range(starts[i], starts[i + 1]):
            r = rr[j]
            c = cc[j]
            trav = 0 <= r < rows and 0 <= c < cols and costs[r, c] != INF
            if out:
                if trav:
                    out = False
                    counted[j] = 1
            elif trav:
                counted[j] = 1
            else:
                veto = True
        vetoed[i] = 1 if (veto or out) else 0


@_jit
def fan_average(starts: IArr, counted: U8Arr, lengths: FArr, g: FArr, avg: FArr) -> None:
    """Length-weighted mean of ``g`` over each arc's counted cells (``inf`` if any is)."""
    for i in range(starts.shape[0] - 1):
        num = 0.0
        den = 0.0
        for j in range(starts[i], starts[i + 1]):
            if counted[j]:
                num += lengths[j] * g[j]
                den += lengths[j]
        avg[i] = num / den if den > 0.0 else INF
