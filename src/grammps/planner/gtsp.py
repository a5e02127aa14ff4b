"""Choice components: a generalized TSP / MTSP (visit one option of each choice group).

A ``gtsp`` / ``gmtsp`` component (:mod:`grammps.mission.plannable`) is a flat problem
(:class:`~grammps.planner.flat.FlatProblem`) whose slots are partly grouped: each *choice group*
lists *options*, each option a list of slots; exactly one option of every group is visited,
all of its slots, and the slots in no group are always visited. Precedences ``(i, j)`` hold
when both slots are visited; the compiler gives them for whole groups (when a slot of one
option precedes ``j``, a slot of every option does), which the searches below rely on: a visit
waits for an undecided group that precedes it.

:func:`solve_choices` tries, in order:

* **one robot, options of one visit** — a dynamic program over (items done, last visit), an
  *item* being an always-visited slot or a group; only sets of items closed under the
  precedences are states (a chain of choices has as many states as items), computed level by
  level with numpy, exact, within :data:`DP_STATES` table entries;
* **few slots** — branch and bound over executions in completion order (the flat search's
  scheme, a visit of an undecided group deciding it), exact, within its share of the time;
* **few combinations** — every combination of options (at most :data:`ENUMERATE_MAX`), each a
  plain flat problem for the ordinary component solver; exact when each of those is;
* **heuristic** — local search over order *and* choice, seeded and deterministic for a seed:
  for one robot with options of one visit, relocation of an item (choosing its best member at
  the new place), 2-opt and the layered shortest path that picks the best member of every group
  for the current order (Fischetti, Salazar-González and Toth's "cluster optimization"), with
  perturbations (random relocations and member changes) between local optima; otherwise the
  component solver orders the chosen slots, and options are changed one group at a time
  (remove, reinsert at the cheapest places by the timeline), until nothing improves or the
  time is up.

Every answer is judged by the timeline (:func:`grammps.planner.flat.evaluate`); ``optimal`` is
true only when an exact path finished.
"""

from __future__ import annotations

import itertools
import math
import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from grammps.mission.metric import INF, Metric
from grammps.planner.flat import FlatProblem, evaluate

__all__ = [
    "BNB_SLOTS",
    "DP_STATES",
    "ENUMERATE_MAX",
    "InnerSolver",
    "combinations",
    "live_choices",
    "prune_choices",
    "solve_choices",
]

#: Largest dynamic-programming table (entries: closed item sets x visits) for one robot.
DP_STATES = 1 << 21

#: Problems up to this many slots (all options counted) try the exact branch and bound.
BNB_SLOTS = 9

#: Largest number of option combinations solved one by one with the component solver.
ENUMERATE_MAX = 64

#: Perturbation rounds without improvement before the heuristic stops.
PATIENCE = 60

#: From this many items on, the one-robot heuristic also lets the TSP solver reorder the
#: chosen members between its own moves (its iterated local search is the stronger there).
POLISH_ITEMS = 12

#: Places of an inserted visit the timeline judges (ranked by the detour they add).
INSERT_CANDIDATES = 6

#: Up to this many slots the one-robot heuristic prices moves from Python lists of the legs;
#: beyond, it only alternates member choice (numpy) and the TSP solver's order.
LIST_SLOTS = 1200

#: The component solver for a plain flat problem: ``(problem, metric, time_limit, seed,
#: warm_start) -> (routes, proved)``: routes None when it found none, ``proved`` whether the
#: routes are optimal (or, without routes, whether none is feasible).
InnerSolver = Callable[
    [FlatProblem, Metric, float, int, "Sequence[Sequence[int]] | None"],
    "tuple[list[list[int]] | None, bool]",
]

Routes = list[list[int]]
Groups = Sequence[Sequence[Sequence[int]]]
FloatArray = npt.NDArray[np.float64]


class _Timeout(Exception):
    pass


@dataclass
class _Best:
    """The best solution found so far, by its timeline."""

    routes: Routes | None = None
    cost: float = INF

    def offer(self, p: FlatProblem, routes: Sequence[Sequence[int]], metric: Metric) -> bool:
        ev = evaluate(p, routes, metric)
        if ev is None or not ev.cost < self.cost:
            return False
        self.routes = [list(r) for r in routes]
        self.cost = ev.cost
        return True


def solve_choices(
    p: FlatProblem,
    groups: Groups,
    metric: Metric,
    *,
    time_limit: float,
    inner: InnerSolver,
    seed: int = 0,
    warm_start: Sequence[Sequence[int]] | None = None,
) -> tuple[Routes, bool] | None:
    """Routes (slot indices per robot, over the chosen slots) and whether they are optimal.

    Parameters
    ----------
    p
        Every slot of the component (those of every option included).
    groups
        Choice groups over the slots of ``p``: groups of options, an option a list of slots.
    metric
        The plan's metric.
    time_limit
        Seconds for the whole search.
    inner
        The component solver for plain flat problems (:func:`grammps.planner.components.solve`).
    seed
        Seed of the heuristic (deterministic for a seed, up to the time limit).
    warm_start
        Routes of an earlier solution (slot indices of ``p``), to start the heuristic from.

    Returns
    -------
    tuple[list[list[int]], bool] | None
        None when the problem has no feasible execution (proved), or when no search found one.
    """
    # a little before the limit: the searches check the clock every few steps, and their
    # caller still evaluates the answer
    deadline = time.perf_counter() + time_limit - min(0.02, 0.05 * time_limit)
    gs = [[list(o) for o in grp if o] for grp in groups]
    gs = [g for g in gs if g]
    robots = sorted({r for rs in p.slot_robots for r in rs})
    single = all(len(o) == 1 for g in gs for o in g)
    best = _Best()
    if len(robots) == 1 and single and _dp_applies(p, robots[0], metric):
        res = _one_robot_dp(p, robots[0], gs, metric, deadline)
        if res is not None:
            found, route = res
            if not found:
                return None  # proved: no order of any choice is feasible
            routes: Routes = [[] for _ in range(p.n_robots)]
            routes[robots[0]] = route
            if evaluate(p, routes, metric) is not None:
                return routes, True
    n_slots = len(p.slot_goal)
    if n_slots <= BNB_SLOTS:
        share = deadline if time_limit < 0.02 else time.perf_counter() + 0.5 * time_limit
        try:
            found_bnb = _bnb(p, gs, metric, min(share, deadline), best)
        except _Timeout:
            pass
        else:
            if not found_bnb:
                return None
            assert best.routes is not None
            return best.routes, True
    combos = math.prod(len(g) for g in gs)
    if combos <= ENUMERATE_MAX:
        done, all_optimal = _enumerate(p, gs, metric, deadline, inner, seed, best)
        if done and all_optimal:
            return (best.routes, True) if best.routes is not None else None
    if len(robots) == 1 and single:
        _one_robot_heuristic(p, robots[0], gs, metric, deadline, inner, seed, warm_start, best)
    else:
        _choice_search(p, gs, metric, deadline, inner, seed, warm_start, best)
    if best.routes is None:
        return None
    return best.routes, False


# -- the live view of a choice component (for the mission planner) ----------------------------


def live_choices(
    comp_groups: Groups, n_slots: int, done: Callable[[int], bool]
) -> tuple[list[int], list[list[list[int]]], set[int]]:
    """What is left of a component with choice groups, given the slots done.

    A group with a slot done has taken that slot's option: the option's other slots become
    always visited and the other options are dropped. Returns the pending slots (in slot
    order), the groups still open (over slot indices) and the dropped slots.
    """
    dropped: set[int] = set()
    open_groups: list[list[list[int]]] = []
    for grp in comp_groups:
        taken = [o for o in grp if any(done(i) for i in o)]
        if taken:
            dropped.update(i for o in grp if o is not taken[0] for i in o)
        else:
            open_groups.append([list(o) for o in grp])
    pending = [i for i in range(n_slots) if i not in dropped and not done(i)]
    return pending, open_groups, dropped


def prune_choices(
    n_pos: int, groups: Sequence[Sequence[Sequence[int]]], dead: set[int]
) -> tuple[list[int], list[list[list[int]]], list[int]]:
    """Take out options with an unreachable slot (positions ``0..n_pos-1``).

    Returns the positions kept, the groups left (two options or more; a group with one option
    left is always visited) and the unreachable positions given up: always-visited ones, and
    those of a group none of whose options is possible.
    """
    grouped = {i for grp in groups for o in grp for i in o}
    drop = {i for i in range(n_pos) if i not in grouped and i in dead}
    lost = sorted(drop)
    left: list[list[list[int]]] = []
    for grp in groups:
        alive = [list(o) for o in grp if not any(i in dead for i in o)]
        drop.update(i for o in grp if list(o) not in alive for i in o)
        if not alive:
            lost.extend(i for o in grp for i in o if i in dead)
        elif len(alive) > 1:
            left.append(alive)
    keep = [i for i in range(n_pos) if i not in drop]
    return keep, left, sorted(lost)


def combinations(
    n_pos: int, groups: Groups, before: Sequence[tuple[int, int]]
) -> list[tuple[list[int], list[tuple[int, int]]]]:
    """Every choice of one option per group: the positions visited and their precedences."""
    grouped = {i for grp in groups for o in grp for i in o}
    fixed = [i for i in range(n_pos) if i not in grouped]
    out = []
    for combo in itertools.product(*groups):
        chosen = sorted(fixed + [i for o in combo for i in o])
        on = set(chosen)
        out.append((chosen, [(a, b) for a, b in before if a in on and b in on]))
    return out


# -- shared pieces ------------------------------------------------------------------------------


def _mandatory(p: FlatProblem, gs: Groups) -> list[int]:
    grouped = {s for g in gs for o in g for s in o}
    return [s for s in range(len(p.slot_goal)) if s not in grouped]


def _sub(p: FlatProblem, chosen: Sequence[int]) -> FlatProblem:
    """The flat problem of the chosen slots only (indices ``0..len(chosen)-1``)."""
    idx = {s: k for k, s in enumerate(chosen)}
    return FlatProblem(
        slot_goal=[p.slot_goal[s] for s in chosen],
        slot_robots=[list(p.slot_robots[s]) for s in chosen],
        prec=[(idx[a], idx[b]) for a, b in p.prec if a in idx and b in idx],
        start_cost=p.start_cost,
        goal_cost=p.goal_cost,
        speed=p.speed,
        entry_pos=list(p.entry_pos),
        entry_clock=list(p.entry_clock),
        release=p.release,
    )


def _legs(p: FlatProblem, r: int) -> tuple[FloatArray, FloatArray]:
    """Leg times of robot ``r``: from its entry to each slot ``(n,)``, slot to slot ``(n, n)``."""
    g = np.asarray(p.slot_goal, dtype=np.int64)
    e = p.entry_pos[r]
    with np.errstate(over="ignore"):
        first = (p.start_cost[r, g] if e < 0 else p.goal_cost[e, g]).astype(np.float64)
        if e >= 0:
            first[g == e] = 0.0
        D = p.goal_cost[np.ix_(g, g)].astype(np.float64)
        D[g[:, None] == g[None, :]] = 0.0
        s = float(p.speed[r])
        return first / s, D / s


# -- one robot: dynamic program over closed item sets ------------------------------------------


def _dp_applies(p: FlatProblem, r: int, metric: Metric) -> bool:
    """True when the metric's value of one robot's route is a sum over its legs.

    The makespan also counts the other robots' entry clocks; a later one than this robot can
    start makes ``alpha * max(clock, finish) + beta * travel`` non-separable.
    """
    if metric.alpha + metric.beta <= 0:
        return False
    if metric.alpha == 0 or metric.beta == 0:
        return True
    others = max((c for k, c in enumerate(p.entry_clock) if k != r), default=-INF)
    return others <= max(p.entry_clock[r], p.release)


def _items(
    p: FlatProblem, gs: Groups
) -> tuple[list[list[int]], list[int], list[int], list[list[int]]]:
    """Items (an always-visited slot, or a group's members), the item of each slot, and each
    item's predecessor items, as a bitmask and as a list."""
    items = [[s] for s in _mandatory(p, gs)] + [[o[0] for o in g] for g in gs]
    item_of = [0] * len(p.slot_goal)
    for k, members in enumerate(items):
        for s in members:
            item_of[s] = k
    pred = [0] * len(items)
    for a, b in p.prec:
        ia, ib = item_of[a], item_of[b]
        if ia != ib:
            pred[ib] |= 1 << ia
    pred_list: list[list[int]] = [[] for _ in items]
    for a, b in dict.fromkeys((item_of[a], item_of[b]) for a, b in p.prec):
        if a != b:
            pred_list[b].append(a)
    return items, item_of, pred, pred_list


def _one_robot_dp(
    p: FlatProblem, r: int, gs: Groups, metric: Metric, deadline: float
) -> tuple[bool, list[int]] | None:
    """The best route of robot ``r``: ``(True, route)``, ``(False, [])`` when none is feasible,
    None when the table would be too large or time ran out."""
    items, item_of, pred, _ = _items(p, gs)
    K, n = len(items), len(p.slot_goal)
    if K == 0:
        return True, []
    if sum(1 for k in pred if k == 0) * n > DP_STATES:
        return None
    first, D = _legs(p, r)
    a, b = metric.alpha, metric.beta
    t0 = p.entry_clock[r]
    with np.errstate(over="ignore", invalid="ignore"):
        # the first leg may wait for the release; later legs never wait (one robot)
        w_first = a * np.maximum(t0 + first, p.release) + b * first - a * t0
        W = (a + b) * D
    w_first = np.where(np.isnan(w_first), INF, w_first)
    W = np.where(np.isnan(W), INF, W)
    big = K > 62
    dtype: type[object] | type[np.int64] = object if big else np.int64
    bit = [1 << k for k in range(K)]
    pred_arr = np.array(pred, dtype=dtype)
    members = [np.asarray(m, dtype=np.int64) for m in items]
    # level 1
    masks0 = [bit[k] for k in range(K) if pred[k] == 0]
    if not masks0:
        return False, []
    M = np.array(masks0, dtype=dtype)
    V = np.full((len(masks0), n), INF)
    for row, k in enumerate(k for k in range(K) if pred[k] == 0):
        V[row, members[k]] = w_first[members[k]]
    levels: list[tuple[npt.NDArray[np.generic], FloatArray]] = [(M, V)]
    states = V.size
    for _ in range(K - 1):
        if time.perf_counter() > deadline:
            return None
        new_masks: list[npt.NDArray[np.generic]] = []
        new_cols: list[npt.NDArray[np.int64]] = []
        new_vals: list[FloatArray] = []
        sels = [((M & bit[k]) == 0) & ((M & pred_arr[k]) == pred_arr[k]) for k in range(K)]
        if states + sum(int(x.sum()) for x in sels) * n > DP_STATES * 4:
            return None  # the next level alone (before merging duplicates) is too large
        for k in range(K):
            sel = sels[k]
            if not sel.any():
                continue
            rows = V[sel]
            J = members[k]
            step = max(1, (1 << 22) // (n * len(J)))  # bounded temporary arrays
            cand = np.concatenate(
                [
                    (rows[c : c + step, :, None] + W[None, :, J]).min(axis=1)
                    for c in range(0, len(rows), step)
                ]
            )  # (s, |J|): the best way into each member
            nm = M[sel] | bit[k]
            new_masks.append(np.repeat(nm, len(J)))
            new_cols.append(np.tile(J, len(nm)))
            new_vals.append(cand.reshape(-1))
        if not new_masks:
            return False, []
        allm = np.concatenate(new_masks)
        uniq, inv = np.unique(allm, return_inverse=True)
        states += len(uniq) * n
        if states > DP_STATES:
            return None
        V2 = np.full((len(uniq), n), INF)
        np.minimum.at(V2, (inv.reshape(-1), np.concatenate(new_cols)), np.concatenate(new_vals))
        M, V = uniq, V2
        levels.append((M, V))
    full = sum(bit)
    final = [i for i, mk in enumerate(M.tolist()) if mk == full]
    if not final:
        return False, []
    row = V[final[0]]
    j = int(np.argmin(row))
    if not math.isfinite(row[j]):
        return False, []
    # walk back: the predecessor whose entry plus the leg gives this entry exactly
    route = [j]
    mask = full
    for level in range(K - 1, 0, -1):
        Mc, Vc = levels[level]
        val = Vc[Mc.tolist().index(mask), j]
        mask ^= bit[item_of[j]]
        Mp, Vp = levels[level - 1]
        prow = Vp[Mp.tolist().index(mask)]
        with np.errstate(invalid="ignore"):
            i = int(np.argmax(prow + W[:, j] == val))
        route.append(i)
        j = i
    route.reverse()
    return True, route


# -- few slots: branch and bound ---------------------------------------------------------------


def _bnb(p: FlatProblem, gs: Groups, metric: Metric, deadline: float, best: _Best) -> bool:
    """Exact search over executions in completion order; a visit of an undecided group
    decides it. Updates ``best``; returns whether a feasible execution exists. Raises
    :class:`_Timeout` past ``deadline``."""
    n, m = len(p.slot_goal), p.n_robots
    preds = [0] * n
    for a, b in p.prec:
        preds[b] |= 1 << a
    group_of = [-1] * n
    opt_mask: list[list[int]] = []
    for k, grp in enumerate(gs):
        masks = []
        for o in grp:
            mk = 0
            for s in o:
                group_of[s] = k
                mk |= 1 << s
            masks.append(mk)
        opt_mask.append(masks)
    group_mask = [sum(ms) for ms in opt_mask]
    option_of = [-1] * n
    for grp in gs:
        for oi, o in enumerate(grp):
            for s in o:
                option_of[s] = oi
    via = [[INF] * n for _ in range(m)]
    min_in = [INF] * n
    for s in range(n):
        g = p.slot_goal[s]
        for r in p.slot_robots[s]:
            v = min((p.leg(r, p.slot_goal[t], g) for t in range(n) if t != s), default=INF)
            via[r][s] = v
            min_in[s] = min(min_in[s], v, p.leg(r, p.entry_pos[r], g))
    alpha, beta = metric.alpha, metric.beta
    pos = list(p.entry_pos)
    clock = list(p.entry_clock)
    routes: Routes = [[] for _ in range(m)]
    comp = [0.0] * n
    choice = [-1] * len(gs)
    full = (1 << n) - 1
    counter = [0]
    feasible = [best.routes is not None]

    def arrival(s: int) -> float:
        g = p.slot_goal[s]
        t = INF
        for r in p.slot_robots[s]:
            t = min(t, clock[r] + min(p.leg(r, pos[r], g), via[r][s]))
        return max(t, p.release)

    def bound(done: int, excl: int, makespan: float, travel: float, last: float) -> float:
        lb_m, lb_s = max(makespan, last), travel
        for s in range(n):
            if done >> s & 1 or excl >> s & 1:
                continue
            k = group_of[s]
            if k >= 0 and choice[k] < 0:
                continue
            lb_s += min_in[s]
            lb_m = max(lb_m, arrival(s))
        for k, grp in enumerate(gs):
            if choice[k] >= 0:
                continue
            lb_s += min(sum(min_in[s] for s in o) for o in grp)
            lb_m = max(lb_m, min(max(arrival(s) for s in o) for o in grp))
        return alpha * lb_m + beta * lb_s

    def dfs(done: int, excl: int, makespan: float, travel: float, last: float) -> None:
        if done | excl == full:
            c = alpha * makespan + beta * travel
            feasible[0] = True
            if c < best.cost:
                best.cost = c
                best.routes = [list(rt) for rt in routes]
            return
        counter[0] += 1
        if counter[0] & 255 == 0 and time.perf_counter() > deadline:
            raise _Timeout
        if bound(done, excl, makespan, travel, last) >= best.cost:
            return
        settled = done | excl
        cands: list[tuple[float, int, int, float]] = []
        for s in range(n):
            if settled >> s & 1 or preds[s] & ~settled:
                continue
            ready = p.release
            pm = preds[s] & done
            while pm:
                low = pm & -pm
                ready = max(ready, comp[low.bit_length() - 1])
                pm ^= low
            g = p.slot_goal[s]
            for r in p.slot_robots[s]:
                leg = p.leg(r, pos[r], g)
                if math.isinf(leg):
                    continue
                t = max(clock[r] + leg, ready)
                if t < last - 1e-12 * max(1.0, abs(last)):
                    continue
                cands.append((t, s, r, leg))
        cands.sort()
        for t, s, r, leg in cands:
            k = group_of[s]
            new_excl = excl
            decided = k >= 0 and choice[k] < 0
            if decided:
                choice[k] = option_of[s]
                new_excl |= group_mask[k] & ~opt_mask[k][option_of[s]]
            old_pos, old_clock = pos[r], clock[r]
            pos[r], clock[r] = p.slot_goal[s], t
            routes[r].append(s)
            comp[s] = t
            try:
                dfs(done | 1 << s, new_excl, max(makespan, t), travel + leg, t)
            finally:
                routes[r].pop()
                pos[r], clock[r] = old_pos, old_clock
                if decided:
                    choice[k] = -1

    dfs(0, 0, max(p.entry_clock, default=0.0), 0.0, -INF)
    if best.routes is not None:  # recompute by the timeline (the judge)
        ev = evaluate(p, best.routes, metric)
        if ev is not None:
            best.cost = ev.cost
    return feasible[0]


# -- few combinations: each one a plain flat problem -------------------------------------------


def _enumerate(
    p: FlatProblem,
    gs: Groups,
    metric: Metric,
    deadline: float,
    inner: InnerSolver,
    seed: int,
    best: _Best,
) -> tuple[bool, bool]:
    """Solve every combination of options; returns (all were solved, all proved optimal)."""
    fixed = _mandatory(p, gs)
    combos = list(itertools.product(*gs))
    all_optimal = True
    for k, combo in enumerate(combos):
        left = deadline - time.perf_counter()
        if left <= 0:
            return False, False
        chosen = sorted(fixed + [s for o in combo for s in o])
        routes, proved = inner(_sub(p, chosen), metric, left / (len(combos) - k), seed, None)
        all_optimal &= proved
        if routes is not None:
            best.offer(p, [[chosen[s] for s in rt] for rt in routes], metric)
    return True, all_optimal


# -- heuristic: one robot, options of one visit -------------------------------------------------


def _one_robot_heuristic(
    p: FlatProblem,
    r: int,
    gs: Groups,
    metric: Metric,
    deadline: float,
    inner: InnerSolver,
    seed: int,
    warm_start: Sequence[Sequence[int]] | None,
    best: _Best,
) -> None:
    """Iterated local search over the item order and each group's member."""
    items, item_of, _, preds = _items(p, gs)
    K, n = len(items), len(p.slot_goal)
    first, D = _legs(p, r)
    a, b = metric.alpha, metric.beta
    t0 = p.entry_clock[r]
    with np.errstate(over="ignore", invalid="ignore"):
        wf = a * np.maximum(t0 + first, p.release) + b * first - a * t0
        Wm = (a + b) * D
    big = float(np.nanmax(np.where(np.isfinite(Wm), Wm, 0.0), initial=0.0)) * 4 * (K + 1) + 1e6
    # unreachable legs: a big finite cost (the timeline judges the answer)
    wf_np = np.where(np.isfinite(wf), wf, big)
    W_np = np.where(np.isfinite(Wm), Wm, big)
    del first, D, wf, Wm
    # the moves below price legs from Python lists (fast per leg, but n * n objects): past
    # LIST_SLOTS slots only the members are chosen (numpy) and the TSP solver orders them
    large = n > LIST_SLOTS
    wf_l: list[float] = [] if large else wf_np.tolist()
    W: list[list[float]] = [] if large else W_np.tolist()
    succs: list[list[int]] = [[] for _ in range(K)]
    for i in range(K):
        for j in preds[i]:
            succs[j].append(i)
    rng = random.Random(seed)

    def cost(seq: list[int]) -> float:
        if large:
            return float(wf_np[seq[0]] + W_np[seq[:-1], seq[1:]].sum())
        c = wf_l[seq[0]]
        for x, y in itertools.pairwise(seq):
            c += W[x][y]
        return c

    def topo_start() -> list[int]:
        """A feasible order, greedily: the nearest member of an item whose predecessors are
        all placed (one vectorized step per item)."""
        indeg = [len(ps) for ps in preds]
        avail = np.zeros(n, dtype=bool)
        for i in range(K):
            if indeg[i] == 0:
                avail[items[i]] = True
        seq: list[int] = []
        row = wf_np
        while len(seq) < K:
            s = int(np.argmin(np.where(avail, row, np.inf)))
            it = item_of[s]
            seq.append(s)
            avail[items[it]] = False
            for w in succs[it]:
                indeg[w] -= 1
                if indeg[w] == 0:
                    avail[items[w]] = True
            row = W_np[s]
        return seq

    def choose_members_np(seq: list[int]) -> list[int]:
        """:func:`choose_members` with numpy, one step per item."""
        layers = [np.asarray(items[item_of[s]], dtype=np.int64) for s in seq]
        dist = wf_np[layers[0]]
        backs: list[npt.NDArray[np.int64]] = []
        for prev, cur in itertools.pairwise(layers):
            tot = dist[:, None] + W_np[np.ix_(prev, cur)]
            bi = tot.argmin(axis=0)
            dist = tot[bi, np.arange(len(cur))]
            backs.append(bi)
        j = int(dist.argmin())
        out = [int(layers[-1][j])]
        for k in range(len(backs) - 1, -1, -1):
            j = int(backs[k][j])
            out.append(int(layers[k][j]))
        out.reverse()
        return out

    def choose_members(seq: list[int]) -> list[int]:
        """The best member of every item for the item order of ``seq`` (layered shortest path)."""
        layers = [items[item_of[s]] for s in seq]
        dist = [wf_l[s] for s in layers[0]]
        back: list[list[int]] = []
        for prev, cur in itertools.pairwise(layers):
            nd, nb = [], []
            for s in cur:
                bi, bc = 0, INF
                for qi, q in enumerate(prev):
                    c = dist[qi] + W[q][s]
                    if c < bc:
                        bi, bc = qi, c
                nd.append(bc)
                nb.append(bi)
            dist, back = nd, [*back, nb]
        j = min(range(len(dist)), key=dist.__getitem__)
        out = [layers[-1][j]]
        for k in range(len(back) - 1, -1, -1):
            j = back[k][j]
            out.append(layers[k][j])
        out.reverse()
        return out

    def relocate(seq: list[int], i: int) -> bool:
        """Move ``seq[i]``'s item to its best place (with its best member there), if that
        gains; ``seq`` and ``pos`` are updated in place."""
        n_ = len(seq)
        it = item_of[seq[i]]
        lo = max((pos[j] for j in preds[it]), default=-1)
        hi = min((pos[j] for j in succs[it]), default=n_)
        prev = seq[i - 1] if i > 0 else -1
        nxt = seq[i + 1] if i + 1 < n_ else -1
        gain = _edge(wf_l, W, prev, seq[i])
        if nxt >= 0:
            gain += W[seq[i]][nxt] - _edge(wf_l, W, prev, nxt)
        rest = seq[:i] + seq[i + 1 :]
        best_d, best_at, best_s = 1e-9 * max(1.0, abs(gain)), -1, -1
        # a new place j in rest, between rest[j-1] and rest[j]: after every predecessor
        # (all before i) and before every successor (all after i, one place earlier in rest)
        for j in range(lo + 1, hi):
            x = rest[j - 1] if j > 0 else -1
            y = rest[j] if j < len(rest) else -1
            old = _edge(wf_l, W, x, y) if y >= 0 else 0.0
            for q in items[it]:
                d = gain - (_edge(wf_l, W, x, q) + (W[q][y] if y >= 0 else 0.0) - old)
                if d > best_d:
                    best_d, best_at, best_s = d, j, q
        if best_at < 0:
            return False
        rest.insert(best_at, best_s)
        seq[:] = rest
        for k in range(min(i, best_at), max(i, best_at) + 1):
            pos[item_of[seq[k]]] = k
        return True

    def two_opt(seq: list[int]) -> bool:
        """Reverse segments with no precedence inside them while that gains (prefix sums of
        the legs forwards and backwards price a reversal in O(1))."""
        n_ = len(seq)
        fw = [0.0] * n_
        bw = [0.0] * n_

        def sums(start: int) -> None:
            for k in range(max(1, start), n_):
                fw[k] = fw[k - 1] + W[seq[k - 1]][seq[k]]
                bw[k] = bw[k - 1] + W[seq[k]][seq[k - 1]]

        sums(1)
        any_gain = False
        for i in range(n_ - 1):
            if i & 15 == 15 and time.perf_counter() > deadline:
                break
            inside = {item_of[seq[i]]}
            prev = seq[i - 1] if i > 0 else -1
            for j in range(i + 1, n_):
                it = item_of[seq[j]]
                if any(q in inside for q in preds[it]):
                    break
                inside.add(it)
                nxt = seq[j + 1] if j + 1 < n_ else -1
                old = _edge(wf_l, W, prev, seq[i]) + fw[j] - fw[i]
                new = _edge(wf_l, W, prev, seq[j]) + bw[j] - bw[i]
                if nxt >= 0:
                    old += W[seq[j]][nxt]
                    new += W[seq[i]][nxt]
                if new < old - 1e-9 * max(1.0, abs(old)):
                    seq[i : j + 1] = seq[i : j + 1][::-1]
                    for k in range(i, j + 1):
                        pos[item_of[seq[k]]] = k
                    sums(i)
                    inside = {item_of[q] for q in seq[i : j + 1]}
                    any_gain = True
        return any_gain

    def local_search(seq: list[int]) -> list[int]:
        """Members, relocations and 2-opt, in sweeps, until none gains (or time is up)."""
        seq = list(seq)
        improved = True
        while improved and time.perf_counter() < deadline:
            seq = choose_members(seq)
            improved = False
            for i in range(len(seq)):
                if relocate(seq, i):
                    improved = True
                if i & 63 == 63 and time.perf_counter() > deadline:
                    break
            if two_opt(seq):
                improved = True
        return seq

    def offer(seq: list[int]) -> bool:
        routes: Routes = [[] for _ in range(p.n_robots)]
        routes[r] = list(seq)
        return best.offer(p, routes, metric)

    def polish(seq: list[int]) -> list[int]:
        """The component solver's order of the members of ``seq`` (a strong TSP search), then
        members and local search again; ``seq`` itself when that is no better."""
        chosen = sorted(seq)
        idx = {s: k for k, s in enumerate(chosen)}
        left = deadline - time.perf_counter()
        if left <= 0:
            return seq
        ws: Routes = [[] for _ in range(p.n_robots)]
        ws[r] = [idx[s] for s in seq]
        routes, _ = inner(_sub(p, chosen), metric, min(left, max(0.05, 0.25 * left)), seed, ws)
        if routes is None or len(routes[r]) != len(seq):
            return seq
        new = [chosen[s] for s in routes[r]]
        if not _order_ok(new, item_of, preds):
            return seq
        for k, s in enumerate(new):
            pos[item_of[s]] = k
        new = improve(new)
        return new if cost(new) < cost(seq) else seq

    pos = [0] * K
    start = None
    if warm_start is not None and len(warm_start) > r:
        start = _repair_one(list(warm_start[r]), items, item_of, preds)
    seq = start if start is not None else topo_start()
    for k, s in enumerate(seq):
        pos[item_of[s]] = k
    improve = choose_members_np if large else local_search
    seq = improve(seq)
    if K >= POLISH_ITEMS:
        seq = polish(seq)
    offer(seq)
    cur, cur_c = seq, cost(seq)
    stale = 0
    while stale < PATIENCE and time.perf_counter() < deadline and K > 1:
        trial = list(cur)
        for _ in range(1 + rng.randrange(max(1, K // 8) + 1)):
            _kick(trial, items, item_of, preds, rng)
        for k, s in enumerate(trial):
            pos[item_of[s]] = k
        trial = improve(trial)
        if K >= POLISH_ITEMS:
            trial = polish(trial)
        c = cost(trial)
        if c < cur_c - 1e-12 * max(1.0, abs(cur_c)):
            cur, cur_c, stale = trial, c, 0
            offer(trial)
        else:
            stale += 1


def _edge(wf: list[float], W: list[list[float]], x: int, y: int) -> float:
    """The weight of the leg into ``y`` from ``x`` (-1: the robot's entry)."""
    return wf[y] if x < 0 else W[x][y]


def _order_ok(seq: list[int], item_of: list[int], preds: list[list[int]]) -> bool:
    at = {item_of[s]: k for k, s in enumerate(seq)}
    return all(at[j] < at[item_of[s]] for s in seq for j in preds[item_of[s]])


def _repair_one(
    seq: list[int], items: list[list[int]], item_of: list[int], preds: list[list[int]]
) -> list[int] | None:
    """A warm-start route as one member per item in a feasible order, or None."""
    seen: set[int] = set()
    out = []
    for s in seq:
        if 0 <= s < len(item_of) and item_of[s] not in seen:
            seen.add(item_of[s])
            out.append(s)
    for k, members in enumerate(items):
        if k not in seen:
            out.append(members[0])
    return out if _order_ok(out, item_of, preds) else None


def _kick(
    seq: list[int],
    items: list[list[int]],
    item_of: list[int],
    preds: list[list[int]],
    rng: random.Random,
) -> None:
    """A random relocation of one item (kept feasible), its member changed at random."""
    i = rng.randrange(len(seq))
    s = seq.pop(i)
    it = item_of[s]
    at = {item_of[q]: k for k, q in enumerate(seq)}
    lo = max((at[j] for j in preds[it]), default=-1) + 1
    hi = min((k for k, q in enumerate(seq) if it in preds[item_of[q]]), default=len(seq))
    j = rng.randint(lo, max(lo, hi))
    seq.insert(j, rng.choice(items[it]))


# -- heuristic: several robots, or options of several visits ------------------------------------


def _choice_search(
    p: FlatProblem,
    gs: Groups,
    metric: Metric,
    deadline: float,
    inner: InnerSolver,
    seed: int,
    warm_start: Sequence[Sequence[int]] | None,
    best: _Best,
) -> None:
    """Alternate: order the chosen slots with the component solver, then change options one
    group at a time (remove, reinsert cheapest by the timeline); perturb when stuck."""
    rng = random.Random(seed)
    fixed = _mandatory(p, gs)
    choice = _initial_choice(p, gs, warm_start)

    def chosen_of(ch: list[int]) -> list[int]:
        return sorted(fixed + [s for k, o in enumerate(ch) for s in gs[k][o]])

    def order(ch: list[int], warm: Routes | None) -> Routes | None:
        chosen = chosen_of(ch)
        idx = {s: k for k, s in enumerate(chosen)}
        left = deadline - time.perf_counter()
        if left <= 0:
            return None
        ws = None
        if warm is not None:
            ws = [[idx[s] for s in rt if s in idx] for rt in warm]
            if sorted(s for rt in ws for s in rt) != list(range(len(chosen))):
                ws = None
        routes, _ = inner(_sub(p, chosen), metric, min(left, max(0.05, 0.2 * left)), seed, ws)
        if routes is None:
            return None
        return [[chosen[s] for s in rt] for rt in routes]

    routes = order(choice, _valid_warm(p, warm_start))
    if routes is None:
        routes = _insert_all(p, metric, [[] for _ in range(p.n_robots)], chosen_of(choice))
    if routes is None:
        return
    best.offer(p, routes, metric)
    cur_routes, cur_choice = routes, choice
    cur_c = _cost(p, routes, metric)
    stale = 0
    while stale < PATIENCE // 4 and time.perf_counter() < deadline:
        changed = True
        while changed and time.perf_counter() < deadline:
            changed = False
            for k in rng.sample(range(len(gs)), len(gs)):
                for o in range(len(gs[k])):
                    if o == cur_choice[k] or time.perf_counter() > deadline:
                        continue
                    trial = _swap_option(p, metric, cur_routes, gs[k][cur_choice[k]], gs[k][o])
                    if trial is None:
                        continue
                    c = _cost(p, trial, metric)
                    if c < cur_c - 1e-12 * max(1.0, abs(cur_c)):
                        cur_routes, cur_c = trial, c
                        cur_choice = [*cur_choice[:k], o, *cur_choice[k + 1 :]]
                        changed = True
            reordered = order(cur_choice, cur_routes)
            if reordered is not None:
                c = _cost(p, reordered, metric)
                if c < cur_c - 1e-12 * max(1.0, abs(cur_c)):
                    cur_routes, cur_c, changed = reordered, c, True
        if best.offer(p, cur_routes, metric):
            stale = 0
        else:
            stale += 1
        if len(gs) == 0:
            break
        # perturb from the best: change a few groups' options at random
        assert best.routes is not None
        trial_routes: Routes | None = [list(rt) for rt in best.routes]
        trial_choice = _choice_of(gs, best.routes, cur_choice)
        for _ in range(1 + rng.randrange(max(1, len(gs) // 4))):
            k = rng.randrange(len(gs))
            if len(gs[k]) < 2 or trial_routes is None:
                continue
            o = rng.choice([x for x in range(len(gs[k])) if x != trial_choice[k]])
            trial_routes = _swap_option(p, metric, trial_routes, gs[k][trial_choice[k]], gs[k][o])
            trial_choice[k] = o
        if trial_routes is None:
            stale += 1
            continue
        cur_routes, cur_choice = trial_routes, trial_choice
        cur_c = _cost(p, cur_routes, metric)


def _cost(p: FlatProblem, routes: Sequence[Sequence[int]], metric: Metric) -> float:
    ev = evaluate(p, routes, metric)
    return INF if ev is None else ev.cost


def _valid_warm(p: FlatProblem, warm: Sequence[Sequence[int]] | None) -> Routes | None:
    if warm is None or len(warm) != p.n_robots:
        return None
    n = len(p.slot_goal)
    return [[s for s in rt if 0 <= s < n] for rt in warm]


def _choice_of(gs: Groups, routes: Sequence[Sequence[int]], default: list[int]) -> list[int]:
    on = {s for rt in routes for s in rt}
    out = list(default)
    for k, grp in enumerate(gs):
        for o, opt in enumerate(grp):
            if any(s in on for s in opt):
                out[k] = o
                break
    return out


def _initial_choice(p: FlatProblem, gs: Groups, warm: Sequence[Sequence[int]] | None) -> list[int]:
    """Options from the warm start where it has them, else the cheapest to reach (by the
    nearest leg into each of their slots)."""
    on = {s for rt in warm or [] for s in rt}
    fixed = np.asarray(_mandatory(p, gs), dtype=np.int64)
    n = len(p.slot_goal)
    near = np.full(n, INF)  # each slot's nearest leg in: from a robot's entry or a fixed slot
    for r in range(p.n_robots):
        mine = np.array([r in rs for rs in p.slot_robots], dtype=bool)
        if not mine.any():
            continue
        first, D = _legs(p, r)
        best = first if len(fixed) == 0 else np.minimum(first, D[fixed].min(axis=0))
        near = np.where(mine, np.minimum(near, best), near)
    out = []
    for grp in gs:
        taken = [o for o, opt in enumerate(grp) if all(s in on for s in opt)]
        if taken:
            out.append(taken[0])
            continue
        scores = [float(near[list(opt)].sum()) for opt in grp]
        out.append(min(range(len(grp)), key=scores.__getitem__))
    return out


def _swap_option(
    p: FlatProblem,
    metric: Metric,
    routes: Sequence[Sequence[int]],
    old: Sequence[int],
    new: Sequence[int],
) -> Routes | None:
    drop = set(old)
    kept = [[s for s in rt if s not in drop] for rt in routes]
    return _insert_all(p, metric, kept, list(new))


def _insert_all(p: FlatProblem, metric: Metric, routes: Routes, slots: list[int]) -> Routes | None:
    """Insert ``slots`` one by one, each where the timeline costs least (None: nowhere).

    Places are ranked by the detour they add (to the robot's finish time for the min-max part
    of the metric); the timeline judges the :data:`INSERT_CANDIDATES` best of them, and all of
    them only when none of those is feasible.
    """
    routes = [list(rt) for rt in routes]
    a, b = metric.alpha, metric.beta
    for s in slots:
        ev = evaluate(p, routes, metric)
        finish = ev.exit_clock if ev is not None else list(p.entry_clock)
        g = p.slot_goal[s]
        ranked: list[tuple[float, int, int]] = []
        for r in p.slot_robots[s]:
            rt = routes[r]
            x = p.entry_pos[r]
            for j in range(len(rt) + 1):
                y = p.slot_goal[rt[j]] if j < len(rt) else None
                detour = p.leg(r, x, g)
                if y is not None:
                    detour += p.leg(r, g, y) - p.leg(r, x, y)
                if math.isfinite(detour):
                    ranked.append((a * (finish[r] + detour) + b * detour, r, j))
                if y is not None:
                    x = y
        ranked.sort()
        best_c, best_at = INF, None
        for tier in (ranked[:INSERT_CANDIDATES], ranked[INSERT_CANDIDATES:]):
            for _, r, j in tier:
                routes[r].insert(j, s)
                c = _cost(p, routes, metric)
                routes[r].pop(j)
                if c < best_c:
                    best_c, best_at = c, (r, j)
            if best_at is not None:
                break
        if best_at is None:
            return None
        routes[best_at[0]].insert(best_at[1], s)
    return routes
