"""Numba kernels of the TSP / MTSP component solvers (arrays and scalars only).

Two families live here.

Exact search
    :func:`hk_open` (Held–Karp over subsets for an open path from a fixed start, with
    precedences as bitmasks), :func:`hk_path` (the path behind one table entry),
    :func:`subset_best` (best open path per subset of goals for one robot),
    :func:`partition_lex` and :func:`partition_pareto` (the best split of the goals among the
    robots, from the per-robot subset tables).

Heuristic search
    One engine for every heuristic: ``m`` routes over ``n`` goals, each route an open path
    ``start_r -> goals -> end_r`` over an *extended* cost matrix ``W`` of size ``n + 2m``
    (node ``n + r`` is robot ``r``'s start, ``n + m + r`` its end; ``W[start_r, g]`` is the
    start cost, ``W[g, end_r]`` the tail, ``W[start_r, end_r]`` the idle tail). Per route the
    kernels keep prefix sums of the forward and backward leg costs, so the cost of every move
    (reverse, transport, swap, transplant, and their combinations) is found in O(1) and a
    move is applied in O(route length). Energy ``E = ea * max_r F_r + eb * sum_r T_r`` with
    ``F_r = t0_r + T_r`` and ``T_r = C_r / speed_r``.

    * :func:`local_search` — granular local search (neighbour lists, don't-look queue).
    * :func:`ils_run` — iterated local search: ruin-and-recreate or segment-exchange kicks,
      local search, Metropolis acceptance on ``E`` (simulated annealing over local optima).
    * :func:`anneal_run` — plain simulated annealing with the moves of the mission-language
      spec (reverse, transport, swap, transplant).
    * :func:`recreate` — cheapest-insertion construction (also the repair step of ruin).

The problem is a tuple ``P`` and the state a tuple ``S`` (see :func:`make_state`); every kernel
takes them unpacked from the same layout. :func:`python_kernels` returns this module executed
by the plain interpreter (no compilation): the reference implementation the tests run against
the compiled one. Random numbers come from an explicit xorshift64 state (``uint64[1]``).
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
from numba import njit

_F = TypeVar("_F", bound=Callable[..., Any])

__all__ = [
    "anneal_run",
    "better",
    "energy",
    "energy_after",
    "ev_exchange",
    "ev_intra",
    "ev_reverse",
    "hk_open",
    "hk_path",
    "hot",
    "ils_run",
    "jit",
    "load_routes",
    "local_search",
    "make_state",
    "mat_exchange",
    "mat_intra",
    "mat_reverse",
    "metric_value",
    "partition_lex",
    "partition_pareto",
    "prec_ok",
    "push",
    "python_kernels",
    "rebuild",
    "recreate",
    "refresh",
    "rng_float",
    "rng_int",
    "route_cost",
    "save_routes",
    "subset_best",
]

# Helpers that allocate nothing are compiled without the reference-counting runtime: numba
# otherwise emits atomic reference-count updates around array accesses in branchy code, which
# made a single move evaluation cost ~100x more than the arithmetic it does.


def jit(f: _F) -> _F:
    """``numba.njit(cache=True)``, typed for mypy."""
    return cast(_F, njit(cache=True)(f))


def hot(f: _F) -> _F:
    """``numba.njit(cache=True)`` without the reference-counting runtime (no allocation)."""
    return cast(_F, njit(cache=True, _nrt=False)(f))  # type: ignore[call-overload]


_U13 = np.uint64(13)
_U7 = np.uint64(7)
_U17 = np.uint64(17)
_U11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0

# Problem tuple P = (W, inv_s, t0, elig, neigh, snear, enear, pp, pl, sp, sl, ip, fp)
#   W      (N, N) float64   extended costs, N = n + 2m, finite (inf replaced by a big value)
#   inv_s  (m,)   float64   1 / speed
#   t0     (m,)   float64   entry clocks
#   elig   (m, n) uint8     robot r may visit goal g
#   neigh  (n, K) int64     nearest goals of each goal
#   snear  (n, m) uint8     goal is among the nearest to robot r's start
#   enear  (n, m) uint8     goal is among the nearest to robot r's end (by tail)
#   pp, pl / sp, sl         predecessors / successors of each goal (CSR), single robot only
#   ip     int64[8]         n, m, K, sym, all_elig, has_prec, full_check, ruin_len
#   fp     float64[8]       ea, eb, alpha, beta, blink, ruin_frac, p_ruin, tol
# State tuple S = (rt, ln, rof, pof, fw, bw, C, F, tp, tot, dirty)
#   rt  (m, n+2) int64  route entries: rt[r, 0] = start node, rt[r, ln[r]-1] = end node
#   ln  (m,)     int64  entries per route (2 for an idle robot)
#   rof, pof (n,) int64 route and position of each goal
#   fw, bw (m, n+2)     prefix sums: fw[r, k] = sum_{t<k} W[rt[t], rt[t+1]];
#                       bw[r, k] = sum_{1<=t<k} W[rt[t+1], rt[t]] (asymmetric only)
#   C (m,) route cost, F (m,) finish time, tp int64[3] the three latest robots,
#   tot float64[1] sum of travel times, dirty (m,) uint8 routes changed since the last save


# ---------------------------------------------------------------------------------------------
# random numbers


@hot
def _rng_next(state: Any) -> Any:
    x = state[0]
    x ^= x << _U13
    x ^= x >> _U7
    x ^= x << _U17
    state[0] = x
    return x


@hot
def rng_float(state: Any) -> float:
    """A uniform float in [0, 1) from the xorshift64 ``state`` (``uint64[1]``, advanced)."""
    return float(_rng_next(state) >> _U11) * _INV53


@hot
def rng_int(state: Any, k: int) -> int:
    """A uniform integer in ``[0, k)`` (``k >= 1``)."""
    return int(rng_float(state) * k)


# ---------------------------------------------------------------------------------------------
# exact search


@jit
def hk_open(start: Any, D: Any, pred: Any) -> Any:
    """Held–Karp for open paths from a fixed start.

    Parameters
    ----------
    start
        ``(n,)`` cost from the start to each node.
    D
        ``(n, n)`` node-to-node costs (``inf`` allowed).
    pred
        ``(n,)`` int64 bitmasks: ``pred[k]`` are the nodes that must come before ``k``.

    Returns
    -------
    numpy.ndarray
        ``dp`` of shape ``(2**n * n,)``: ``dp[mask * n + j]`` is the least cost of a path from
        the start through exactly the nodes of ``mask``, ending at ``j`` (``inf`` if none).
    """
    n = start.shape[0]
    full = 1 << n
    dp = np.full(full * n, np.inf)
    for k in range(n):
        if pred[k] == 0:
            dp[(1 << k) * n + k] = start[k]
    for mask in range(1, full):
        base = mask * n
        for j in range(n):
            if (mask >> j) & 1 == 0:
                continue
            v = dp[base + j]
            if v == np.inf:
                continue
            for k in range(n):
                if (mask >> k) & 1:
                    continue
                if pred[k] & ~mask:
                    continue
                w = v + D[j, k]
                idx = (mask | (1 << k)) * n + k
                if w < dp[idx]:
                    dp[idx] = w
    return dp


@hot
def hk_path(dp: Any, D: Any, n: int, mask: int, end: int, out: Any) -> int:
    """Write the path behind ``dp[mask * n + end]`` into ``out``; return its length.

    Returns 0 when the entry is ``inf`` (no such path). The path is recovered by finding, at
    each step, a predecessor whose table entry plus the leg reproduces the entry exactly (the
    same floating-point sum the table was built from).
    """
    v = dp[mask * n + end]
    if v == np.inf:
        return 0
    cnt = 0
    mm = mask
    while mm:
        cnt += 1
        mm &= mm - 1
    pos = cnt - 1
    j = end
    out[pos] = j
    while mask != (1 << j):
        pm = mask ^ (1 << j)
        found = -1
        for i in range(n):
            if (pm >> i) & 1 == 1 and dp[pm * n + i] + D[i, j] == v:
                found = i
                break
        if found < 0:
            return -1
        mask = pm
        j = found
        v = dp[pm * n + found]
        pos -= 1
        out[pos] = j
    return cnt


@jit
def subset_best(dp: Any, n_sub: int, tail_sub: Any, idle: float, bits: Any, n_full: int) -> Any:
    """Best open path per subset of one robot's goals, indexed by the full goal set.

    ``dp`` is :func:`hk_open` over the robot's ``n_sub`` eligible goals; ``bits[i]`` is the
    full-index bit of its ``i``-th goal; ``tail_sub[i]`` the cost added when the path ends there
    and ``idle`` the cost of the empty path. Returns ``(2**n_full,)`` costs (``inf`` for a
    subset that holds a goal the robot may not visit).
    """
    out = np.full(1 << n_full, np.inf)
    fm = np.zeros(1 << n_sub, np.int64)
    out[0] = idle
    for cm in range(1, 1 << n_sub):
        b = 0
        while (cm >> b) & 1 == 0:
            b += 1
        fm[cm] = fm[cm ^ (1 << b)] | bits[b]
        best = np.inf
        base = cm * n_sub
        for j in range(n_sub):
            if (cm >> j) & 1:
                v = dp[base + j] + tail_sub[j]
                if v < best:
                    best = v
        out[fm[cm]] = best
    return out


@jit
def partition_lex(F: Any, T: Any, mode: int) -> Any:
    """Best split of all goals among the robots, lexicographic.

    Parameters
    ----------
    F, T
        ``(m, 2**n)``: robot ``r``'s finish time and travel time when it takes subset ``mask``
        (``inf`` if it cannot).
    mode
        0: least makespan, then least sum of travel times; 1: least sum, then least makespan.
        The first key is exact; the second is a tie-break (exact when ``m <= 2``).

    Returns
    -------
    tuple
        ``(makespan, sum, choice)``; ``choice[k, mask]`` is the subset robot ``k`` takes when the
        first ``k + 1`` robots share ``mask`` (robot 0 takes what is left).
    """
    m = F.shape[0]
    size = F.shape[1]
    full = size - 1
    choice = np.zeros((m, size), np.int64)
    gM = F[0].copy()
    gS = T[0].copy()
    for mask in range(size):
        choice[0, mask] = mask
    for k in range(1, m):
        nM = np.full(size, np.inf)
        nS = np.full(size, np.inf)
        lo = full if k == m - 1 else 0
        for mask in range(lo, size):
            bm = np.inf
            bs = np.inf
            bc = -1
            A = mask
            while True:
                f = F[k, A]
                if f < np.inf:
                    rest = mask ^ A
                    pm = gM[rest]
                    if pm < np.inf:
                        M = pm if pm > f else f
                        s = gS[rest] + T[k, A]
                        if mode == 0:
                            better = bm > M or (bm == M and s < bs)
                        else:
                            better = s < bs or (s == bs and bm > M)
                        if better:
                            bm = M
                            bs = s
                            bc = A
                if A == 0:
                    break
                A = (A - 1) & mask
            nM[mask] = bm
            nS[mask] = bs
            choice[k, mask] = bc
        gM = nM
        gS = nS
    return gM[full], gS[full], choice


@hot
def _pareto_sweep(
    cm: Any,
    cs: Any,
    ca: Any,
    cp: Any,
    cnt: int,
    oM: Any,
    oS: Any,
    oA: Any,
    oP: Any,
    at: int,
    idx: Any,
    tmp: Any,
) -> int:
    # keep the non-dominated (M, S) of the cnt candidates; append at `at`; return the new end.
    # Bottom-up merge sort of idx by (M, S) in the scratch arrays idx, tmp (>= cnt long).
    for t in range(cnt):
        idx[t] = t
    width = 1
    src = idx
    dst = tmp
    while width < cnt:
        for lo in range(0, cnt, 2 * width):
            mid = min(lo + width, cnt)
            hi = min(lo + 2 * width, cnt)
            x = lo
            y = mid
            for q in range(lo, hi):
                take_x = y >= hi
                if x < mid and y < hi:
                    ax = src[x]
                    ay = src[y]
                    take_x = cm[ax] < cm[ay] or (cm[ax] == cm[ay] and cs[ax] <= cs[ay])
                if x < mid and take_x:
                    dst[q] = src[x]
                    x += 1
                else:
                    dst[q] = src[y]
                    y += 1
        src, dst = dst, src
        width *= 2
    best_s = np.inf
    for t in range(cnt):
        q = src[t]
        if cs[q] < best_s:
            best_s = cs[q]
            oM[at] = cm[q]
            oS[at] = cs[q]
            oA[at] = ca[q]
            oP[at] = cp[q]
            at += 1
    return at


@jit
def _grow_f(a: Any, used: int, cap: int) -> Any:
    b = np.empty(cap)
    for t in range(used):
        b[t] = a[t]
    return b


@jit
def _grow_i(a: Any, used: int, cap: int) -> Any:
    b = np.empty(cap, np.int64)
    for t in range(used):
        b[t] = a[t]
    return b


@jit
def partition_pareto(F: Any, T: Any, alpha: float, beta: float) -> Any:
    """Best split of all goals among the robots for ``alpha * makespan + beta * sum`` (exact).

    Keeps, per robot count and subset, every Pareto-optimal (makespan, sum) pair. Returns
    ``(makespan, sum, subsets)`` with ``subsets[r]`` the bitmask robot ``r`` takes.
    """
    m = F.shape[0]
    size = F.shape[1]
    full = size - 1
    # level storage: flat arrays with per-level, per-mask offsets
    cap = 4 * size + 16
    LM = np.empty(cap)
    LS = np.empty(cap)
    LA = np.empty(cap, np.int64)
    LP = np.empty(cap, np.int64)
    off = np.zeros((m, size + 1), np.int64)
    at = 0
    for mask in range(size):
        off[0, mask] = at
        if F[0, mask] < np.inf:
            LM[at] = F[0, mask]
            LS[at] = T[0, mask]
            LA[at] = mask
            LP[at] = -1
            at += 1
    off[0, size] = at
    ccap = 64
    cm = np.empty(ccap)
    cs = np.empty(ccap)
    ca = np.empty(ccap, np.int64)
    cp = np.empty(ccap, np.int64)
    ci = np.empty(ccap, np.int64)
    ct = np.empty(ccap, np.int64)
    for k in range(1, m):
        lo = full if k == m - 1 else 0
        for mask in range(size):
            off[k, mask] = at
            if mask < lo:
                continue
            cnt = 0
            A = mask
            while True:
                f = F[k, A]
                if f < np.inf:
                    rest = mask ^ A
                    for q in range(off[k - 1, rest], off[k - 1, rest + 1]):
                        if cnt == ccap:
                            ccap *= 2
                            cm = _grow_f(cm, cnt, ccap)
                            cs = _grow_f(cs, cnt, ccap)
                            ca = _grow_i(ca, cnt, ccap)
                            cp = _grow_i(cp, cnt, ccap)
                            ci = np.empty(ccap, np.int64)
                            ct = np.empty(ccap, np.int64)
                        pm = LM[q]
                        cm[cnt] = pm if pm > f else f
                        cs[cnt] = LS[q] + T[k, A]
                        ca[cnt] = A
                        cp[cnt] = q
                        cnt += 1
                if A == 0:
                    break
                A = (A - 1) & mask
            if at + cnt > cap:
                cap = 2 * (at + cnt) + 16
                LM = _grow_f(LM, at, cap)
                LS = _grow_f(LS, at, cap)
                LA = _grow_i(LA, at, cap)
                LP = _grow_i(LP, at, cap)
            at = _pareto_sweep(cm, cs, ca, cp, cnt, LM, LS, LA, LP, at, ci, ct)
        off[k, size] = at
    subsets = np.zeros(m, np.int64)
    best = np.inf
    bq = -1
    for q in range(off[m - 1, full], off[m - 1, full + 1]):
        v = alpha * LM[q] + beta * LS[q]
        if v < best or (v == best and bq >= 0 and LM[q] < LM[bq]):
            best = v
            bq = q
    if bq < 0:
        return np.inf, np.inf, subsets
    bM = LM[bq]
    bS = LS[bq]
    q = bq
    for k in range(m - 1, -1, -1):
        subsets[k] = LA[q]
        q = LP[q]
    return bM, bS, subsets


# ---------------------------------------------------------------------------------------------
# heuristic engine: state maintenance


def make_state(m: int, n: int) -> tuple[Any, ...]:
    """Allocate a state tuple ``S`` for ``m`` idle robots and ``n`` goals (plain Python)."""
    rt = np.zeros((m, n + 2), np.int64)
    for r in range(m):
        rt[r, 0] = n + r
        rt[r, 1] = n + m + r
    return (
        rt,
        np.full(m, 2, np.int64),
        np.full(n, -1, np.int64),
        np.full(n, -1, np.int64),
        np.zeros((m, n + 2)),
        np.zeros((m, n + 2)),
        np.zeros(m),
        np.zeros(m),
        np.full(3, -1, np.int64),
        np.zeros(1),
        np.zeros(m, np.uint8),
    )


@hot
def rebuild(P: Any, S: Any, r: int) -> None:
    """Recompute route ``r``'s prefix sums, cost, finish and goal positions from ``rt``."""
    W, inv_s, t0, _elig, _neigh, _snear, _enear, _pp, _pl, _sp, _sl, ip, _fp = P
    rt, ln, rof, pof, fw, bw, C, F, _tp, _tot, dirty = S
    L = ln[r]
    acc = 0.0
    fw[r, 0] = 0.0
    for t in range(L - 1):
        acc += W[rt[r, t], rt[r, t + 1]]
        fw[r, t + 1] = acc
    C[r] = acc
    F[r] = t0[r] + acc * inv_s[r]
    if ip[3] == 0:
        b = 0.0
        bw[r, 0] = 0.0
        bw[r, 1] = 0.0
        for t in range(1, L - 2):
            b += W[rt[r, t + 1], rt[r, t]]
            bw[r, t + 1] = b
    for t in range(1, L - 1):
        x = rt[r, t]
        rof[x] = r
        pof[x] = t
    dirty[r] = 1


@hot
def refresh(P: Any, S: Any) -> None:
    """Recompute the three latest robots and the sum of travel times (O(m))."""
    _W, inv_s, _t0, _elig, _neigh, _snear, _enear, _pp, _pl, _sp, _sl, ip, _fp = P
    _rt, _ln, _rof, _pof, _fw, _bw, C, F, tp, tot, _dirty = S
    m = ip[1]
    tp[0] = -1
    tp[1] = -1
    tp[2] = -1
    s = 0.0
    for r in range(m):
        s += C[r] * inv_s[r]
        f = F[r]
        if tp[0] < 0 or f > F[tp[0]]:
            tp[2] = tp[1]
            tp[1] = tp[0]
            tp[0] = r
        elif tp[1] < 0 or f > F[tp[1]]:
            tp[2] = tp[1]
            tp[1] = r
        elif tp[2] < 0 or f > F[tp[2]]:
            tp[2] = r
    tot[0] = s


@hot
def energy(P: Any, S: Any) -> float:
    """The current energy ``ea * makespan + eb * sum``."""
    fp = P[12]
    F = S[7]
    tp = S[8]
    tot = S[9]
    return float(fp[0] * F[tp[0]] + fp[1] * tot[0])


@hot
def metric_value(P: Any, S: Any) -> float:
    """The current metric value ``alpha * makespan + beta * sum`` (the energy's tie-break off)."""
    fp = P[12]
    return float(fp[2] * S[7][S[8][0]] + fp[3] * S[9][0])


@hot
def energy_after(P: Any, S: Any, a: int, Ca: float, b: int, Cb: float) -> float:
    """The energy once route ``a`` costs ``Ca`` (and ``b``, if ``b >= 0``, ``Cb``); O(1)."""
    inv_s = P[1]
    t0 = P[2]
    fp = P[12]
    C = S[6]
    F = S[7]
    tp = S[8]
    M = t0[a] + Ca * inv_s[a]
    s = S[9][0] + (Ca - C[a]) * inv_s[a]
    if b >= 0:
        Fb = t0[b] + Cb * inv_s[b]
        if Fb > M:
            M = Fb
        s += (Cb - C[b]) * inv_s[b]
    for q in range(3):
        r = tp[q]
        if r < 0:
            break
        if r != a and r != b:
            if F[r] > M:
                M = F[r]
            break
    return float(fp[0] * M + fp[1] * s)


@hot
def route_cost(P: Any, seq: Any, L: int) -> float:
    """Cost of the route ``seq[:L]`` (start node first, end node last), summed leg by leg."""
    W = P[0]
    c = 0.0
    for t in range(L - 1):
        c += W[seq[t], seq[t + 1]]
    return c


# ---------------------------------------------------------------------------------------------
# move evaluation (O(1)) and materialization (O(L))


@hot
def _seg(P: Any, S: Any, r: int, i: int, j: int, rev: int) -> float:
    fw = S[4]
    if rev != 0 and P[11][3] == 0:
        bw = S[5]
        return float(bw[r, j] - bw[r, i])
    return float(fw[r, j] - fw[r, i])


@hot
def _repl(
    P: Any, S: Any, r: int, i: int, j: int, x0: int, x1: int, cx: float, empty: bool
) -> float:
    # cost of route r with rt[r, i..j] (j = i - 1: nothing) replaced by a piece x0..x1 of cost cx
    W = P[0]
    rt = S[0]
    fw = S[4]
    C = S[6]
    a = rt[r, i - 1]
    z = rt[r, j + 1]
    c = fw[r, i - 1] + (C[r] - fw[r, j + 1])
    if empty:
        c += W[a, z]
    else:
        c += W[a, x0] + cx + W[x1, z]
    return float(c)


@hot
def ev_reverse(P: Any, S: Any, r: int, i: int, j: int) -> float:
    """New cost of route ``r`` after reversing positions ``i..j`` (``1 <= i < j <= ln-2``)."""
    rt = S[0]
    return _repl(P, S, r, i, j, rt[r, j], rt[r, i], _seg(P, S, r, i, j, 1), False)


@hot
def ev_intra(P: Any, S: Any, r: int, i: int, j: int, p: int, rev: int) -> float:
    """New cost of route ``r`` after moving positions ``i..j`` to just after position ``p``.

    ``p <= i - 2`` or ``j + 1 <= p <= ln - 2``; ``rev`` reverses the moved piece (transport).
    """
    W = P[0]
    rt = S[0]
    fw = S[4]
    C = S[6]
    if rev:
        x0 = rt[r, j]
        x1 = rt[r, i]
    else:
        x0 = rt[r, i]
        x1 = rt[r, j]
    cx = _seg(P, S, r, i, j, rev)
    Cr = C[r]
    if p < i:
        return float(
            fw[r, p]
            + W[rt[r, p], x0]
            + cx
            + W[x1, rt[r, p + 1]]
            + (fw[r, i - 1] - fw[r, p + 1])
            + W[rt[r, i - 1], rt[r, j + 1]]
            + (Cr - fw[r, j + 1])
        )
    return float(
        fw[r, i - 1]
        + W[rt[r, i - 1], rt[r, j + 1]]
        + (fw[r, p] - fw[r, j + 1])
        + W[rt[r, p], x0]
        + cx
        + W[x1, rt[r, p + 1]]
        + (Cr - fw[r, p + 1])
    )


@hot
def ev_exchange(
    P: Any, S: Any, a: int, i1: int, j1: int, b: int, i2: int, j2: int, rev1: int, rev2: int
) -> Any:
    """New costs ``(Ca, Cb)`` after exchanging ``a[i1..j1]`` with ``b[i2..j2]`` (``a != b``).

    A piece may be empty (``j = i - 1``: the other piece is inserted before position ``i``), so
    this is transplant (one piece empty), swap, and tail exchange (2-opt*) in one. ``rev1``
    reverses ``a``'s piece on its way into ``b``, ``rev2`` ``b``'s piece into ``a``.
    """
    rt = S[0]
    if j2 >= i2:
        if rev2:
            y0 = rt[b, j2]
            y1 = rt[b, i2]
        else:
            y0 = rt[b, i2]
            y1 = rt[b, j2]
        Ca = _repl(P, S, a, i1, j1, y0, y1, _seg(P, S, b, i2, j2, rev2), False)
    else:
        Ca = _repl(P, S, a, i1, j1, 0, 0, 0.0, True)
    if j1 >= i1:
        if rev1:
            x0 = rt[a, j1]
            x1 = rt[a, i1]
        else:
            x0 = rt[a, i1]
            x1 = rt[a, j1]
        Cb = _repl(P, S, b, i2, j2, x0, x1, _seg(P, S, a, i1, j1, rev1), False)
    else:
        Cb = _repl(P, S, b, i2, j2, 0, 0, 0.0, True)
    return Ca, Cb


@hot
def mat_reverse(S: Any, r: int, i: int, j: int, buf: Any) -> int:
    """Write route ``r`` with ``i..j`` reversed into ``buf``; return its length."""
    rt = S[0]
    L = S[1][r]
    for t in range(L):
        buf[t] = rt[r, t]
    for t in range(i, j + 1):
        buf[t] = rt[r, i + j - t]
    return int(L)


@hot
def mat_intra(S: Any, r: int, i: int, j: int, p: int, rev: int, buf: Any) -> int:
    """Write route ``r`` with ``i..j`` moved after ``p`` (reversed if ``rev``) into ``buf``."""
    rt = S[0]
    L = S[1][r]
    at = 0
    for t in range(L):
        if i <= t <= j:
            continue
        buf[at] = rt[r, t]
        at += 1
        if t == p:
            for q in range(j - i + 1):
                buf[at] = rt[r, j - q] if rev else rt[r, i + q]
                at += 1
    return int(L)


@hot
def _mat_repl(
    S: Any, r: int, i: int, j: int, src: int, si: int, sj: int, rev: int, buf: Any
) -> int:
    rt = S[0]
    L = S[1][r]
    at = 0
    for t in range(i):
        buf[at] = rt[r, t]
        at += 1
    for q in range(sj - si + 1):
        buf[at] = rt[src, sj - q] if rev else rt[src, si + q]
        at += 1
    for t in range(j + 1, L):
        buf[at] = rt[r, t]
        at += 1
    return at


@hot
def mat_exchange(
    S: Any,
    a: int,
    i1: int,
    j1: int,
    b: int,
    i2: int,
    j2: int,
    rev1: int,
    rev2: int,
    buf1: Any,
    buf2: Any,
) -> Any:
    """Write both routes of :func:`ev_exchange` into ``buf1``, ``buf2``; return the lengths."""
    La = _mat_repl(S, a, i1, j1, b, i2, j2, rev2, buf1)
    Lb = _mat_repl(S, b, i2, j2, a, i1, j1, rev1, buf2)
    return La, Lb


@hot
def _commit(P: Any, S: Any, r: int, buf: Any, L: int) -> None:
    rt = S[0]
    for t in range(L):
        rt[r, t] = buf[t]
    S[1][r] = L
    rebuild(P, S, r)


@hot
def _elig_ok(P: Any, S: Any, a: int, i: int, j: int, b: int) -> bool:
    # may robot b take the goals rt[a, i..j]?
    if P[11][4]:
        return True
    elig = P[3]
    rt = S[0]
    for t in range(i, j + 1):  # noqa: SIM110 (a compiled loop, no generator)
        if elig[b, rt[a, t]] == 0:
            return False
    return True


@hot
def prec_ok(P: Any, buf: Any, L: int, posb: Any) -> bool:
    """Whether the single route ``buf[:L]`` respects every precedence (``posb``: scratch)."""
    pp = P[7]
    pl = P[8]
    for t in range(1, L - 1):
        posb[buf[t]] = t
    for t in range(1, L - 1):
        u = buf[t]
        for q in range(pp[u], pp[u + 1]):
            if posb[pl[q]] > t:
                return False
    return True


# ---------------------------------------------------------------------------------------------
# local search


@hot
def push(u: int, qa: Any, qin: Any, qs: Any) -> None:
    """Queue goal ``u`` for the local search (circular queue ``qa``, ``qs = [head, count]``)."""
    if qin[u]:
        return
    n = qa.shape[0]
    qa[(qs[0] + qs[1]) % n] = u
    qs[1] += 1
    qin[u] = 1


@hot
def _push_around(P: Any, S: Any, r: int, t: int, qa: Any, qin: Any, qs: Any) -> None:
    # push the goals at positions t-1, t, t+1 of route r (if goals)
    n = P[11][0]
    rt = S[0]
    L = S[1][r]
    for q in range(t - 1, t + 2):
        if 0 <= q < L:
            x = rt[r, q]
            if x < n:
                push(x, qa, qin, qs)


@hot
def _apply(
    P: Any,
    S: Any,
    mv: Any,
    buf1: Any,
    buf2: Any,
    posb: Any,
    check_prec: bool,
    qa: Any,
    qin: Any,
    qs: Any,
) -> bool:
    # apply move mv = [typ, a, i1, j1, b, i2, j2, p/rev1, rev2]; typ 0 reverse, 1 intra,
    # 2 exchange. Returns False (nothing applied) if a precedence would break.
    typ = mv[0]
    a = mv[1]
    i1 = mv[2]
    j1 = mv[3]
    if typ == 0:
        L = mat_reverse(S, a, i1, j1, buf1)
        if check_prec and not prec_ok(P, buf1, L, posb):
            return False
        _commit(P, S, a, buf1, L)
        _push_around(P, S, a, i1, qa, qin, qs)
        _push_around(P, S, a, j1, qa, qin, qs)
    elif typ == 1:
        p = mv[7]
        L = mat_intra(S, a, i1, j1, p, mv[8], buf1)
        if check_prec and not prec_ok(P, buf1, L, posb):
            return False
        _commit(P, S, a, buf1, L)
        for t in (i1, j1, p):
            if t < S[1][a]:
                _push_around(P, S, a, t, qa, qin, qs)
        # the moved piece now sits elsewhere: push its ends by node
        n = P[11][0]
        for q in range(1, L - 1):
            x = S[0][a, q]
            if x < n and (x == mv[9] or x == mv[10]):
                _push_around(P, S, a, q, qa, qin, qs)
    else:
        b = mv[4]
        i2 = mv[5]
        j2 = mv[6]
        La, Lb = mat_exchange(S, a, i1, j1, b, i2, j2, mv[7], mv[8], buf1, buf2)
        _commit(P, S, a, buf1, La)
        _commit(P, S, b, buf2, Lb)
        _push_around(P, S, a, i1, qa, qin, qs)
        _push_around(P, S, a, i1 + (j2 - i2), qa, qin, qs)
        _push_around(P, S, b, i2, qa, qin, qs)
        _push_around(P, S, b, i2 + (j1 - i1), qa, qin, qs)
    refresh(P, S)
    return True


@hot
def _prec_move_ok(P: Any, S: Any, typ: int, i: int, j: int, p: int, rev: int) -> bool:
    # single route: does reversing i..j (typ 0) or moving i..j after p (typ 1, reversed if rev)
    # keep every precedence? O(piece length x degree), no materialization.
    pp, pl, sp, sl = P[7], P[8], P[9], P[10]
    rt, pof = S[0], S[3]
    ok = True
    flip = typ == 0 or rev != 0
    lo = 0
    hi = -1
    check_pred = False
    if typ == 1:
        if p < i:
            lo, hi, check_pred = p + 1, i - 1, True  # the piece jumps before rt[p+1 .. i-1]
        else:
            lo, hi = j + 1, p  # the piece jumps after rt[j+1 .. p]
    for t in range(i, j + 1):
        x = rt[0, t]
        for q in range(sp[x], sp[x + 1]):
            k = pof[sl[q]]
            if (flip and i <= k <= j) or (not check_pred and lo <= k <= hi):
                ok = False
        if check_pred:
            for q in range(pp[x], pp[x + 1]):
                k = pof[pl[q]]
                if lo <= k <= hi:
                    ok = False
    return ok


@hot
def _cand(
    P: Any,
    S: Any,
    best: Any,
    mv: Any,
    E: float,
    typ: int,
    a: int,
    i1: int,
    j1: int,
    b: int,
    i2: int,
    j2: int,
    x7: int,
    x8: int,
) -> None:
    # record a candidate move if it beats best[0] (and keeps every precedence)
    if best[0] > E and (P[11][5] == 0 or typ == 2 or _prec_move_ok(P, S, typ, i1, j1, x7, x8)):
        best[0] = E
        mv[0] = typ
        mv[1] = a
        mv[2] = i1
        mv[3] = j1
        mv[4] = b
        mv[5] = i2
        mv[6] = j2
        mv[7] = x7
        mv[8] = x8


@hot
def _price(
    P: Any,
    S: Any,
    best: Any,
    mv: Any,
    typ: int,
    a: int,
    i1: int,
    j1: int,
    b: int,
    i2: int,
    j2: int,
) -> None:
    # price one listed candidate (see _try_node) in every orientation that matters
    ln = S[1]
    ok = True
    n1 = 1
    n2 = 1
    if typ == 0:
        ok = i1 >= 1 and j1 <= ln[a] - 2 and j1 > i1
    elif typ == 1:
        ok = 0 <= i2 <= ln[a] - 2 and not (i1 - 1 <= i2 <= j1)
        n1 = 2 if j1 > i1 else 1
    else:
        ok = not (j1 < i1 and j2 < i2)
        if ok and j1 >= i1:
            ok = _elig_ok(P, S, a, i1, j1, b)
        if ok and j2 >= i2:
            ok = _elig_ok(P, S, b, i2, j2, a)
        if typ == 2:
            n1 = 2 if j1 > i1 else 1
            n2 = 2 if j2 > i2 else 1
    if not ok:
        return
    for x in range(n1):
        for y in range(n2):
            Cb = 0.0
            bb = -1
            kind = typ
            x7 = x
            x8 = y
            if typ == 0:
                Ca = ev_reverse(P, S, a, i1, j1)
                x7 = 0
            elif typ == 1:
                Ca = ev_intra(P, S, a, i1, j1, i2, x)
                x7 = i2
                x8 = x
            else:
                if typ == 3:
                    x7 = 1
                    x8 = 1
                kind = 2
                bb = b
                Ca, Cb = ev_exchange(P, S, a, i1, j1, b, i2, j2, x7, x8)
            E = energy_after(P, S, a, Ca, bb, Cb)
            _cand(P, S, best, mv, E, kind, a, i1, j1, bb, i2, j2, x7, x8)


@hot
def _add(cb: Any, cnt: int, typ: int, a: int, i1: int, j1: int, b: int, i2: int, j2: int) -> int:
    cb[cnt, 0] = typ
    cb[cnt, 1] = a
    cb[cnt, 2] = i1
    cb[cnt, 3] = j1
    cb[cnt, 4] = b
    cb[cnt, 5] = i2
    cb[cnt, 6] = j2
    return cnt + 1


@hot
def _try_node(P: Any, S: Any, u: int, best: Any, mv: Any, cb: Any) -> None:
    # scan the granular neighbourhood of goal u; best[0] holds the energy to beat. The
    # candidate moves are listed in cb first (typ 0 reverse a[i1..j1]; 1 move a[i1..j1] after
    # position i2; 2 exchange a[i1..j1] with b[i2..j2]; 3 the same, both pieces reversed) and
    # priced in one loop: one call site per move kind keeps the compiled code small.
    _W, _inv_s, _t0, _elig, neigh, snear, enear, _pp, _pl, _sp, _sl, ip, _fp = P
    _rt, ln, rof, pof, _fw, _bw, _C, _F, _tp, _tot, _dirty = S
    m = ip[1]
    K = ip[2]
    a = rof[u]
    i = pof[u]
    La = ln[a]
    last = La - 2
    c = 0
    # u first / last of its own route
    c = _add(cb, c, 0, a, 1, i, -1, 0, 0)
    c = _add(cb, c, 0, a, i, last, -1, 0, 0)
    for t in range(K):
        v = neigh[u, t]
        b = rof[v]
        k = pof[v]
        if a == b:
            if i < k:
                c = _add(cb, c, 0, a, i + 1, k, -1, 0, 0)
                c = _add(cb, c, 0, a, i, k - 1, -1, 0, 0)
            else:
                c = _add(cb, c, 0, a, k + 1, i, -1, 0, 0)
                c = _add(cb, c, 0, a, k, i - 1, -1, 0, 0)
        Lb = ln[b]
        for ln_ in range(1, 4):
            for side in range(2 if ln_ > 1 else 1):
                si = i if side == 0 else i - ln_ + 1
                sj = si + ln_ - 1
                if si < 1 or sj > last:
                    continue
                if a == b:
                    c = _add(cb, c, 1, a, si, sj, -1, k, 0)
                    c = _add(cb, c, 1, a, si, sj, -1, k - 1, 0)
                    continue
                # transplant after v / before v
                c = _add(cb, c, 2, a, si, sj, b, k + 1, k)
                c = _add(cb, c, 2, a, si, sj, b, k, k - 1)
                if ln_ <= 2:
                    # swap with the piece just after v / just before v
                    for l2 in range(1, 3):
                        if k + l2 <= Lb - 2:
                            c = _add(cb, c, 2, a, si, sj, b, k + 1, k + l2)
                        if k - l2 >= 1:
                            c = _add(cb, c, 2, a, si, sj, b, k - l2, k - 1)
                    if ln_ == 1:
                        c = _add(cb, c, 2, a, i, i, b, k, k)
        if a != b:
            # tail exchanges (2-opt*) that make u and v adjacent
            c = _add(cb, c, 2, a, i + 1, last, b, k, Lb - 2)
            c = _add(cb, c, 2, a, i, last, b, k + 1, Lb - 2)
            # reversed variants: a: ... u, v, b[k-1] ... b[1]; b: start, a[last] ... a[i+1], ...
            # and b: start, a[last] ... u, v, ...; a: ..., b[k-1] ... b[1]
            c = _add(cb, c, 3, a, i + 1, last, b, 1, k)
            c = _add(cb, c, 3, a, i, last, b, 1, k - 1)
    if m > 1:
        for b in range(m):
            if b == a:
                continue
            Lb = ln[b]
            near_s = snear[u, b] != 0 or Lb == 2
            near_e = enear[u, b] != 0
            if not (near_s or near_e):
                continue
            for ln_ in range(1, 4):
                for side in range(2 if ln_ > 1 else 1):
                    si = i if side == 0 else i - ln_ + 1
                    sj = si + ln_ - 1
                    if si < 1 or sj > last:
                        continue
                    if near_s:
                        c = _add(cb, c, 2, a, si, sj, b, 1, 0)
                    if near_e and Lb > 2:
                        c = _add(cb, c, 2, a, si, sj, b, Lb - 1, Lb - 2)
            if near_s and Lb > 2:
                c = _add(cb, c, 2, a, i, last, b, 1, Lb - 2)
                c = _add(cb, c, 2, a, i, last, b, 1, 0)
    for q in range(c):
        _price(P, S, best, mv, cb[q, 0], cb[q, 1], cb[q, 2], cb[q, 3], cb[q, 4], cb[q, 5], cb[q, 6])


@hot
def _ls_core(
    P: Any,
    S: Any,
    qa: Any,
    qin: Any,
    qs: Any,
    buf1: Any,
    buf2: Any,
    posb: Any,
    max_moves: int,
    best: Any,
    mv: Any,
    cb: Any,
) -> int:
    ip = P[11]
    tol_rel = P[12][7]
    check_prec = ip[5] != 0
    moves = 0
    n = qa.shape[0]
    while qs[1] > 0 and moves < max_moves:
        u = qa[qs[0]]
        qs[0] = (qs[0] + 1) % n
        qs[1] -= 1
        qin[u] = 0
        E0 = energy(P, S)
        best[0] = E0 - tol_rel * (1.0 + abs(E0))
        mv[0] = -1
        _try_node(P, S, u, best, mv, cb)
        if mv[0] >= 0:
            rt = S[0]
            mv[9] = rt[mv[1], mv[2]]
            mv[10] = rt[mv[1], mv[3]]
            if _apply(P, S, mv, buf1, buf2, posb, check_prec, qa, qin, qs):
                moves += 1
                push(u, qa, qin, qs)
    return moves


@jit
def local_search(
    P: Any, S: Any, qa: Any, qin: Any, qs: Any, buf1: Any, buf2: Any, posb: Any, max_moves: int
) -> int:
    """Descend to a local optimum of the energy from the goals queued in ``qa``.

    ``qa`` (n,), ``qin`` (n,) uint8 and ``qs = [head, count]`` are the don't-look queue;
    ``buf1``, ``buf2`` (n + 2,) and ``posb`` (n,) are scratch. With ``full_check`` set
    (``ip[6]``), an empty queue is refilled with every goal until a full pass finds nothing.
    Returns the number of moves applied.
    """
    ip = P[11]
    n = ip[0]
    best = np.zeros(1)
    mv = np.zeros(11, np.int64)
    cb = np.zeros((4 + 30 * ip[2] + 14 * ip[1], 7), np.int64)
    total = _ls_core(P, S, qa, qin, qs, buf1, buf2, posb, max_moves, best, mv, cb)
    if ip[6] != 0:
        while total < max_moves:
            for u in range(n):
                push(u, qa, qin, qs)
            got = _ls_core(P, S, qa, qin, qs, buf1, buf2, posb, max_moves - total, best, mv, cb)
            total += got
            if got == 0:
                break
    return total


# ---------------------------------------------------------------------------------------------
# construction, ruin and recreate


@hot
def recreate(
    P: Any, S: Any, rng: Any, rem: Any, cnt: int, blink: float, qa: Any, qin: Any, qs: Any
) -> None:
    """Insert the goals ``rem[:cnt]`` (not on any route) one by one at their cheapest place.

    "Cheapest" is by energy, so a long route is avoided under the makespan; ``blink`` skips
    each place with that probability (randomized insertion). Precedences are respected for a
    single robot. Inserted goals and their new neighbours are queued for local search.
    """
    W, _inv_s, _t0, elig, _neigh, _snear, _enear, pp, pl, sp, sl, ip, _fp = P
    rt, ln, rof, pof, _fw, _bw, C, _F, _tp, _tot, _dirty = S
    m = ip[1]
    has_prec = ip[5] != 0
    for t in range(cnt - 1, 0, -1):
        q = rng_int(rng, t + 1)
        x = rem[t]
        rem[t] = rem[q]
        rem[q] = x
    for t in range(cnt):
        x = rem[t]
        bestE = np.inf
        br = -1
        bp = -1
        for attempt in range(2):
            bl = blink if attempt == 0 else 0.0
            for b in range(m):
                if elig[b, x] == 0:
                    continue
                Lb = ln[b]
                lo = 1
                hi = Lb - 1
                if has_prec:
                    for q in range(pp[x], pp[x + 1]):
                        y = pl[q]
                        if rof[y] >= 0 and pof[y] + 1 > lo:
                            lo = pof[y] + 1
                    for q in range(sp[x], sp[x + 1]):
                        y = sl[q]
                        if rof[y] >= 0 and pof[y] < hi:
                            hi = pof[y]
                for p in range(lo, hi + 1):
                    if bl > 0.0 and rng_float(rng) < bl:
                        continue
                    a_ = rt[b, p - 1]
                    z = rt[b, p]
                    Cb = C[b] + W[a_, x] + W[x, z] - W[a_, z]
                    E = energy_after(P, S, b, Cb, -1, 0.0)
                    if bestE > E:
                        bestE = E
                        br = b
                        bp = p
            if br >= 0:
                break
        if br < 0:
            # nothing eligible (cannot happen for validated input): first robot, at the end
            br = 0
            bp = ln[0] - 1
        Lb = ln[br]
        for q in range(Lb, bp, -1):
            rt[br, q] = rt[br, q - 1]
        rt[br, bp] = x
        ln[br] = Lb + 1
        rebuild(P, S, br)
        refresh(P, S)
        _push_around(P, S, br, bp, qa, qin, qs)


@hot
def _ruin(
    P: Any, S: Any, rng: Any, rem: Any, flags: Any, rflag: Any, buf: Any, qmax: int, lmax: int
) -> int:
    # remove strings of goals around a random seed goal (SISR-like); return how many
    _W, _inv_s, _t0, _elig, neigh, _snear, _enear, _pp, _pl, _sp, _sl, ip, _fp = P
    rt, ln, rof, pof, _fw, _bw, _C, _F, _tp, _tot, _dirty = S
    n = ip[0]
    m = ip[1]
    K = neigh.shape[1]
    q = 1 + rng_int(rng, qmax)
    c = rng_int(rng, n)
    cnt = 0
    for t in range(-1, K):
        if cnt >= q:
            break
        v = c if t < 0 else neigh[c, t]
        if flags[v]:
            continue
        r = rof[v]
        Lr = ln[r] - 2
        lm = lmax
        if Lr < lm:
            lm = Lr
        if q - cnt < lm:
            lm = q - cnt
        ll = 1 + rng_int(rng, lm)
        k = pof[v]
        lo = k - ll + 1
        if lo < 1:
            lo = 1
        hi = k
        if Lr - ll + 1 < hi:
            hi = Lr - ll + 1
        s = lo + rng_int(rng, hi - lo + 1)
        for t2 in range(s, s + ll):
            x = rt[r, t2]
            if not flags[x]:
                flags[x] = 1
                rem[cnt] = x
                cnt += 1
        rflag[r] = 1
    for r in range(m):
        if rflag[r]:
            L = ln[r]
            at = 0
            for t in range(L):
                x = rt[r, t]
                if x < n and flags[x]:
                    continue
                buf[at] = x
                at += 1
            _commit(P, S, r, buf, at)
            rflag[r] = 0
    for t in range(cnt):
        x = rem[t]
        flags[x] = 0
        rof[x] = -1
        pof[x] = -1
    refresh(P, S)
    return cnt


@hot
def _kick(
    P: Any, S: Any, rng: Any, buf: Any, posb: Any, qa: Any, qin: Any, qs: Any, lmax: int
) -> bool:
    # segment exchange inside one route (the double bridge of a path: A B C D -> A C B D)
    n = P[11][0]
    ln, rof, pof = S[1], S[2], S[3]
    u = rng_int(rng, n)
    r = rof[u]
    L = ln[r] - 2
    if L < 3:
        return False
    i = pof[u]
    if i > L - 1:
        i = L - 1
    room = L - i + 1
    l1 = 1 + rng_int(rng, min(lmax, room - 1))
    l2 = 1 + rng_int(rng, min(lmax, room - l1))
    j = i + l1
    if j + l2 - 1 > L:
        return False
    blen = mat_intra(S, r, j, j + l2 - 1, i - 1, 0, buf)
    if P[11][5] != 0 and not prec_ok(P, buf, blen, posb):
        return False
    _commit(P, S, r, buf, blen)
    refresh(P, S)
    for t in (i, j, j + l2 - 1, i + l2):
        if t <= L:
            _push_around(P, S, r, t, qa, qin, qs)
    return True


@hot
def save_routes(S: Any, rtc: Any, lnc: Any, all_routes: bool) -> None:
    """Copy the routes (all, or those changed since the last save) into ``rtc``, ``lnc``."""
    rt, ln, dirty = S[0], S[1], S[10]
    m = ln.shape[0]
    for r in range(m):
        if all_routes or dirty[r]:
            L = ln[r]
            for t in range(L):
                rtc[r, t] = rt[r, t]
            lnc[r] = L
        dirty[r] = 0


@hot
def load_routes(P: Any, S: Any, rtc: Any, lnc: Any, all_routes: bool) -> None:
    """Restore the routes saved in ``rtc``, ``lnc`` (all, or the changed ones) and rebuild."""
    rt, ln, dirty = S[0], S[1], S[10]
    m = ln.shape[0]
    for r in range(m):
        if all_routes or dirty[r]:
            L = lnc[r]
            for t in range(L):
                rt[r, t] = rtc[r, t]
            ln[r] = L
            rebuild(P, S, r)
        dirty[r] = 0
    refresh(P, S)


@hot
def better(v: float, e: float, bv: float, be: float, tol: float) -> bool:
    """Whether value ``v`` (energy ``e``) beats ``bv`` (``be``) beyond the relative ``tol``."""
    s = tol * (1.0 + abs(bv))
    if v < bv - s:
        return True
    return v <= bv + s and e < be - tol * (1.0 + abs(be))


@jit
def ils_run(
    P: Any,
    S: Any,
    rtc: Any,
    lnc: Any,
    rtb: Any,
    lnb: Any,
    rng: Any,
    n_iter: int,
    T_start: float,
    T_end: float,
    vals: Any,
) -> int:
    """Iterated local search with simulated-annealing acceptance, ``n_iter`` iterations.

    ``S`` is the working state and must equal the current solution ``(rtc, lnc)`` on entry;
    ``(rtb, lnb)`` is the best. ``vals`` = [current energy, best metric, best energy,
    iterations since the best improved, restart-after] is read and updated. Each iteration
    perturbs (ruin-and-recreate with probability ``fp[6]``, else a segment exchange), runs
    :func:`local_search` and accepts by Metropolis at a temperature falling geometrically from
    ``T_start`` (first iteration) towards ``T_end`` (reached after the last). Returns the
    number of improvements of the best.
    """
    _W, _inv_s, _t0, _elig, _neigh, _snear, _enear, _pp, _pl, _sp, _sl, ip, fp = P
    n = ip[0]
    tol = fp[7]
    qa = np.zeros(n, np.int64)
    qin = np.zeros(n, np.uint8)
    qs = np.zeros(2, np.int64)
    buf1 = np.zeros(n + 2, np.int64)
    buf2 = np.zeros(n + 2, np.int64)
    posb = np.zeros(n, np.int64)
    rem = np.zeros(n, np.int64)
    flags = np.zeros(n, np.uint8)
    rflag = np.zeros(ip[1], np.uint8)
    lmax = ip[7]
    qmax = int(fp[5] * n) + 1
    if qmax < min(n // 2, 8):
        qmax = min(n // 2, 8)  # small instances: ruins of up to half the goals
    if qmax > n:
        qmax = n
    if qmax < 1:
        qmax = 1
    big_moves = 50 * (n + 10)
    improved = 0
    for it in range(n_iter):
        if T_start > 0.0 and T_end > 0.0:
            T = T_start * (T_end / T_start) ** (it / n_iter)
        else:
            T = T_start
        if rng_float(rng) < fp[6] or not _kick(P, S, rng, buf1, posb, qa, qin, qs, lmax):
            cnt = _ruin(P, S, rng, rem, flags, rflag, buf1, qmax, lmax)
            recreate(P, S, rng, rem, cnt, fp[4], qa, qin, qs)
        local_search(P, S, qa, qin, qs, buf1, buf2, posb, big_moves)
        E = energy(P, S)
        dE = E - vals[0]
        if dE < 0.0 or (T > 0.0 and rng_float(rng) < np.exp(-dE / T)):
            vals[0] = E
            save_routes(S, rtc, lnc, False)
            V = metric_value(P, S)
            if better(V, E, vals[1], vals[2], tol):
                vals[1] = V
                vals[2] = E
                vals[3] = 0.0
                save_routes(S, rtb, lnb, True)
                improved += 1
        else:
            load_routes(P, S, rtc, lnc, False)
        vals[3] += 1.0
        if vals[4] > 0 and vals[3] > 0 and vals[3] % vals[4] == 0:
            # stagnation: go back to the best
            load_routes(P, S, rtb, lnb, True)
            save_routes(S, rtc, lnc, True)
            vals[0] = energy(P, S)
    return improved


@jit
def anneal_run(
    P: Any,
    S: Any,
    rtb: Any,
    lnb: Any,
    rng: Any,
    n_iter: int,
    T_start: float,
    T_end: float,
    vals: Any,
) -> int:
    """Plain simulated annealing with the spec's moves, ``n_iter`` proposals.

    Moves (chosen at random, guided by neighbour lists with probability 0.9): reverse a piece
    of a route (2-opt), transport a piece within its route (or-opt), swap pieces of two routes,
    transplant a piece into another route, also a random one so that idle robots get goals
    (and tail exchange, a swap of suffixes). Each move is
    priced in O(1) against the energy and accepted by Metropolis. ``vals`` as in
    :func:`ils_run` (only the first three entries). Returns the number of best improvements.
    """
    _W, _inv_s, _t0, _elig, neigh, _snear, _enear, _pp, _pl, _sp, _sl, ip, fp = P
    rt, ln, rof, pof, _fw, _bw, _C, _F, _tp, _tot, _dirty = S
    n = ip[0]
    m = ip[1]
    K = ip[2]
    tol = fp[7]
    check_prec = ip[5] != 0
    buf1 = np.zeros(n + 2, np.int64)
    buf2 = np.zeros(n + 2, np.int64)
    posb = np.zeros(n, np.int64)
    qa = np.zeros(n, np.int64)
    qin = np.zeros(n, np.uint8)
    qs = np.zeros(2, np.int64)
    mv = np.zeros(11, np.int64)
    improved = 0
    E0 = energy(P, S)
    for it in range(n_iter):
        if T_start > 0.0 and T_end > 0.0:
            T = T_start * (T_end / T_start) ** (it / n_iter)
        else:
            T = T_start
        u = rng_int(rng, n)
        if rng_float(rng) < 0.9 and K > 0:
            v = neigh[u, rng_int(rng, K)]
        else:
            v = rng_int(rng, n)
            if v == u:
                continue
        a = rof[u]
        i = pof[u]
        b = rof[v]
        k = pof[v]
        la = ln[a] - 2
        mv[0] = -1
        typ = rng_int(rng, 4)
        if m > 1 and rng_float(rng) < 0.1:
            # transplant into a random robot's route at a random place (reaches idle robots)
            b = rng_int(rng, m - 1)
            if b >= a:
                b += 1
            k = rng_int(rng, ln[b] - 1)
            typ = 0
        ll = 1 + rng_int(rng, 3)
        rev = rng_int(rng, 2)
        Enew = np.inf
        if a == b:
            if typ <= 1:
                # reverse: make u and v adjacent
                if i < k:
                    si, sj = i + 1, k
                else:
                    si, sj = k + 1, i
                if sj > si:
                    Enew = energy_after(P, S, a, ev_reverse(P, S, a, si, sj), -1, 0.0)
                    mv[0] = 0
                    mv[1] = a
                    mv[2] = si
                    mv[3] = sj
            else:
                # transport u's piece after v (or before v)
                si = i
                sj = i + ll - 1
                if sj > la:
                    sj = la
                p = k if typ == 2 else k - 1
                if not (p < 0 or p > la or (si - 1 <= p <= sj)):
                    Enew = energy_after(P, S, a, ev_intra(P, S, a, si, sj, p, rev), -1, 0.0)
                    mv[0] = 1
                    mv[1] = a
                    mv[2] = si
                    mv[3] = sj
                    mv[7] = p
                    mv[8] = rev
        else:
            lb = ln[b] - 2
            si = i
            sj = i + ll - 1
            if sj > la:
                sj = la
            if typ == 0 or typ == 1:
                # transplant u's piece after v / before v
                i2 = k + 1 if typ == 0 else k
                j2 = i2 - 1
                rev2 = 0
            elif typ == 2:
                # swap u's piece with a piece starting at v
                i2 = k
                j2 = k + rng_int(rng, 3)
                if j2 > lb:
                    j2 = lb
                rev2 = rng_int(rng, 2)
            else:
                # tail exchange: a[i..] <-> b[k+1..]
                sj = la
                i2 = k + 1
                j2 = lb
                rev = 0
                rev2 = 0
            if _elig_ok(P, S, a, si, sj, b) and (j2 < i2 or _elig_ok(P, S, b, i2, j2, a)):
                Ca, Cb = ev_exchange(P, S, a, si, sj, b, i2, j2, rev, rev2)
                Enew = energy_after(P, S, a, Ca, b, Cb)
                mv[0] = 2
                mv[1] = a
                mv[2] = si
                mv[3] = sj
                mv[4] = b
                mv[5] = i2
                mv[6] = j2
                mv[7] = rev
                mv[8] = rev2
        if mv[0] < 0:
            continue
        dE = Enew - E0
        if dE < 0.0 or (T > 0.0 and rng_float(rng) < np.exp(-dE / T)):
            mv[9] = rt[mv[1], mv[2]]
            mv[10] = rt[mv[1], mv[3]]
            if not _apply(P, S, mv, buf1, buf2, posb, check_prec, qa, qin, qs):
                continue
            for t in range(qs[1]):
                qin[qa[(qs[0] + t) % n]] = 0
            qs[0] = 0
            qs[1] = 0
            E0 = energy(P, S)
            V = metric_value(P, S)
            if better(V, E0, vals[1], vals[2], tol):
                vals[1] = V
                vals[2] = E0
                save_routes(S, rtb, lnb, True)
                improved += 1
    vals[0] = E0
    return improved


# ---------------------------------------------------------------------------------------------
# the plain-Python twin


def python_kernels() -> types.ModuleType:
    """This module's source executed by the plain interpreter (``njit`` is the identity).

    The reference implementation: same algorithms, no compilation, so tests can run one test
    class against both and catch anything compilation changes.
    """
    name = __name__ + "_python"
    mod = sys.modules.get(name)
    if mod is not None:
        return mod
    src = Path(__file__).read_text(encoding="utf-8")
    mod = types.ModuleType(name)
    mod.__file__ = __file__

    def _identity(*args: Any, **kwargs: Any) -> Any:
        if len(args) == 1 and callable(args[0]) and not kwargs:
            return args[0]
        return lambda f: f

    code = compile(src.replace("from numba import njit", "njit = _identity_"), __file__, "exec")
    mod.__dict__["_identity_"] = _identity
    exec(code, mod.__dict__)
    sys.modules[name] = mod
    return mod
