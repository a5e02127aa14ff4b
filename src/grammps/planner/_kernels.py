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

The problem is a tuple ``P`` (see :func:`make_problem`) and the state a tuple ``S`` (see
:func:`make_state`); every slot is read by its name (``P[P_W]``, ``P[P_IP][I_N]``,
``S[S_RT]``), module-level integer constants that numba compiles in as literals.
:func:`python_kernels` returns this module with every kernel replaced by numba's uncompiled
original (``py_func``, callees rebound to the uncompiled ones): the reference implementation the
tests run against the compiled one. Random numbers come from
an explicit xorshift64 state (``uint64[1]``).
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any, Final, TypeAlias, TypeVar, cast

import numpy as np
from numba import njit
from numba.core.dispatcher import Dispatcher

_F = TypeVar("_F", bound=Callable[..., Any])

#: the problem tuple ``P`` (slots ``P_*``) and the state tuple ``S`` (slots ``S_*``)
Problem: TypeAlias = tuple[Any, ...]
State: TypeAlias = tuple[Any, ...]

__all__ = [
    "FP_LEN",
    "F_ALPHA",
    "F_BETA",
    "F_BLINK",
    "F_EA",
    "F_EB",
    "F_P_RUIN",
    "F_RUIN_FRAC",
    "F_TOL",
    "IP_LEN",
    "I_ALL_ELIG",
    "I_FULL_CHECK",
    "I_HAS_PREC",
    "I_K",
    "I_M",
    "I_N",
    "I_RUIN_LEN",
    "I_SYM",
    "M_A",
    "M_B",
    "M_I1",
    "M_I2",
    "M_J1",
    "M_J2",
    "M_LEN",
    "M_NODE_I",
    "M_NODE_J",
    "M_TYP",
    "M_X1",
    "M_X2",
    "P_ELIG",
    "P_ENEAR",
    "P_FP",
    "P_INV_S",
    "P_IP",
    "P_LEN",
    "P_NEIGH",
    "P_PL",
    "P_PP",
    "P_SL",
    "P_SNEAR",
    "P_SP",
    "P_T0",
    "P_W",
    "Q_COUNT",
    "Q_HEAD",
    "S_BW",
    "S_C",
    "S_DIRTY",
    "S_F",
    "S_FW",
    "S_LEN",
    "S_LN",
    "S_POF",
    "S_ROF",
    "S_RT",
    "S_TOT",
    "S_TP",
    "V_BEST",
    "V_BEST_ENERGY",
    "V_ENERGY",
    "V_LEN",
    "V_RESTART",
    "V_STALL",
    "Problem",
    "State",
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
    "make_problem",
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
    "python_twin",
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
    """``numba.njit(cache=True, nogil=True)``, typed for mypy (``nogil``: a search releases the
    interpreter lock, so a node's transport thread takes messages in while its leader plans)."""
    return cast(_F, njit(cache=True, nogil=True)(f))


def hot(f: _F) -> _F:
    """``numba.njit(cache=True, nogil=True)`` without the reference-counting runtime (no
    allocation)."""
    return cast(_F, njit(cache=True, nogil=True, _nrt=False)(f))  # type: ignore[call-overload]


_U13 = np.uint64(13)
_U7 = np.uint64(7)
_U17 = np.uint64(17)
_U11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0

# Every tuple and record slot has a name: module-level ints, which numba freezes into the
# compiled code as constants (a tuple read ``P[P_W]`` compiles exactly like ``P[0]``).

# Problem tuple P (see make_problem)
P_W: Final = 0  # (N, N) float64 extended costs, N = n + 2m, finite (inf replaced by a big value)
P_INV_S: Final = 1  # (m,) float64 1 / speed
P_T0: Final = 2  # (m,) float64 entry clocks
P_ELIG: Final = 3  # (m, n) uint8 robot r may visit goal g
P_NEIGH: Final = 4  # (n, K) int64 nearest goals of each goal
P_SNEAR: Final = 5  # (n, m) uint8 goal is among the nearest to robot r's start
P_ENEAR: Final = 6  # (n, m) uint8 goal is among the nearest to robot r's end (by tail)
P_PP: Final = 7  # predecessors of each goal (CSR pointers), single robot only
P_PL: Final = 8  # predecessors of each goal (CSR list)
P_SP: Final = 9  # successors of each goal (CSR pointers)
P_SL: Final = 10  # successors of each goal (CSR list)
P_IP: Final = 11  # int64[IP_LEN] integer parameters, I_* below
P_FP: Final = 12  # float64[FP_LEN] float parameters, F_* below
P_LEN: Final = 13
# P[P_IP]: integer parameters
I_N: Final = 0  # goals
I_M: Final = 1  # robots
I_K: Final = 2  # neighbours per goal
I_SYM: Final = 3  # 1: the goal costs are symmetric (no backward prefix sums)
I_ALL_ELIG: Final = 4  # 1: every robot may visit every goal
I_HAS_PREC: Final = 5  # 1: precedences (single robot)
I_FULL_CHECK: Final = 6  # 1: the local search checks every pair, not only near ones
I_RUIN_LEN: Final = 7  # longest string a ruin removes
IP_LEN: Final = 8
# P[P_FP]: float parameters
F_EA: Final = 0  # energy weight of the makespan
F_EB: Final = 1  # energy weight of the sum of travel times
F_ALPHA: Final = 2  # metric weight of the makespan
F_BETA: Final = 3  # metric weight of the sum
F_BLINK: Final = 4  # probability of skipping the best insertion (SISR blinks)
F_RUIN_FRAC: Final = 5  # share of the goals a ruin removes
F_P_RUIN: Final = 6  # probability that a kick is a ruin (else a segment exchange)
F_TOL: Final = 7  # relative tolerance of an improvement
FP_LEN: Final = 8
# State tuple S (see make_state)
S_RT: Final = 0  # (m, n+2) int64 routes: rt[r, 0] start node, rt[r, ln[r]-1] end node
S_LN: Final = 1  # (m,) int64 entries per route (2 for an idle robot)
S_ROF: Final = 2  # (n,) int64 route of each goal
S_POF: Final = 3  # (n,) int64 position of each goal
S_FW: Final = 4  # (m, n+2) prefix sums fw[r, k] = sum_{t<k} W[rt[t], rt[t+1]]
S_BW: Final = 5  # (m, n+2) bw[r, k] = sum_{1<=t<k} W[rt[t+1], rt[t]] (asymmetric only)
S_C: Final = 6  # (m,) route cost
S_F: Final = 7  # (m,) finish time
S_TP: Final = 8  # int64[3] the three latest robots
S_TOT: Final = 9  # float64[1] sum of travel times
S_DIRTY: Final = 10  # (m,) uint8 routes changed since the last save
S_LEN: Final = 11
# a move record mv (int64[M_LEN]) and the candidate rows of the local search
M_TYP: Final = 0  # 0 reverse a[i1..j1]; 1 move a[i1..j1] (intra); 2 exchange; 3 both reversed
M_A: Final = 1  # route a
M_I1: Final = 2  # first position of a's piece
M_J1: Final = 3  # last position of a's piece
M_B: Final = 4  # route b (exchange)
M_I2: Final = 5  # first position of b's piece (intra: where a's piece goes)
M_J2: Final = 6  # last position of b's piece
M_X1: Final = 7  # intra: insertion position; exchange: a's piece reversed
M_X2: Final = 8  # intra: the piece reversed; exchange: b's piece reversed
M_NODE_I: Final = 9  # the node at a[i1] before the move
M_NODE_J: Final = 10  # the node at a[j1] before the move
M_LEN: Final = 11
# the search values vals (float64[V_LEN]), read and updated by ils_run / anneal_run
V_ENERGY: Final = 0  # current energy
V_BEST: Final = 1  # best metric value
V_BEST_ENERGY: Final = 2  # energy of the best
V_STALL: Final = 3  # iterations since the best improved
V_RESTART: Final = 4  # restart from the best after this many stalled iterations (0: never)
V_LEN: Final = 5
# the local search's queue state qs (int64[2])
Q_HEAD: Final = 0
Q_COUNT: Final = 1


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


def make_problem(
    *,
    W: Any,
    inv_s: Any,
    t0: Any,
    elig: Any,
    neigh: Any,
    snear: Any,
    enear: Any,
    pp: Any,
    pl: Any,
    sp: Any,
    sl: Any,
    ip: Any,
    fp: Any,
) -> Problem:
    """The problem tuple ``P`` from its named parts (plain Python; slots ``P_*``)."""
    parts = {
        P_W: W,
        P_INV_S: inv_s,
        P_T0: t0,
        P_ELIG: elig,
        P_NEIGH: neigh,
        P_SNEAR: snear,
        P_ENEAR: enear,
        P_PP: pp,
        P_PL: pl,
        P_SP: sp,
        P_SL: sl,
        P_IP: ip,
        P_FP: fp,
    }
    assert ip.shape == (IP_LEN,) and fp.shape == (FP_LEN,)
    return tuple(parts[k] for k in range(P_LEN))


def make_state(m: int, n: int) -> State:
    """Allocate a state tuple ``S`` for ``m`` idle robots and ``n`` goals (plain Python)."""
    rt = np.zeros((m, n + 2), np.int64)
    for r in range(m):
        rt[r, 0] = n + r
        rt[r, 1] = n + m + r
    parts = {
        S_RT: rt,
        S_LN: np.full(m, 2, np.int64),
        S_ROF: np.full(n, -1, np.int64),
        S_POF: np.full(n, -1, np.int64),
        S_FW: np.zeros((m, n + 2)),
        S_BW: np.zeros((m, n + 2)),
        S_C: np.zeros(m),
        S_F: np.zeros(m),
        S_TP: np.full(3, -1, np.int64),
        S_TOT: np.zeros(1),
        S_DIRTY: np.zeros(m, np.uint8),
    }
    return tuple(parts[k] for k in range(S_LEN))


@hot
def rebuild(P: Problem, S: State, r: int) -> None:
    """Recompute route ``r``'s prefix sums, cost, finish and goal positions from ``rt``."""
    W = P[P_W]
    inv_s = P[P_INV_S]
    t0 = P[P_T0]
    ip = P[P_IP]
    rt = S[S_RT]
    ln = S[S_LN]
    rof = S[S_ROF]
    pof = S[S_POF]
    fw = S[S_FW]
    bw = S[S_BW]
    C = S[S_C]
    F = S[S_F]
    dirty = S[S_DIRTY]
    L = ln[r]
    acc = 0.0
    fw[r, 0] = 0.0
    for t in range(L - 1):
        acc += W[rt[r, t], rt[r, t + 1]]
        fw[r, t + 1] = acc
    C[r] = acc
    F[r] = t0[r] + acc * inv_s[r]
    if ip[I_SYM] == 0:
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
def refresh(P: Problem, S: State) -> None:
    """Recompute the three latest robots and the sum of travel times (O(m))."""
    inv_s = P[P_INV_S]
    ip = P[P_IP]
    C = S[S_C]
    F = S[S_F]
    tp = S[S_TP]
    tot = S[S_TOT]
    m = ip[I_M]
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
def energy(P: Problem, S: State) -> float:
    """The current energy ``ea * makespan + eb * sum``."""
    fp = P[P_FP]
    F = S[S_F]
    tp = S[S_TP]
    tot = S[S_TOT]
    return float(fp[F_EA] * F[tp[0]] + fp[F_EB] * tot[0])


@hot
def metric_value(P: Problem, S: State) -> float:
    """The current metric value ``alpha * makespan + beta * sum`` (the energy's tie-break off)."""
    fp = P[P_FP]
    return float(fp[F_ALPHA] * S[S_F][S[S_TP][0]] + fp[F_BETA] * S[S_TOT][0])


@hot
def energy_after(P: Problem, S: State, a: int, Ca: float, b: int, Cb: float) -> float:
    """The energy once route ``a`` costs ``Ca`` (and ``b``, if ``b >= 0``, ``Cb``); O(1)."""
    inv_s = P[P_INV_S]
    t0 = P[P_T0]
    fp = P[P_FP]
    C = S[S_C]
    F = S[S_F]
    tp = S[S_TP]
    M = t0[a] + Ca * inv_s[a]
    s = S[S_TOT][0] + (Ca - C[a]) * inv_s[a]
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
    return float(fp[F_EA] * M + fp[F_EB] * s)


@hot
def route_cost(P: Problem, seq: Any, L: int) -> float:
    """Cost of the route ``seq[:L]`` (start node first, end node last), summed leg by leg."""
    W = P[P_W]
    c = 0.0
    for t in range(L - 1):
        c += W[seq[t], seq[t + 1]]
    return c


# ---------------------------------------------------------------------------------------------
# move evaluation (O(1)) and materialization (O(L))


@hot
def _seg(P: Problem, S: State, r: int, i: int, j: int, rev: int) -> float:
    fw = S[S_FW]
    if rev != 0 and P[P_IP][I_SYM] == 0:
        bw = S[S_BW]
        return float(bw[r, j] - bw[r, i])
    return float(fw[r, j] - fw[r, i])


@hot
def _repl(
    P: Problem, S: State, r: int, i: int, j: int, x0: int, x1: int, cx: float, empty: bool
) -> float:
    # cost of route r with rt[r, i..j] (j = i - 1: nothing) replaced by a piece x0..x1 of cost cx
    W = P[P_W]
    rt = S[S_RT]
    fw = S[S_FW]
    C = S[S_C]
    a = rt[r, i - 1]
    z = rt[r, j + 1]
    c = fw[r, i - 1] + (C[r] - fw[r, j + 1])
    if empty:
        c += W[a, z]
    else:
        c += W[a, x0] + cx + W[x1, z]
    return float(c)


@hot
def ev_reverse(P: Problem, S: State, r: int, i: int, j: int) -> float:
    """New cost of route ``r`` after reversing positions ``i..j`` (``1 <= i < j <= ln-2``)."""
    rt = S[S_RT]
    return _repl(P, S, r, i, j, rt[r, j], rt[r, i], _seg(P, S, r, i, j, 1), False)


@hot
def ev_intra(P: Problem, S: State, r: int, i: int, j: int, p: int, rev: int) -> float:
    """New cost of route ``r`` after moving positions ``i..j`` to just after position ``p``.

    ``p <= i - 2`` or ``j + 1 <= p <= ln - 2``; ``rev`` reverses the moved piece (transport).
    """
    W = P[P_W]
    rt = S[S_RT]
    fw = S[S_FW]
    C = S[S_C]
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
    P: Problem, S: State, a: int, i1: int, j1: int, b: int, i2: int, j2: int, rev1: int, rev2: int
) -> Any:
    """New costs ``(Ca, Cb)`` after exchanging ``a[i1..j1]`` with ``b[i2..j2]`` (``a != b``).

    A piece may be empty (``j = i - 1``: the other piece is inserted before position ``i``), so
    this is transplant (one piece empty), swap, and tail exchange (2-opt*) in one. ``rev1``
    reverses ``a``'s piece on its way into ``b``, ``rev2`` ``b``'s piece into ``a``.
    """
    rt = S[S_RT]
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
def mat_reverse(S: State, r: int, i: int, j: int, buf: Any) -> int:
    """Write route ``r`` with ``i..j`` reversed into ``buf``; return its length."""
    rt = S[S_RT]
    L = S[S_LN][r]
    for t in range(L):
        buf[t] = rt[r, t]
    for t in range(i, j + 1):
        buf[t] = rt[r, i + j - t]
    return int(L)


@hot
def mat_intra(S: State, r: int, i: int, j: int, p: int, rev: int, buf: Any) -> int:
    """Write route ``r`` with ``i..j`` moved after ``p`` (reversed if ``rev``) into ``buf``."""
    rt = S[S_RT]
    L = S[S_LN][r]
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
    S: State, r: int, i: int, j: int, src: int, si: int, sj: int, rev: int, buf: Any
) -> int:
    rt = S[S_RT]
    L = S[S_LN][r]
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
    S: State,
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
def _commit(P: Problem, S: State, r: int, buf: Any, L: int) -> None:
    rt = S[S_RT]
    for t in range(L):
        rt[r, t] = buf[t]
    S[S_LN][r] = L
    rebuild(P, S, r)


@hot
def _elig_ok(P: Problem, S: State, a: int, i: int, j: int, b: int) -> bool:
    # may robot b take the goals rt[a, i..j]?
    if P[P_IP][I_ALL_ELIG]:
        return True
    elig = P[P_ELIG]
    rt = S[S_RT]
    for t in range(i, j + 1):  # noqa: SIM110 (a compiled loop, no generator)
        if elig[b, rt[a, t]] == 0:
            return False
    return True


@hot
def prec_ok(P: Problem, buf: Any, L: int, posb: Any) -> bool:
    """Whether the single route ``buf[:L]`` respects every precedence (``posb``: scratch)."""
    pp = P[P_PP]
    pl = P[P_PL]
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
    qa[(qs[Q_HEAD] + qs[Q_COUNT]) % n] = u
    qs[Q_COUNT] += 1
    qin[u] = 1


@hot
def _push_around(P: Problem, S: State, r: int, t: int, qa: Any, qin: Any, qs: Any) -> None:
    # push the goals at positions t-1, t, t+1 of route r (if goals)
    n = P[P_IP][I_N]
    rt = S[S_RT]
    L = S[S_LN][r]
    for q in range(t - 1, t + 2):
        if 0 <= q < L:
            x = rt[r, q]
            if x < n:
                push(x, qa, qin, qs)


@hot
def _apply(
    P: Problem,
    S: State,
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
    typ = mv[M_TYP]
    a = mv[M_A]
    i1 = mv[M_I1]
    j1 = mv[M_J1]
    if typ == 0:
        L = mat_reverse(S, a, i1, j1, buf1)
        if check_prec and not prec_ok(P, buf1, L, posb):
            return False
        _commit(P, S, a, buf1, L)
        _push_around(P, S, a, i1, qa, qin, qs)
        _push_around(P, S, a, j1, qa, qin, qs)
    elif typ == 1:
        p = mv[M_X1]
        L = mat_intra(S, a, i1, j1, p, mv[M_X2], buf1)
        if check_prec and not prec_ok(P, buf1, L, posb):
            return False
        _commit(P, S, a, buf1, L)
        for t in (i1, j1, p):
            if t < S[S_LN][a]:
                _push_around(P, S, a, t, qa, qin, qs)
        # the moved piece now sits elsewhere: push its ends by node
        n = P[P_IP][I_N]
        for q in range(1, L - 1):
            x = S[S_RT][a, q]
            if x < n and (x == mv[M_NODE_I] or x == mv[M_NODE_J]):
                _push_around(P, S, a, q, qa, qin, qs)
    else:
        b = mv[M_B]
        i2 = mv[M_I2]
        j2 = mv[M_J2]
        La, Lb = mat_exchange(S, a, i1, j1, b, i2, j2, mv[M_X1], mv[M_X2], buf1, buf2)
        _commit(P, S, a, buf1, La)
        _commit(P, S, b, buf2, Lb)
        _push_around(P, S, a, i1, qa, qin, qs)
        _push_around(P, S, a, i1 + (j2 - i2), qa, qin, qs)
        _push_around(P, S, b, i2, qa, qin, qs)
        _push_around(P, S, b, i2 + (j1 - i1), qa, qin, qs)
    refresh(P, S)
    return True


@hot
def _prec_move_ok(P: Problem, S: State, typ: int, i: int, j: int, p: int, rev: int) -> bool:
    # single route: does reversing i..j (typ 0) or moving i..j after p (typ 1, reversed if rev)
    # keep every precedence? O(piece length x degree), no materialization.
    pp, pl, sp, sl = P[P_PP], P[P_PL], P[P_SP], P[P_SL]
    rt, pof = S[S_RT], S[S_POF]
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
    P: Problem,
    S: State,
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
    if best[0] > E and (
        P[P_IP][I_HAS_PREC] == 0 or typ == 2 or _prec_move_ok(P, S, typ, i1, j1, x7, x8)
    ):
        best[0] = E
        mv[M_TYP] = typ
        mv[M_A] = a
        mv[M_I1] = i1
        mv[M_J1] = j1
        mv[M_B] = b
        mv[M_I2] = i2
        mv[M_J2] = j2
        mv[M_X1] = x7
        mv[M_X2] = x8


@hot
def _price(
    P: Problem,
    S: State,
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
    ln = S[S_LN]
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
    cb[cnt, M_TYP] = typ
    cb[cnt, M_A] = a
    cb[cnt, M_I1] = i1
    cb[cnt, M_J1] = j1
    cb[cnt, M_B] = b
    cb[cnt, M_I2] = i2
    cb[cnt, M_J2] = j2
    return cnt + 1


@hot
def _try_node(P: Problem, S: State, u: int, best: Any, mv: Any, cb: Any) -> None:
    # scan the granular neighbourhood of goal u; best[0] holds the energy to beat. The
    # candidate moves are listed in cb first (typ 0 reverse a[i1..j1]; 1 move a[i1..j1] after
    # position i2; 2 exchange a[i1..j1] with b[i2..j2]; 3 the same, both pieces reversed) and
    # priced in one loop: one call site per move kind keeps the compiled code small.
    neigh = P[P_NEIGH]
    snear = P[P_SNEAR]
    enear = P[P_ENEAR]
    ip = P[P_IP]
    ln = S[S_LN]
    rof = S[S_ROF]
    pof = S[S_POF]
    m = ip[I_M]
    K = ip[I_K]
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
        _price(
            P,
            S,
            best,
            mv,
            cb[q, M_TYP],
            cb[q, M_A],
            cb[q, M_I1],
            cb[q, M_J1],
            cb[q, M_B],
            cb[q, M_I2],
            cb[q, M_J2],
        )


@hot
def _ls_core(
    P: Problem,
    S: State,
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
    ip = P[P_IP]
    tol_rel = P[P_FP][F_TOL]
    check_prec = ip[I_HAS_PREC] != 0
    moves = 0
    n = qa.shape[0]
    while qs[Q_COUNT] > 0 and moves < max_moves:
        u = qa[qs[Q_HEAD]]
        qs[Q_HEAD] = (qs[Q_HEAD] + 1) % n
        qs[Q_COUNT] -= 1
        qin[u] = 0
        E0 = energy(P, S)
        best[0] = E0 - tol_rel * (1.0 + abs(E0))
        mv[M_TYP] = -1
        _try_node(P, S, u, best, mv, cb)
        if mv[M_TYP] >= 0:
            rt = S[S_RT]
            mv[M_NODE_I] = rt[mv[M_A], mv[M_I1]]
            mv[M_NODE_J] = rt[mv[M_A], mv[M_J1]]
            if _apply(P, S, mv, buf1, buf2, posb, check_prec, qa, qin, qs):
                moves += 1
                push(u, qa, qin, qs)
    return moves


@jit
def local_search(
    P: Problem,
    S: State,
    qa: Any,
    qin: Any,
    qs: Any,
    buf1: Any,
    buf2: Any,
    posb: Any,
    max_moves: int,
) -> int:
    """Descend to a local optimum of the energy from the goals queued in ``qa``.

    ``qa`` (n,), ``qin`` (n,) uint8 and ``qs = [head, count]`` are the don't-look queue;
    ``buf1``, ``buf2`` (n + 2,) and ``posb`` (n,) are scratch. With ``full_check`` set
    (``ip[I_FULL_CHECK]``), an empty queue is refilled with every goal until a full pass
    finds nothing.
    Returns the number of moves applied.
    """
    ip = P[P_IP]
    n = ip[I_N]
    best = np.zeros(1)
    mv = np.zeros(M_LEN, np.int64)
    cb = np.zeros((4 + 30 * ip[I_K] + 14 * ip[I_M], M_J2 + 1), np.int64)
    total = _ls_core(P, S, qa, qin, qs, buf1, buf2, posb, max_moves, best, mv, cb)
    if ip[I_FULL_CHECK] != 0:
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
    P: Problem, S: State, rng: Any, rem: Any, cnt: int, blink: float, qa: Any, qin: Any, qs: Any
) -> None:
    """Insert the goals ``rem[:cnt]`` (not on any route) one by one at their cheapest place.

    "Cheapest" is by energy, so a long route is avoided under the makespan; ``blink`` skips
    each place with that probability (randomized insertion). Precedences are respected for a
    single robot. Inserted goals and their new neighbours are queued for local search.
    """
    W = P[P_W]
    elig = P[P_ELIG]
    pp = P[P_PP]
    pl = P[P_PL]
    sp = P[P_SP]
    sl = P[P_SL]
    ip = P[P_IP]
    rt = S[S_RT]
    ln = S[S_LN]
    rof = S[S_ROF]
    pof = S[S_POF]
    C = S[S_C]
    m = ip[I_M]
    has_prec = ip[I_HAS_PREC] != 0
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
    P: Problem, S: State, rng: Any, rem: Any, flags: Any, rflag: Any, buf: Any, qmax: int, lmax: int
) -> int:
    # remove strings of goals around a random seed goal (SISR-like); return how many
    neigh = P[P_NEIGH]
    ip = P[P_IP]
    rt = S[S_RT]
    ln = S[S_LN]
    rof = S[S_ROF]
    pof = S[S_POF]
    n = ip[I_N]
    m = ip[I_M]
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
    P: Problem, S: State, rng: Any, buf: Any, posb: Any, qa: Any, qin: Any, qs: Any, lmax: int
) -> bool:
    # segment exchange inside one route (the double bridge of a path: A B C D -> A C B D)
    n = P[P_IP][I_N]
    ln, rof, pof = S[S_LN], S[S_ROF], S[S_POF]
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
    if P[P_IP][I_HAS_PREC] != 0 and not prec_ok(P, buf, blen, posb):
        return False
    _commit(P, S, r, buf, blen)
    refresh(P, S)
    for t in (i, j, j + l2 - 1, i + l2):
        if t <= L:
            _push_around(P, S, r, t, qa, qin, qs)
    return True


@hot
def save_routes(S: State, rtc: Any, lnc: Any, all_routes: bool) -> None:
    """Copy the routes (all, or those changed since the last save) into ``rtc``, ``lnc``."""
    rt, ln, dirty = S[S_RT], S[S_LN], S[S_DIRTY]
    m = ln.shape[0]
    for r in range(m):
        if all_routes or dirty[r]:
            L = ln[r]
            for t in range(L):
                rtc[r, t] = rt[r, t]
            lnc[r] = L
        dirty[r] = 0


@hot
def load_routes(P: Problem, S: State, rtc: Any, lnc: Any, all_routes: bool) -> None:
    """Restore the routes saved in ``rtc``, ``lnc`` (all, or the changed ones) and rebuild."""
    rt, ln, dirty = S[S_RT], S[S_LN], S[S_DIRTY]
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
    P: Problem,
    S: State,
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
    perturbs (ruin-and-recreate with probability ``fp[F_P_RUIN]``, else a segment exchange), runs
    :func:`local_search` and accepts by Metropolis at a temperature falling geometrically from
    ``T_start`` (first iteration) towards ``T_end`` (reached after the last). Returns the
    number of improvements of the best.
    """
    ip = P[P_IP]
    fp = P[P_FP]
    n = ip[I_N]
    tol = fp[F_TOL]
    qa = np.zeros(n, np.int64)
    qin = np.zeros(n, np.uint8)
    qs = np.zeros(2, np.int64)
    buf1 = np.zeros(n + 2, np.int64)
    buf2 = np.zeros(n + 2, np.int64)
    posb = np.zeros(n, np.int64)
    rem = np.zeros(n, np.int64)
    flags = np.zeros(n, np.uint8)
    rflag = np.zeros(ip[I_M], np.uint8)
    lmax = ip[I_RUIN_LEN]
    qmax = int(fp[F_RUIN_FRAC] * n) + 1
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
        if rng_float(rng) < fp[F_P_RUIN] or not _kick(P, S, rng, buf1, posb, qa, qin, qs, lmax):
            cnt = _ruin(P, S, rng, rem, flags, rflag, buf1, qmax, lmax)
            recreate(P, S, rng, rem, cnt, fp[F_BLINK], qa, qin, qs)
        local_search(P, S, qa, qin, qs, buf1, buf2, posb, big_moves)
        E = energy(P, S)
        dE = E - vals[V_ENERGY]
        if dE < 0.0 or (T > 0.0 and rng_float(rng) < np.exp(-dE / T)):
            vals[V_ENERGY] = E
            save_routes(S, rtc, lnc, False)
            V = metric_value(P, S)
            if better(V, E, vals[V_BEST], vals[V_BEST_ENERGY], tol):
                vals[V_BEST] = V
                vals[V_BEST_ENERGY] = E
                vals[V_STALL] = 0.0
                save_routes(S, rtb, lnb, True)
                improved += 1
        else:
            load_routes(P, S, rtc, lnc, False)
        vals[V_STALL] += 1.0
        if vals[V_RESTART] > 0 and vals[V_STALL] > 0 and vals[V_STALL] % vals[V_RESTART] == 0:
            # stagnation: go back to the best
            load_routes(P, S, rtb, lnb, True)
            save_routes(S, rtc, lnc, True)
            vals[V_ENERGY] = energy(P, S)
    return improved


@jit
def anneal_run(
    P: Problem,
    S: State,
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
    neigh = P[P_NEIGH]
    ip = P[P_IP]
    fp = P[P_FP]
    rt = S[S_RT]
    ln = S[S_LN]
    rof = S[S_ROF]
    pof = S[S_POF]
    n = ip[I_N]
    m = ip[I_M]
    K = ip[I_K]
    tol = fp[F_TOL]
    check_prec = ip[I_HAS_PREC] != 0
    buf1 = np.zeros(n + 2, np.int64)
    buf2 = np.zeros(n + 2, np.int64)
    posb = np.zeros(n, np.int64)
    qa = np.zeros(n, np.int64)
    qin = np.zeros(n, np.uint8)
    qs = np.zeros(2, np.int64)
    mv = np.zeros(M_LEN, np.int64)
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
        mv[M_TYP] = -1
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
                    mv[M_TYP] = 0
                    mv[M_A] = a
                    mv[M_I1] = si
                    mv[M_J1] = sj
            else:
                # transport u's piece after v (or before v)
                si = i
                sj = i + ll - 1
                if sj > la:
                    sj = la
                p = k if typ == 2 else k - 1
                if not (p < 0 or p > la or (si - 1 <= p <= sj)):
                    Enew = energy_after(P, S, a, ev_intra(P, S, a, si, sj, p, rev), -1, 0.0)
                    mv[M_TYP] = 1
                    mv[M_A] = a
                    mv[M_I1] = si
                    mv[M_J1] = sj
                    mv[M_X1] = p
                    mv[M_X2] = rev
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
                mv[M_TYP] = 2
                mv[M_A] = a
                mv[M_I1] = si
                mv[M_J1] = sj
                mv[M_B] = b
                mv[M_I2] = i2
                mv[M_J2] = j2
                mv[M_X1] = rev
                mv[M_X2] = rev2
        if mv[M_TYP] < 0:
            continue
        dE = Enew - E0
        if dE < 0.0 or (T > 0.0 and rng_float(rng) < np.exp(-dE / T)):
            mv[M_NODE_I] = rt[mv[M_A], mv[M_I1]]
            mv[M_NODE_J] = rt[mv[M_A], mv[M_J1]]
            if not _apply(P, S, mv, buf1, buf2, posb, check_prec, qa, qin, qs):
                continue
            for t in range(qs[Q_COUNT]):
                qin[qa[(qs[Q_HEAD] + t) % n]] = 0
            qs[Q_HEAD] = 0
            qs[Q_COUNT] = 0
            E0 = energy(P, S)
            V = metric_value(P, S)
            if better(V, E0, vals[V_BEST], vals[V_BEST_ENERGY], tol):
                vals[V_BEST] = V
                vals[V_BEST_ENERGY] = E0
                save_routes(S, rtb, lnb, True)
                improved += 1
    vals[V_ENERGY] = E0
    return improved


# ---------------------------------------------------------------------------------------------
# the plain-Python twin


def python_twin(module: types.ModuleType) -> types.ModuleType:
    """A kernel module with every numba dispatcher replaced by its uncompiled original.

    Each compiled function's ``py_func`` (numba keeps the Python function it compiled) is
    rebound to the twin's own namespace, so the kernels it calls resolve to the twin's
    uncompiled functions too, never to the compiled ones: the same algorithms, run by the
    plain interpreter. Constants, numpy and plain-Python helpers are shared.
    """
    name = module.__name__ + "_python"
    twin = sys.modules.get(name)
    if twin is not None:
        return twin
    twin = types.ModuleType(name, module.__doc__)
    ns = twin.__dict__
    for key, value in vars(module).items():
        if key in ("__name__", "__doc__", "__spec__", "__loader__"):
            continue
        ns[key] = value
    for key, value in list(ns.items()):
        if isinstance(value, Dispatcher):
            f = value.py_func
            g = types.FunctionType(f.__code__, ns, f.__name__, f.__defaults__, f.__closure__)
            g.__doc__, g.__qualname__ = f.__doc__, f.__qualname__
            g.__kwdefaults__ = f.__kwdefaults__
            ns[key] = g
    sys.modules[name] = twin
    return twin


def python_kernels() -> types.ModuleType:
    """This module with every kernel uncompiled (:func:`python_twin`).

    The reference implementation: same algorithms, no compilation, so tests can run one test
    class against both and catch anything compilation changes.
    """
    return python_twin(sys.modules[__name__])
