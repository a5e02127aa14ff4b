"""Numba kernels of the whole-mission search (arrays and scalars only).

The search works on the *flat execution* of a coupled part of a mission (a ``->`` chain, an
``&`` with edges, a weighted ``&``; see :mod:`grammps.planner.whole`): ``V`` visits (every slot
of its components, the options of every choice included, of which only the *active* ones are
visited), ``B`` barrier nodes ("every visit of part A completes before any of part B"), and
per robot a route, a sequence of active visits. Its energy is the spec's timeline: a robot
drives its route leg by leg, a visit completes at ``max(arrival, release, completion of its
predecessors)``, a barrier when its last predecessor has; the cost is ``alpha * makespan +
beta * travel`` (waits count in the makespan, not in the travel) and the energy adds
``eb - beta`` of the travel as a tie-break for a pure min-max metric.

* :func:`evaluate` — the timeline in ``O(V + B + precedences)`` (Kahn's order); ``inf`` for an
  unreachable or unknown leg or a wait cycle.
* :func:`local_search` — granular first-improvement search over the routes: move a string of
  1..``lmax`` visits (either way round) next to a near visit or to the front of any route,
  swap two visits, reverse a piece of a route; visits change robot, part and position across
  component boundaries. A move is priced first by a lower bound computed from its leg changes
  in ``O(1)`` (``O(m)`` with the robots' driving times): every robot finishes no earlier than
  its entry clock plus its driving time, and the travel is exact; only a move whose bound
  beats the current energy is applied and timed by :func:`evaluate` (the exact delta for a
  ``sum`` metric, a filter for ``minmax``).
* :func:`insert` — cheapest insertion by energy, candidates near the visit's nearest visits
  and at both ends of each route, evaluated in order of their bound until the bound exceeds
  the best found; :func:`ruin` removes strings of visits around a random one; :func:`ils_run`
  iterates ruin, insertion and local search with Metropolis acceptance.

Problem tuple ``P`` (see :func:`grammps.planner.whole.WholeSearch`), each slot read by its name
(``P[P_G]`` ... ``P[P_FP]``, module-level integer constants numba compiles in as literals):

=======  =========  ======================================================================
slot     array      meaning
=======  =========  ======================================================================
P_G      ``G``      ``(K, K)`` goal-to-goal costs; NaN: not known (a move needing it is not
                    made); diagonal 0
P_SC     ``SC``     ``(m, K)`` cost from each robot's entry position to each goal (NaN: not
                    known)
P_VG     ``vg``     ``(V,)`` goal of each visit
P_EL     ``el``     ``(V, m)`` uint8, robot may make the visit
P_PP/PL  ``pp/pl``  predecessors of each node (``N = V + B`` nodes; CSR)
P_SP/SL  ``sp/sl``  successors of each node (CSR)
P_NEIGH  ``neigh``  ``(V, KN)`` nearest visits by goal cost (-1: none)
P_INV_S  ``inv_s``  ``(m,)`` 1 / speed
P_T0     ``t0``     ``(m,)`` entry clocks
P_IP     ``ip``     int64, ``I_*`` below
P_FP     ``fp``     float64, ``F_*`` below
=======  =========  ======================================================================

State tuple ``S`` (see :func:`make_state`): routes ``rt`` ``(m, V)`` and lengths ``ln``, each
visit's robot and position ``rof``, ``pof`` (-1: not on a route), ``act`` (uint8: the visit is
in the chosen options), ``dc`` each route's driving cost, ``comp`` the completion times of the
last evaluation, ``cur`` its ``C_*`` values, and scratch arrays.
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np

from grammps.planner._kernels import Q_COUNT, Q_HEAD, hot, jit, push, rng_float, rng_int

__all__ = [
    "C_COST",
    "C_ENERGY",
    "C_MAKESPAN",
    "C_TRAVEL",
    "FP_LEN",
    "F_ALPHA",
    "F_BETA",
    "F_EA",
    "F_EB",
    "F_RELEASE",
    "F_TOL",
    "IP_LEN",
    "I_B",
    "I_KN",
    "I_LMAX",
    "I_M",
    "I_V",
    "P_EL",
    "P_FP",
    "P_G",
    "P_INV_S",
    "P_IP",
    "P_LEN",
    "P_NEIGH",
    "P_PL",
    "P_PP",
    "P_SC",
    "P_SL",
    "P_SP",
    "P_T0",
    "P_VG",
    "V_BEST",
    "V_ENERGY",
    "V_LEN",
    "V_STALL",
    "evaluate",
    "ils_run",
    "insert",
    "load_routes",
    "local_search",
    "make_problem",
    "make_state",
    "remove",
    "route_cost",
    "ruin",
    "save_routes",
]

# problem tuple P (see grammps.planner.whole.WholeSearch); the table above
P_G: Final = 0
P_SC: Final = 1
P_VG: Final = 2
P_EL: Final = 3
P_PP: Final = 4
P_PL: Final = 5
P_SP: Final = 6
P_SL: Final = 7
P_NEIGH: Final = 8
P_INV_S: Final = 9
P_T0: Final = 10
P_IP: Final = 11
P_FP: Final = 12
P_LEN: Final = 13
# ip: integer parameters
I_V = 0  # visits
I_B = 1  # barrier nodes
I_M = 2  # robots
I_KN = 3  # neighbours per visit
I_LMAX = 4  # longest string a move carries
IP_LEN = 5
# fp: float parameters
F_EA = 0  # energy weight of the makespan
F_EB = 1  # energy weight of the travel
F_ALPHA = 2  # metric weight of the makespan
F_BETA = 3  # metric weight of the travel
F_RELEASE = 4  # no visit completes before this
F_TOL = 5  # relative tolerance of an improvement
FP_LEN = 6
# cur: the last evaluation
C_ENERGY = 0
C_COST = 1
C_MAKESPAN = 2
C_TRAVEL = 3

# a visit queue's state qs (int64[2]): Q_HEAD, Q_COUNT, as the TSP / MTSP kernels' (push)
# ils_run's search values vals (float64[V_LEN])
V_ENERGY: Final = 0  # current energy
V_BEST: Final = 1  # best energy
V_STALL: Final = 2  # iterations since the best improved
V_LEN: Final = 3
# state tuple indexes
_RT, _LN, _ROF, _POF, _ACT, _DC, _COMP, _CUR, _INDEG, _QUEUE, _BUF, _BAK, _BKI, _BKF = range(14)
_FLAGS, _RFLAG, _CLB, _CR, _CP = range(14, 19)


def make_problem(
    *,
    G: Any,
    SC: Any,
    vg: Any,
    el: Any,
    pp: Any,
    pl: Any,
    sp: Any,
    sl: Any,
    neigh: Any,
    inv_s: Any,
    t0: Any,
    ip: Any,
    fp: Any,
) -> tuple[Any, ...]:
    """The problem tuple ``P`` from its named parts (plain Python; slots ``P_*``)."""
    parts = {
        P_G: G,
        P_SC: SC,
        P_VG: vg,
        P_EL: el,
        P_PP: pp,
        P_PL: pl,
        P_SP: sp,
        P_SL: sl,
        P_NEIGH: neigh,
        P_INV_S: inv_s,
        P_T0: t0,
        P_IP: ip,
        P_FP: fp,
    }
    assert ip.shape == (IP_LEN,) and fp.shape == (FP_LEN,)
    return tuple(parts[k] for k in range(P_LEN))


def make_state(m: int, V: int, B: int, kn: int) -> tuple[Any, ...]:
    """Allocate a state for ``m`` robots, ``V`` visits and ``B`` barriers, all routes empty."""
    N = V + B
    cap = max(V, 1)
    c = 2 * kn + 2 * m + 2
    return (
        np.zeros((m, cap), np.int64),  # rt
        np.zeros(m, np.int64),  # ln
        np.full(V, -1, np.int64),  # rof
        np.full(V, -1, np.int64),  # pof
        np.zeros(V, np.uint8),  # act
        np.zeros(m),  # dc
        np.zeros(max(N, 1)),  # comp
        np.zeros(4),  # cur
        np.zeros(max(N, 1), np.int64),  # indeg
        np.zeros(max(N, 1), np.int64),  # queue
        np.zeros((2, cap), np.int64),  # buf
        np.zeros((2, cap), np.int64),  # bak
        np.zeros(4, np.int64),  # bki: routes a, b and their lengths
        np.zeros(2),  # bkf: their driving costs
        np.zeros(V, np.uint8),  # flags
        np.zeros(m, np.uint8),  # rflag
        np.zeros(c),  # candidate bounds
        np.zeros(c, np.int64),  # candidate routes
        np.zeros(c, np.int64),  # candidate positions
    )


# ---------------------------------------------------------------------------------------------
# legs, routes, the timeline


@hot
def _leg(P: Any, r: int, x: int, y: int) -> float:
    # cost of robot r's leg from visit x (-1: its entry position) to visit y
    vg = P[P_VG]
    gy = vg[y]
    if x < 0:
        return float(P[P_SC][r, gy])
    gx = vg[x]
    if gx == gy:
        return 0.0
    return float(P[P_G][gx, gy])


@hot
def route_cost(P: Any, r: int, seq: Any, L: int) -> float:
    """Driving cost of robot ``r`` along visits ``seq[:L]`` (NaN when a leg is not known)."""
    c = 0.0
    prev = -1
    for t in range(L):
        x = seq[t]
        c += _leg(P, r, prev, x)
        prev = x
    return c


@hot
def _commit(P: Any, S: Any, r: int, seq: Any, L: int) -> None:
    rt = S[_RT]
    rof = S[_ROF]
    pof = S[_POF]
    for t in range(L):
        x = seq[t]
        rt[r, t] = x
        rof[x] = r
        pof[x] = t
    S[_LN][r] = L
    S[_DC][r] = route_cost(P, r, rt[r], L)


@hot
def _backup(S: Any, a: int, b: int) -> None:
    rt, ln, bak, bki, bkf, dc = S[_RT], S[_LN], S[_BAK], S[_BKI], S[_BKF], S[_DC]
    bki[0] = a
    bki[1] = b
    bki[2] = ln[a]
    for t in range(ln[a]):
        bak[0, t] = rt[a, t]
    bkf[0] = dc[a]
    if b >= 0:
        bki[3] = ln[b]
        for t in range(ln[b]):
            bak[1, t] = rt[b, t]
        bkf[1] = dc[b]


@hot
def _restore(S: Any) -> None:
    rt, ln, rof, pof, bak, bki, bkf, dc = (
        S[_RT], S[_LN], S[_ROF], S[_POF], S[_BAK], S[_BKI], S[_BKF], S[_DC]
    )  # fmt: skip
    for k in range(2):
        r = bki[k]
        if r < 0:
            continue
        L = bki[2 + k]
        for t in range(L):
            x = bak[k, t]
            rt[r, t] = x
            rof[x] = r
            pof[x] = t
        ln[r] = L
        dc[r] = bkf[k]


@hot
def _present(S: Any, x: int, V: int) -> bool:
    return x >= V or (S[_ACT][x] != 0 and S[_ROF][x] >= 0)


@hot
def evaluate(P: Any, S: Any) -> float:
    """The timeline of the current routes: writes ``comp`` and ``cur``; returns the energy.

    Only active visits on a route take part (an active visit not on a route yet is left out,
    as are its precedences). ``inf`` when a leg is unreachable or not known, or when robots
    would wait on each other in a cycle.
    """
    pp = P[P_PP]
    pl = P[P_PL]
    sp = P[P_SP]
    sl = P[P_SL]
    inv_s = P[P_INV_S]
    t0 = P[P_T0]
    ip = P[P_IP]
    fp = P[P_FP]
    rt, ln, rof, pof = S[_RT], S[_LN], S[_ROF], S[_POF]
    comp, cur, indeg, queue = S[_COMP], S[_CUR], S[_INDEG], S[_QUEUE]
    V = ip[I_V]
    N = V + ip[I_B]
    m = ip[I_M]
    release = fp[F_RELEASE]
    count = 0
    for x in range(N):
        if not _present(S, x, V):
            indeg[x] = -1
            continue
        count += 1
        d = 0
        for q in range(pp[x], pp[x + 1]):
            if _present(S, pl[q], V):
                d += 1
        if x < V and pof[x] > 0:
            d += 1
        indeg[x] = d
    head = 0
    tail = 0
    for x in range(N):
        if indeg[x] == 0:
            queue[tail] = x
            tail += 1
    travel = 0.0
    while head < tail:
        x = queue[head]
        head += 1
        r = -1
        i = 0
        if x < V:
            r = rof[x]
            i = pof[x]
            prev = rt[r, i - 1] if i > 0 else -1
            c = _leg(P, r, prev, x)
            if not c < np.inf:
                cur[C_ENERGY] = np.inf
                cur[C_COST] = np.inf
                return np.inf
            lt = c * inv_s[r]
            travel += lt
            t = (comp[prev] if i > 0 else t0[r]) + lt
            if t < release:
                t = release
        else:
            t = release
        for q in range(pp[x], pp[x + 1]):
            y = pl[q]
            if _present(S, y, V) and comp[y] > t:
                t = comp[y]
        comp[x] = t
        for q in range(sp[x], sp[x + 1]):
            y = sl[q]
            if indeg[y] > 0:
                indeg[y] -= 1
                if indeg[y] == 0:
                    queue[tail] = y
                    tail += 1
        if r >= 0 and i + 1 < ln[r]:
            y = rt[r, i + 1]
            indeg[y] -= 1
            if indeg[y] == 0:
                queue[tail] = y
                tail += 1
    if head < count:  # a wait cycle
        cur[C_ENERGY] = np.inf
        cur[C_COST] = np.inf
        return np.inf
    M = 0.0
    for r in range(m):
        f = comp[rt[r, ln[r] - 1]] if ln[r] > 0 else t0[r]
        if r == 0 or f > M:
            M = f
    E = fp[F_EA] * M + fp[F_EB] * travel
    cur[C_ENERGY] = E
    cur[C_COST] = fp[F_ALPHA] * M + fp[F_BETA] * travel
    cur[C_MAKESPAN] = M
    cur[C_TRAVEL] = travel
    return float(E)


@hot
def _bound(P: Any, S: Any, a: int, ca: float, b: int, cb: float) -> float:
    # energy bound when routes a (and b >= 0) drive ca (cb): each robot finishes no earlier
    # than its entry clock plus its driving time; the travel is exact
    inv_s, t0, ip, fp = P[P_INV_S], P[P_T0], P[P_IP], P[P_FP]
    dc = S[_DC]
    M = fp[F_RELEASE]
    tr = 0.0
    for r in range(ip[I_M]):
        c = dc[r]
        if r == a:
            c = ca
        elif r == b:
            c = cb
        tt = c * inv_s[r]
        tr += tt
        f = t0[r] + tt
        if f > M:
            M = f
    return float(fp[F_EA] * M + fp[F_EB] * tr)


@hot
def _attempt(P: Any, S: Any, a: int, La: int, b: int, Lb: int, thr: float) -> bool:
    # apply buf rows to routes a (and b), keep them when the energy falls below thr
    cur = S[_CUR]
    e0, c0, m0, t0_ = cur[0], cur[1], cur[2], cur[3]
    buf = S[_BUF]
    _backup(S, a, b)
    _commit(P, S, a, buf[0], La)
    if b >= 0:
        _commit(P, S, b, buf[1], Lb)
    E = evaluate(P, S)
    if thr > E:
        return True
    _restore(S)
    cur[0] = e0
    cur[1] = c0
    cur[2] = m0
    cur[3] = t0_
    return False


# ---------------------------------------------------------------------------------------------
# moves (materialized into S[_BUF] rows; priced by a bound first)


@hot
def _mat_remove(S: Any, a: int, i: int, L: int, out: Any) -> int:
    rt = S[_RT]
    at = 0
    for t in range(S[_LN][a]):
        if i <= t < i + L:
            continue
        out[at] = rt[a, t]
        at += 1
    return at


@hot
def _mat_insert(S: Any, b: int, p: int, a: int, i: int, L: int, rev: int, out: Any) -> int:
    # route b with rt[a, i..i+L-1] (reversed if rev) inserted before position p
    rt = S[_RT]
    at = 0
    Lb = S[_LN][b]
    for t in range(Lb + 1):
        if t == p:
            for q in range(L):
                out[at] = rt[a, i + L - 1 - q] if rev else rt[a, i + q]
                at += 1
        if t < Lb:
            out[at] = rt[b, t]
            at += 1
    return at


@hot
def _mat_move(S: Any, a: int, i: int, L: int, p: int, rev: int, out: Any) -> int:
    # route a with rt[a, i..i+L-1] moved before (original) position p, outside the piece
    rt = S[_RT]
    La = S[_LN][a]
    at = 0
    for t in range(La + 1):
        if t == p:
            for q in range(L):
                out[at] = rt[a, i + L - 1 - q] if rev else rt[a, i + q]
                at += 1
        if t < La and not (i <= t < i + L):
            out[at] = rt[a, t]
            at += 1
    return at


@hot
def _inner(P: Any, S: Any, a: int, i: int, L: int, rev: int) -> float:
    rt = S[_RT]
    c = 0.0
    for t in range(i, i + L - 1):
        if rev:
            c += _leg(P, a, rt[a, t + 1], rt[a, t])
        else:
            c += _leg(P, a, rt[a, t], rt[a, t + 1])
    return c


@hot
def _relocate(P: Any, S: Any, a: int, i: int, L: int, rev: int, b: int, p: int, thr: float) -> bool:
    """Move rt[a, i..i+L-1] (reversed if rev) before position p of route b."""
    rt, ln, dc, buf = S[_RT], S[_LN], S[_DC], S[_BUF]
    if a != b:
        s0 = rt[a, i]
        sl = rt[a, i + L - 1]
        pa = rt[a, i - 1] if i > 0 else -1
        ca = dc[a] - _leg(P, a, pa, s0) - _inner(P, S, a, i, L, 0)
        if i + L < ln[a]:
            na = rt[a, i + L]
            ca += _leg(P, a, pa, na) - _leg(P, a, sl, na)
        pb = rt[b, p - 1] if p > 0 else -1
        first = sl if rev else s0
        last = s0 if rev else sl
        cb = dc[b] + _leg(P, b, pb, first) + _inner(P, S, a, i, L, rev)
        if p < ln[b]:
            nb = rt[b, p]
            cb += _leg(P, b, last, nb) - _leg(P, b, pb, nb)
        if not _bound(P, S, a, ca, b, cb) < thr:
            return False
        La = _mat_remove(S, a, i, L, buf[0])
        Lb = _mat_insert(S, b, p, a, i, L, rev, buf[1])
        return _attempt(P, S, a, La, b, Lb, thr)
    La = _mat_move(S, a, i, L, p, rev, buf[0])
    ca = route_cost(P, a, buf[0], La)
    if not _bound(P, S, a, ca, -1, 0.0) < thr:
        return False
    return _attempt(P, S, a, La, -1, 0, thr)


@hot
def _swap(P: Any, S: Any, a: int, i: int, b: int, j: int, thr: float) -> bool:
    rt, ln, dc, buf = S[_RT], S[_LN], S[_DC], S[_BUF]
    u = rt[a, i]
    v = rt[b, j]
    if a != b:
        pa = rt[a, i - 1] if i > 0 else -1
        ca = dc[a] - _leg(P, a, pa, u) + _leg(P, a, pa, v)
        if i + 1 < ln[a]:
            na = rt[a, i + 1]
            ca += _leg(P, a, v, na) - _leg(P, a, u, na)
        pb = rt[b, j - 1] if j > 0 else -1
        cb = dc[b] - _leg(P, b, pb, v) + _leg(P, b, pb, u)
        if j + 1 < ln[b]:
            nb = rt[b, j + 1]
            cb += _leg(P, b, u, nb) - _leg(P, b, v, nb)
        if not _bound(P, S, a, ca, b, cb) < thr:
            return False
        for t in range(ln[a]):
            buf[0, t] = rt[a, t]
        buf[0, i] = v
        for t in range(ln[b]):
            buf[1, t] = rt[b, t]
        buf[1, j] = u
        return _attempt(P, S, a, ln[a], b, ln[b], thr)
    for t in range(ln[a]):
        buf[0, t] = rt[a, t]
    buf[0, i] = v
    buf[0, j] = u
    ca = route_cost(P, a, buf[0], ln[a])
    if not _bound(P, S, a, ca, -1, 0.0) < thr:
        return False
    return _attempt(P, S, a, ln[a], -1, 0, thr)


@hot
def _reverse(P: Any, S: Any, a: int, lo: int, hi: int, thr: float) -> bool:
    rt, ln, buf = S[_RT], S[_LN], S[_BUF]
    for t in range(ln[a]):
        buf[0, t] = rt[a, t]
    for t in range(lo, hi + 1):
        buf[0, t] = rt[a, lo + hi - t]
    ca = route_cost(P, a, buf[0], ln[a])
    if not _bound(P, S, a, ca, -1, 0.0) < thr:
        return False
    return _attempt(P, S, a, ln[a], -1, 0, thr)


@hot
def _threshold(P: Any, S: Any) -> float:
    E0 = S[_CUR][C_ENERGY]
    return float(E0 - P[P_FP][F_TOL] * (1.0 + abs(E0)))


@hot
def _improve(P: Any, S: Any, u: int) -> int:
    # the first improving move of visit u; returns the other visit involved (u itself for a
    # move to the front of a route), -1 when none improves
    el, neigh, ip = P[P_EL], P[P_NEIGH], P[P_IP]
    rt, ln, rof, pof, act = S[_RT], S[_LN], S[_ROF], S[_POF], S[_ACT]
    m = ip[I_M]
    lmax = ip[I_LMAX]
    a = rof[u]
    i = pof[u]
    La = ln[a]
    thr = _threshold(P, S)
    for k in range(neigh.shape[1]):
        v = neigh[u, k]
        if v < 0:
            break
        if act[v] == 0 or rof[v] < 0 or v == u:
            continue
        b = rof[v]
        j = pof[v]
        for L in range(1, lmax + 1):
            if i + L > La:
                break
            if a == b and i <= j < i + L:
                break
            if el[rt[a, i + L - 1], b] == 0:
                break
            for rev in range(2 if L > 1 else 1):
                for side in range(2):
                    p = j + 1 if side == 0 else j
                    if a == b and i <= p <= i + L:
                        continue
                    if _relocate(P, S, a, i, L, rev, b, p, thr):
                        return int(v)
        if el[u, b] != 0 and el[v, a] != 0 and _swap(P, S, a, i, b, j, thr):
            return int(v)
        if a == b:
            lo, hi = (i + 1, j) if i < j else (j + 1, i)
            if hi > lo and _reverse(P, S, a, lo, hi, thr):
                return int(v)
    for b in range(m):
        if el[u, b] == 0 or (a == b and i == 0):
            continue
        if _relocate(P, S, a, i, 1, 0, b, 0, thr):
            return u
    return -1


@hot
def _push_near(S: Any, x: int, qa: Any, qin: Any, qs: Any) -> None:
    # x and its route neighbours
    r = S[_ROF][x]
    if r < 0:
        return
    t = S[_POF][x]
    for q in range(t - 1, t + 2):
        if 0 <= q < S[_LN][r]:
            push(S[_RT][r, q], qa, qin, qs)


@hot
def local_search(P: Any, S: Any, qa: Any, qin: Any, qs: Any, max_moves: int, sweep: bool) -> int:
    """First-improvement local search from the queued visits; returns the moves made.

    ``S[cur]`` must hold the current evaluation. With ``sweep``, every routed visit is queued
    again whenever the queue empties after a move (and once at the start when nothing is
    queued), so the result is a local optimum of the whole neighbourhood unless ``max_moves``
    stopped it; without, the search ends when the queue is empty.
    """
    V = P[P_IP][I_V]
    act, rof, rt, ln = S[_ACT], S[_ROF], S[_RT], S[_LN]
    moves = 0
    swept_at = -1
    while True:
        while qs[Q_COUNT] > 0 and moves < max_moves:
            u = qa[qs[Q_HEAD]]
            qs[Q_HEAD] = (qs[Q_HEAD] + 1) % qa.shape[0]
            qs[Q_COUNT] -= 1
            qin[u] = 0
            if act[u] == 0 or rof[u] < 0:
                continue
            a = rof[u]
            i = S[_POF][u]
            before = rt[a, i - 1] if i > 0 else -1
            after = rt[a, i + 1] if i + 1 < ln[a] else -1
            v = _improve(P, S, u)
            if v < 0:
                continue
            moves += 1
            _push_near(S, u, qa, qin, qs)
            _push_near(S, v, qa, qin, qs)
            if before >= 0:
                _push_near(S, before, qa, qin, qs)
            if after >= 0:
                _push_near(S, after, qa, qin, qs)
        if moves >= max_moves or moves == swept_at or not sweep:
            return moves
        swept_at = moves
        for u in range(V):
            if act[u] != 0 and rof[u] >= 0:
                push(u, qa, qin, qs)


# ---------------------------------------------------------------------------------------------
# removal, insertion, ruin and recreate


@hot
def remove(P: Any, S: Any, rem: Any, cnt: int) -> None:
    """Take the visits ``rem[:cnt]`` off their routes (``evaluate`` afterwards)."""
    rt, ln, rof, pof, flags, rflag, buf = (
        S[_RT], S[_LN], S[_ROF], S[_POF], S[_FLAGS], S[_RFLAG], S[_BUF]
    )  # fmt: skip
    for t in range(cnt):
        x = rem[t]
        if rof[x] >= 0:
            flags[x] = 1
            rflag[rof[x]] = 1
    for r in range(P[P_IP][I_M]):
        if rflag[r] == 0:
            continue
        at = 0
        for t in range(ln[r]):
            x = rt[r, t]
            if flags[x] == 0:
                buf[0, at] = x
                at += 1
        _commit(P, S, r, buf[0], at)
        rflag[r] = 0
    for t in range(cnt):
        x = rem[t]
        flags[x] = 0
        rof[x] = -1
        pof[x] = -1


@hot
def _place(P: Any, S: Any, x: int, b: int, p: int) -> None:
    buf = S[_BUF]
    rt = S[_RT]
    Lb = S[_LN][b]
    at = 0
    for t in range(Lb + 1):
        if t == p:
            buf[0, at] = x
            at += 1
        if t < Lb:
            buf[0, at] = rt[b, t]
            at += 1
    _commit(P, S, b, buf[0], at)


@hot
def _try_place(P: Any, S: Any, x: int, b: int, p: int) -> float:
    # energy with x inserted before position p of route b (the state is left unchanged)
    _backup(S, b, -1)
    _place(P, S, x, b, p)
    E = evaluate(P, S)
    _restore(S)
    S[_ROF][x] = -1
    S[_POF][x] = -1
    return E


@hot
def _insert_bound(P: Any, S: Any, x: int, b: int, p: int) -> float:
    rt, ln, dc = S[_RT], S[_LN], S[_DC]
    pb = rt[b, p - 1] if p > 0 else -1
    cb = dc[b] + _leg(P, b, pb, x)
    if p < ln[b]:
        nb = rt[b, p]
        cb += _leg(P, b, x, nb) - _leg(P, b, pb, nb)
    lb = _bound(P, S, b, cb, -1, 0.0)
    return lb if lb == lb else np.inf


@hot
def insert(
    P: Any, S: Any, rng: Any, rem: Any, cnt: int, blink: float, qa: Any, qin: Any, qs: Any
) -> bool:
    """Insert the active visits ``rem[:cnt]`` (in random order) where the energy is least.

    Candidates: next to each of the visit's nearest routed visits and at both ends of every
    route that may take it, timed in order of their bound until the bound passes the best
    energy found (``blink``: each skipped with that probability); when none is feasible, every
    place of every route that may take it. Inserted visits and their neighbours are queued.
    Returns False when some visit found no feasible place (it is then placed anyway).
    """
    el, neigh, ip = P[P_EL], P[P_NEIGH], P[P_IP]
    rof, pof, ln, act = S[_ROF], S[_POF], S[_LN], S[_ACT]
    clb, cr, cp = S[_CLB], S[_CR], S[_CP]
    m = ip[I_M]
    ok = True
    for t in range(cnt - 1, 0, -1):
        q = rng_int(rng, t + 1)
        y = rem[t]
        rem[t] = rem[q]
        rem[q] = y
    for t in range(cnt):
        x = rem[t]
        if act[x] == 0 or rof[x] >= 0:
            continue
        nc = 0
        for k in range(neigh.shape[1]):
            v = neigh[x, k]
            if v < 0:
                break
            if act[v] == 0 or rof[v] < 0 or el[x, rof[v]] == 0:
                continue
            for d in range(2):
                cr[nc] = rof[v]
                cp[nc] = pof[v] + d
                nc += 1
        for b in range(m):
            if el[x, b] == 0:
                continue
            cr[nc] = b
            cp[nc] = 0
            nc += 1
            if ln[b] > 0:
                cr[nc] = b
                cp[nc] = ln[b]
                nc += 1
        for k in range(nc):
            clb[k] = _insert_bound(P, S, x, cr[k], cp[k])
        bestE = np.inf
        bb = -1
        bp = -1
        for _ in range(nc):
            k = -1
            for q in range(nc):  # the best bound left (selection: most are never looked at)
                if clb[q] < np.inf and (k < 0 or clb[q] < clb[k]):
                    k = q
            if k < 0 or not clb[k] < bestE:
                break
            clb[k] = np.inf
            if blink > 0.0 and rng_float(rng) < blink:
                continue
            E = _try_place(P, S, x, cr[k], cp[k])
            if bestE > E:
                bestE = E
                bb = cr[k]
                bp = cp[k]
        if bb < 0:
            for b in range(m):
                if el[x, b] == 0:
                    continue
                for p in range(ln[b] + 1):
                    E = _try_place(P, S, x, b, p)
                    if bestE > E:
                        bestE = E
                        bb = b
                        bp = p
        if bb < 0:
            ok = False
            for b in range(m):
                if el[x, b] != 0:
                    bb = b
                    bp = ln[b]
                    break
        _place(P, S, x, bb, bp)
        _push_near(S, x, qa, qin, qs)
    evaluate(P, S)
    return ok


@hot
def ruin(P: Any, S: Any, rng: Any, rem: Any, qmax: int) -> int:
    """Take strings of visits around a random routed visit off the routes; return how many.

    At most ``1 + rng_int(qmax)`` visits, in strings of at most ``lmax`` around the visit and
    its nearest routed visits. ``evaluate`` afterwards.
    """
    neigh, ip = P[P_NEIGH], P[P_IP]
    rt, ln, rof, pof, act, flags = S[_RT], S[_LN], S[_ROF], S[_POF], S[_ACT], S[_FLAGS]
    V = ip[I_V]
    lmax = ip[I_LMAX]
    routed = 0
    for x in range(V):
        if act[x] != 0 and rof[x] >= 0:
            routed += 1
    if routed == 0:
        return 0
    pick = rng_int(rng, routed)
    c = -1
    for x in range(V):
        if act[x] != 0 and rof[x] >= 0:
            if pick == 0:
                c = x
                break
            pick -= 1
    q = 1 + rng_int(rng, qmax)
    cnt = 0
    for k in range(-1, neigh.shape[1]):
        if cnt >= q:
            break
        v = c if k < 0 else neigh[c, k]
        if v < 0:
            break
        if act[v] == 0 or rof[v] < 0 or flags[v]:
            continue
        r = rof[v]
        L = ln[r]
        ll = lmax
        if ll > L:
            ll = L
        if q - cnt < ll:
            ll = q - cnt
        ll = 1 + rng_int(rng, ll)
        at = pof[v]
        lo = at - ll + 1
        if lo < 0:
            lo = 0
        hi = at
        if L - ll < hi:
            hi = L - ll
        s = lo + rng_int(rng, hi - lo + 1)
        for t in range(s, s + ll):
            y = rt[r, t]
            if flags[y] == 0:
                flags[y] = 1
                rem[cnt] = y
                cnt += 1
    for t in range(cnt):
        flags[rem[t]] = 0
    remove(P, S, rem, cnt)
    return cnt


@hot
def save_routes(S: Any, rt2: Any, ln2: Any) -> None:
    """Copy the routes into ``rt2``, ``ln2``."""
    rt, ln = S[_RT], S[_LN]
    for r in range(ln.shape[0]):
        for t in range(ln[r]):
            rt2[r, t] = rt[r, t]
        ln2[r] = ln[r]


@hot
def load_routes(P: Any, S: Any, rt2: Any, ln2: Any) -> float:
    """Set the routes from ``rt2``, ``ln2`` (the active set unchanged); returns the energy."""
    rof, pof = S[_ROF], S[_POF]
    for x in range(rof.shape[0]):
        rof[x] = -1
        pof[x] = -1
    for r in range(ln2.shape[0]):
        _commit(P, S, r, rt2[r], ln2[r])
    return evaluate(P, S)


@jit
def ils_run(
    P: Any,
    S: Any,
    rng: Any,
    n_iter: int,
    T_start: float,
    T_end: float,
    qmax: int,
    blink: float,
    max_moves: int,
    rtc: Any,
    lnc: Any,
    rtb: Any,
    lnb: Any,
    vals: Any,
) -> int:
    """Ruin, insertion and local search with Metropolis acceptance, ``n_iter`` times.

    ``S`` is the current solution, also saved in ``(rtc, lnc)``; ``(rtb, lnb)`` the best;
    ``vals`` = [current energy, best energy, iterations since the best improved] is read and
    updated. The temperature falls geometrically from ``T_start`` to ``T_end``. Returns the
    number of improvements of the best.
    """
    V = P[P_IP][I_V]
    tol = P[P_FP][F_TOL]
    qa = np.zeros(max(V, 1), np.int64)
    qin = np.zeros(max(V, 1), np.uint8)
    qs = np.zeros(2, np.int64)
    rem = np.zeros(max(V, 1), np.int64)
    improved = 0
    for it in range(n_iter):
        if T_start > 0.0 and T_end > 0.0:
            T = T_start * (T_end / T_start) ** (it / n_iter)
        else:
            T = T_start
        cnt = ruin(P, S, rng, rem, qmax)
        insert(P, S, rng, rem, cnt, blink, qa, qin, qs)
        local_search(P, S, qa, qin, qs, max_moves, False)
        E = S[_CUR][C_ENERGY]
        dE = E - vals[V_ENERGY]
        if np.inf > E and (dE < 0.0 or (T > 0.0 and rng_float(rng) < np.exp(-dE / T))):
            vals[V_ENERGY] = E
            save_routes(S, rtc, lnc)
            if vals[V_BEST] - tol * (1.0 + abs(vals[V_BEST])) > E:
                vals[V_BEST] = E
                vals[V_STALL] = 0.0
                save_routes(S, rtb, lnb)
                improved += 1
        else:
            load_routes(P, S, rtc, lnc)
        vals[V_STALL] += 1.0
        while qs[Q_COUNT] > 0:  # leave the queue empty
            qin[qa[qs[Q_HEAD]]] = 0
            qs[Q_HEAD] = (qs[Q_HEAD] + 1) % qa.shape[0]
            qs[Q_COUNT] -= 1
    return improved
