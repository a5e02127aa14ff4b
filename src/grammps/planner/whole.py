"""The whole-mission search: local search over the flat execution of a coupled part.

A *coupled* part of a mission (a ``->`` chain, an ``&`` with edges, a weighted ``&``) is first
planned piece by piece (each component conditioned on what precedes and follows it, see
:mod:`grammps.planner.planner`); this module then improves the plan as one flat execution
(:class:`WholeModel`): every visit of the part, the options of every choice included, robots
with their entry positions and clocks, and the part's precedences (component orders, edges, and
one *barrier* node per ``->`` step). :class:`WholeSearch` holds a state of that execution —
which visits are active (the chosen options) and each robot's route — and improves it with the
kernels of :mod:`grammps.planner._whole_kernels`: a granular local search whose moves take a
visit (or a string of up to three) from one robot, part or position to another across
component boundaries, swap two visits or reverse a piece of a route; insertion; ruin and
recreate; and the switch of a choice (some visits off, others on). The energy is the spec's
timeline (:func:`grammps.planner._whole_kernels.evaluate`): the planner's own evaluation gives
the same cost, and it is the planner that decides what to return.

Costs the planner never fetched are NaN in :attr:`WholeModel.goal_cost` /
:attr:`WholeModel.start_cost`: a move that would drive such a leg is not made.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from grammps.mission.metric import Metric
from grammps.planner import _whole_kernels as K
from grammps.planner.mtsp import ILS_SUM_WEIGHT, _seed_state, temperature
from grammps.planner.mtsp import warmup as mtsp_warmup

__all__ = ["WholeModel", "WholeParams", "WholeSearch"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class WholeParams:
    """Parameters of the whole-mission search.

    Parameters
    ----------
    neighbours
        Nearest visits (by goal cost) a visit's moves are tried next to.
    string
        Longest string of consecutive visits one move carries.
    sum_weight
        Weight of the travel in the energy for a pure min-max metric (the tie-break between
        plans of equal makespan), as in the MTSP search.
    ruin
        Most visits one ruin takes off (at least 2; fewer when the part is small).
    blink
        Probability of skipping a place when inserting (diversification of the recreate step).
    t_start, t_end
        Temperatures of the ruin-and-recreate acceptance, in units of the average leg's energy.
    """

    neighbours: int = 10
    string: int = 3
    sum_weight: float = ILS_SUM_WEIGHT
    ruin: int = 8
    blink: float = 0.02
    t_start: float = 0.1
    t_end: float = 0.005

    def __post_init__(self) -> None:
        if not (isinstance(self.neighbours, int) and self.neighbours >= 1):
            raise ValueError("WholeParams.neighbours must be a positive integer")
        if not (isinstance(self.string, int) and self.string >= 1):
            raise ValueError("WholeParams.string must be a positive integer")
        if not (math.isfinite(self.sum_weight) and self.sum_weight >= 0):
            raise ValueError("WholeParams.sum_weight must be finite and >= 0")
        if not (isinstance(self.ruin, int) and self.ruin >= 2):
            raise ValueError("WholeParams.ruin must be an integer >= 2")
        if not 0 <= self.blink < 1:
            raise ValueError("WholeParams.blink must lie in [0, 1)")
        if not (0 <= self.t_end <= self.t_start < math.inf):
            raise ValueError("WholeParams temperatures need 0 <= t_end <= t_start < inf")


@dataclass(frozen=True)
class WholeModel:
    """The flat execution of a coupled part of a mission, as arrays.

    Parameters
    ----------
    goal_cost
        ``(K, K)`` goal-to-goal costs (NaN: not known; a move needing it is not made).
    start_cost
        ``(m, K)`` cost from each robot's entry position to each goal (NaN: not known).
    visit_goal
        ``(V,)`` the goal of each visit.
    eligible
        ``(V, m)`` which robots may make each visit.
    preds
        For each of the ``V + B`` nodes (visits, then barriers) the nodes that complete before
        it. A barrier completes when its last (active) predecessor has.
    speed, entry_clock
        ``(m,)`` robot speeds and clocks at entry.
    release
        No visit completes before this time.
    """

    goal_cost: FloatArray
    start_cost: FloatArray
    visit_goal: npt.NDArray[np.int64]
    eligible: npt.NDArray[np.bool_]
    preds: Sequence[Sequence[int]]
    speed: FloatArray
    entry_clock: FloatArray
    release: float = 0.0
    n_barriers: int = field(init=False)

    def __post_init__(self) -> None:
        V = len(self.visit_goal)
        object.__setattr__(self, "n_barriers", len(self.preds) - V)
        if self.n_barriers < 0:
            raise ValueError("preds needs one entry per visit and per barrier")
        m = len(self.speed)
        if self.eligible.shape != (V, m) or self.start_cost.shape[0] != m:
            raise ValueError("eligible must be (visits, robots), start_cost (robots, goals)")

    @property
    def n_visits(self) -> int:
        """Number of visits ``V``."""
        return len(self.visit_goal)

    @property
    def n_robots(self) -> int:
        """Number of robots ``m``."""
        return len(self.speed)


def _csr(lists: Sequence[Sequence[int]]) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    ptr = np.zeros(len(lists) + 1, np.int64)
    for k, xs in enumerate(lists):
        ptr[k + 1] = ptr[k] + len(xs)
    flat = np.array([x for xs in lists for x in xs] or [0], np.int64)
    return ptr, flat


def _neighbours(model: WholeModel, k: int) -> npt.NDArray[np.int64]:
    """Each visit's ``k`` nearest visits by goal cost (either way; unknown costs last)."""
    V = model.n_visits
    k = min(k, V - 1)
    if k <= 0:
        return np.full((V, 1), -1, np.int64)
    G = np.where(np.isnan(model.goal_cost), np.inf, model.goal_cost)
    G = np.minimum(G, G.T)
    vg = model.visit_goal
    d = G[np.ix_(vg, vg)]
    np.fill_diagonal(d, np.inf)
    # the k nearest, ties by index, in O(V^2): those below each row's k-th value, then the
    # first of those equal to it; then the k sorted by (cost, index)
    kth = np.partition(d, k - 1, axis=1)[:, k - 1 : k]
    below = d < kth
    tie = d == kth
    need = k - below.sum(axis=1, keepdims=True)
    take = below | (tie & (np.cumsum(tie, axis=1) <= need))
    sel = np.nonzero(take)[1].reshape(V, k)
    order = np.lexsort((sel, np.take_along_axis(d, sel, axis=1)), axis=-1)
    near = np.take_along_axis(sel, order, axis=1).astype(np.int64)
    near[np.take_along_axis(d, near, axis=1) == np.inf] = -1
    # unknown (or unreachable) neighbours are left out; the known ones come first
    return np.ascontiguousarray(near)


class WholeSearch:
    """A state of the flat execution (active visits, routes) and the searches that improve it.

    Parameters
    ----------
    model
        The flat execution.
    metric
        The mission's metric (the energy adds ``params.sum_weight`` of the travel for min-max).
    params
        Search parameters.
    seed
        Seed of the randomized steps (ruin, insertion order, acceptance).
    """

    def __init__(
        self,
        model: WholeModel,
        metric: Metric,
        params: WholeParams | None = None,
        *,
        seed: int = 0,
    ) -> None:
        self.model = model
        self.metric = metric
        self.params = params or WholeParams()
        prm = self.params
        V, m, B = model.n_visits, model.n_robots, model.n_barriers
        a, b = metric.alpha, metric.beta
        ea, eb = (a, b) if b > 0 else (a, a * prm.sum_weight)
        succ: list[list[int]] = [[] for _ in range(V + B)]
        for x, ps in enumerate(model.preds):
            for y in ps:
                succ[y].append(x)
        pp, pl = _csr(model.preds)
        sp, sl = _csr(succ)
        neigh = _neighbours(model, prm.neighbours)
        ip = np.zeros(K.IP_LEN, np.int64)
        ip[K.I_V], ip[K.I_B], ip[K.I_M] = V, B, m
        ip[K.I_KN], ip[K.I_LMAX] = neigh.shape[1], prm.string
        fp = np.zeros(K.FP_LEN)
        fp[K.F_EA], fp[K.F_EB], fp[K.F_ALPHA], fp[K.F_BETA] = ea, eb, a, b
        fp[K.F_RELEASE], fp[K.F_TOL] = model.release, 1e-12
        self._P = K.make_problem(
            G=np.ascontiguousarray(model.goal_cost, dtype=np.float64),
            SC=np.ascontiguousarray(model.start_cost, dtype=np.float64),
            vg=np.ascontiguousarray(model.visit_goal, dtype=np.int64),
            el=np.ascontiguousarray(model.eligible, dtype=np.uint8),
            pp=pp,
            pl=pl,
            sp=sp,
            sl=sl,
            neigh=neigh,
            inv_s=1.0 / np.asarray(model.speed, dtype=np.float64),
            t0=np.asarray(model.entry_clock, dtype=np.float64),
            ip=ip,
            fp=fp,
        )
        self._S = K.make_state(m, V, B, neigh.shape[1])
        self._rng = _seed_state(seed)
        cap = max(V, 1)
        self._qa = np.zeros(cap, np.int64)
        self._qin = np.zeros(cap, np.uint8)
        self._qs = np.zeros(2, np.int64)
        self._rem = np.zeros(cap, np.int64)

    # -- state ------------------------------------------------------------------------------

    def set_routes(self, routes: Sequence[Sequence[int]]) -> float:
        """Make ``routes`` (visit indices per robot) the state; the routed visits are the
        active ones. Returns the energy (``inf``: infeasible)."""
        m, V = self.model.n_robots, self.model.n_visits
        if len(routes) != m:
            raise ValueError(f"routes must list one route per robot ({m}), not {len(routes)}")
        rt = np.zeros((m, max(V, 1)), np.int64)
        ln = np.zeros(m, np.int64)
        act = self._S[4]
        act[:] = 0
        for r, seq in enumerate(routes):
            for t, x in enumerate(seq):
                if act[x]:
                    raise ValueError(f"visit {x} is on two routes")
                act[x] = 1
                rt[r, t] = x
            ln[r] = len(seq)
        return float(K.load_routes(self._P, self._S, rt, ln))

    def routes(self) -> list[list[int]]:
        """The current routes (visit indices per robot)."""
        rt, ln = self._S[0], self._S[1]
        return [[int(x) for x in rt[r, : ln[r]]] for r in range(self.model.n_robots)]

    @property
    def energy(self) -> float:
        """The current energy (the cost, plus the min-max tie-break)."""
        return float(self._S[7][K.C_ENERGY])

    @property
    def cost(self) -> float:
        """The current cost by the metric (``inf``: infeasible)."""
        return float(self._S[7][K.C_COST])

    def evaluate(self) -> float:
        """Evaluate the current state again; returns the energy."""
        return float(K.evaluate(self._P, self._S))

    def completion(self) -> FloatArray:
        """Completion time of every visit (``nan`` for visits not on a route)."""
        self.evaluate()
        out = np.array(self._S[6][: self.model.n_visits], dtype=np.float64)
        out[self._S[2] < 0] = np.nan
        return out

    # -- searches ---------------------------------------------------------------------------

    def local_search(self, max_moves: int | None = None, *, sweep: bool = True) -> int:
        """Improve the routes to a local optimum (or ``max_moves`` moves); returns the moves.

        Without ``sweep`` only the visits queued by the last insertion (and those the moves
        touch) are looked at.
        """
        cap = 50 * (self.model.n_visits + 10) if max_moves is None else max_moves
        self.evaluate()
        qa, qin, qs = self._qa, self._qin, self._qs
        return int(K.local_search(self._P, self._S, qa, qin, qs, cap, sweep))

    def polish(self) -> bool:
        """A local search on the cost alone (a pure min-max metric: the travel at ``1e-9`` of
        its weight instead of ``sum_weight``), kept when the cost falls; returns whether it did.

        The energy's share of the travel can keep a route a hair longer than needed, to save
        travel elsewhere: this takes those moves.
        """
        fp = self._P[K.P_FP]
        if self.metric.beta != 0 or fp[K.F_EB] <= 0:
            return False
        before, c0 = self.routes(), self.cost
        eb = fp[K.F_EB]
        fp[K.F_EB] = fp[K.F_EA] * 1e-9
        try:
            self.local_search()
        finally:
            fp[K.F_EB] = eb
        self.evaluate()
        if self.cost < c0 - 1e-12 * (1.0 + abs(c0)):
            return True
        self.set_routes(before)
        return False

    def remove(self, visits: Sequence[int], *, deactivate: bool = False) -> None:
        """Take ``visits`` off their routes (and out of the active set)."""
        rem = np.asarray(list(visits), dtype=np.int64)
        K.remove(self._P, self._S, rem, rem.size)
        if deactivate:
            self._S[4][rem] = 0
        self.evaluate()

    def insert(self, visits: Sequence[int]) -> bool:
        """Activate ``visits`` and insert each where the energy is least (then no search);
        False when some found no feasible place."""
        rem = np.asarray(list(visits), dtype=np.int64)
        self._S[4][rem] = 1
        return bool(
            K.insert(self._P, self._S, self._rng, rem, rem.size, 0.0, self._qa, self._qin, self._qs)
        )

    def switch(self, off: Sequence[int], on: Sequence[int], max_moves: int | None = None) -> bool:
        """Try another choice: ``off`` leave the active set, ``on`` join it (inserted, then a
        local search); keep it when the energy falls, else restore. Returns whether kept."""
        before = self.routes()
        e0 = self.energy
        self.remove(off, deactivate=True)
        self.insert(on)
        self.local_search(max_moves, sweep=False)
        if self.energy < e0 - 1e-12 * (1 + abs(e0)):
            return True
        self.set_routes(before)
        return False

    def iterate(self, seconds: float, *, stall: float | None = None) -> bool:
        """Ruin and recreate with local search for about ``seconds`` (or until ``stall``
        seconds pass without improvement); keep the best. Returns whether it improved."""
        V = self.model.n_visits
        if V < 2 or seconds <= 0:
            return False
        prm = self.params
        t_begin = time.perf_counter()
        e0 = self.evaluate()
        if not math.isfinite(e0):
            return False
        m = self.model.n_robots
        rtc = np.zeros((m, V), np.int64)
        lnc = np.zeros(m, np.int64)
        K.save_routes(self._S, rtc, lnc)
        rtb, lnb = rtc.copy(), lnc.copy()
        vals = np.zeros(K.V_LEN)
        vals[K.V_ENERGY] = e0
        vals[K.V_BEST] = e0
        unit = e0 / max(V, 1)
        T0, T1 = prm.t_start * unit, prm.t_end * unit
        qmax = max(1, min(prm.ruin, V // 2))
        moves = 20 * (V + 10)
        chunk = 1
        per_it = 0.0
        best_at = 0.0
        last_best = e0
        while True:
            el = time.perf_counter() - t_begin
            if el >= seconds or (stall is not None and el - best_at >= stall):
                break
            p0 = min(el / seconds, 1.0)
            if per_it > 0:  # about 50 ms a call, growing at most twofold (iterations vary)
                want = int(min(0.05, (seconds - el) / 3 + 1e-4) / per_it)
                chunk = max(1, min(want, 2 * chunk))
            p1 = min(p0 + chunk * per_it / seconds, 1.0)
            tic = time.perf_counter()
            Ta, Tb = temperature(T0, T1, p0), temperature(T0, T1, p1)
            K.ils_run(
                self._P, self._S, self._rng, chunk, Ta, Tb,
                qmax, prm.blink, moves, rtc, lnc, rtb, lnb, vals,
            )  # fmt: skip
            dt = time.perf_counter() - tic
            per_it = dt / chunk if per_it == 0 else 0.5 * per_it + 0.5 * dt / chunk
            if vals[K.V_BEST] < last_best:
                last_best = float(vals[K.V_BEST])
                best_at = time.perf_counter() - t_begin
        K.load_routes(self._P, self._S, rtb, lnb)
        return bool(self.energy < e0 - 1e-12 * (1 + abs(e0)))


def warmup() -> None:
    """Compile (or load from numba's cache) the whole-search kernels on a tiny instance."""
    mtsp_warmup()
    G = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 1.5], [2.0, 1.5, 0.0]])
    model = WholeModel(
        goal_cost=G,
        start_cost=np.array([[1.0, 2.0, 2.5], [2.0, 1.0, 1.0]]),
        visit_goal=np.array([0, 1, 2, 2], np.int64),
        eligible=np.ones((4, 2), bool),
        preds=[[], [], [4], [4], [0, 1]],
        speed=np.array([1.0, 2.0]),
        entry_clock=np.zeros(2),
    )
    s = WholeSearch(model, Metric())
    s.set_routes([[0, 1], [2, 3]])
    s.local_search()
    s.switch([3], [3])
    s.iterate(0.05)  # long enough for one call of the ILS kernel
