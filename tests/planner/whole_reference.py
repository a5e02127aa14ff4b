"""A plain-Python reference of the whole-mission search (no numba, no shared code).

It implements, independently of :mod:`grammps.planner._whole_kernels`, what the kernels promise:
the energy of a state (through :func:`grammps.planner.flat.timeline`, the planner's own judge),
the neighbourhood of the local search (strings of up to ``string`` visits moved next to a near
visit, either way round, or a visit to the front of a route; swaps; reversals that make two near
visits adjacent), every move evaluated in full (no bounds), first improvement until none is
left; insertion at the least-energy place; and choice switches. ``improving_move`` enumerates
the neighbourhood of any state: the oracle the tests hold both implementations to.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np

from grammps.mission.metric import Metric
from grammps.planner.flat import timeline
from grammps.planner.whole import WholeModel, WholeParams

Routes = list[list[int]]


def neighbours(model: WholeModel, k: int) -> list[list[int]]:
    """Each visit's ``k`` nearest other visits by goal cost, either way (ties by index);
    visits at an unknown or unreachable cost are left out."""
    V = model.n_visits
    out = []
    for u in range(V):
        ds = []
        for v in range(V):
            if v == u:
                continue
            a, b = int(model.visit_goal[u]), int(model.visit_goal[v])
            d = min(_cost(model.goal_cost[a, b]), _cost(model.goal_cost[b, a]))
            ds.append((d, v))
        ds.sort()
        out.append([v for d, v in ds[: min(k, V - 1)] if d < math.inf])
    return out


def _cost(x: float) -> float:
    return math.inf if math.isnan(x) else float(x)


def energy(
    model: WholeModel, metric: Metric, routes: Sequence[Sequence[int]], active: set[int], w: float
) -> tuple[float, float]:
    """``(energy, cost)`` of the routes over the active visits (``inf`` when infeasible)."""
    V = model.n_visits
    routed = {x for rt in routes for x in rt}
    present = {x for x in range(V) if x in active and x in routed}
    legs = []
    for r, rt in enumerate(routes):
        out = []
        prev = None
        for x in rt:
            g = int(model.visit_goal[x])
            if prev is None:
                c = float(model.start_cost[r, g])
            else:
                h = int(model.visit_goal[prev])
                c = 0.0 if h == g else float(model.goal_cost[h, g])
            if math.isnan(c):
                return math.inf, math.inf
            out.append((x, c / float(model.speed[r])))
            prev = x
        legs.append(out)
    preds = {}
    for x, ps in enumerate(model.preds):
        if x < V and x not in present:
            continue
        preds[x] = [y for y in ps if y >= V or y in present]
    fs = timeline(legs, preds, list(model.entry_clock), model.release, metric)
    if fs is None:
        return math.inf, math.inf
    a, b = metric.alpha, metric.beta
    ea, eb = (a, b) if b > 0 else (a, a * w)
    return ea * fs.makespan + eb * fs.travel, fs.cost


def moves(
    model: WholeModel, near: list[list[int]], routes: Routes, string: int
) -> Iterator[Routes]:
    """Every neighbour of ``routes`` in the local search's neighbourhood, in its order."""
    el = model.eligible
    where = {x: (r, t) for r, rt in enumerate(routes) for t, x in enumerate(rt)}
    for u in sorted(where):
        yield from _moves_of(model, near, routes, string, u, where, el)


def _moves_of(
    model: WholeModel,
    near: list[list[int]],
    routes: Routes,
    string: int,
    u: int,
    where: dict[int, tuple[int, int]],
    el: np.ndarray,
) -> Iterator[Routes]:
    a, i = where[u]
    for v in near[u]:
        if v not in where:
            continue
        b, j = where[v]
        for L in range(1, string + 1):
            if i + L > len(routes[a]):
                break
            piece = routes[a][i : i + L]
            if v in piece or not el[piece[-1], b]:
                break
            for rev in (False, True) if L > 1 else (False,):
                moved = piece[::-1] if rev else piece
                for p in (j + 1, j):
                    if a == b and i <= p <= i + L:
                        continue
                    new = [list(rt) for rt in routes]
                    if a == b:
                        rest = routes[a][:i] + routes[a][i + L :]
                        q = p if p < i else p - L
                        new[a] = rest[:q] + moved + rest[q:]
                    else:
                        new[a] = routes[a][:i] + routes[a][i + L :]
                        new[b] = routes[b][:p] + moved + routes[b][p:]
                    yield new
        if el[u, b] and el[v, a]:
            new = [list(rt) for rt in routes]
            new[a][i], new[b][j] = v, u
            yield new
        if a == b:
            lo, hi = (i + 1, j) if i < j else (j + 1, i)
            if hi > lo:
                new = [list(rt) for rt in routes]
                new[a][lo : hi + 1] = routes[a][lo : hi + 1][::-1]
                yield new
    for b in range(model.n_robots):
        if not el[u, b] or (a == b and i == 0):
            continue
        new = [list(rt) for rt in routes]
        new[a] = routes[a][:i] + routes[a][i + 1 :]
        new[b] = [u, *new[b]]
        yield new


class ReferenceWholeSearch:
    """The plain-Python twin of :class:`grammps.planner.whole.WholeSearch` (same methods)."""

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
        self.near = neighbours(model, self.params.neighbours)
        self._routes: Routes = [[] for _ in range(model.n_robots)]
        self._active: set[int] = set()
        self._e = (0.0, 0.0)

    def _eval(self, routes: Routes) -> tuple[float, float]:
        return energy(self.model, self.metric, routes, self._active, self.params.sum_weight)

    def set_routes(self, routes: Sequence[Sequence[int]]) -> float:
        self._routes = [list(rt) for rt in routes]
        self._active = {x for rt in routes for x in rt}
        self._e = self._eval(self._routes)
        return self._e[0]

    def routes(self) -> Routes:
        return [list(rt) for rt in self._routes]

    @property
    def energy(self) -> float:
        return self._e[0]

    @property
    def cost(self) -> float:
        return self._e[1]

    def evaluate(self) -> float:
        self._e = self._eval(self._routes)
        return self._e[0]

    def _better(self, e: float, e0: float) -> bool:
        return e < e0 - 1e-12 * (1.0 + abs(e0))

    def local_search(self, max_moves: int | None = None, *, sweep: bool = True) -> int:
        count = 0
        improved = True
        while improved and (max_moves is None or count < max_moves):
            improved = False
            for new in moves(self.model, self.near, self._routes, self.params.string):
                e = self._eval(new)
                if self._better(e[0], self._e[0]):
                    self._routes, self._e = new, e
                    count += 1
                    improved = True
                    break
        return count

    def remove(self, visits: Sequence[int], *, deactivate: bool = False) -> None:
        gone = set(visits)
        self._routes = [[x for x in rt if x not in gone] for rt in self._routes]
        if deactivate:
            self._active -= gone
        self.evaluate()

    def insert(self, visits: Sequence[int]) -> bool:
        ok = True
        for x in visits:
            self._active.add(x)
            best: tuple[float, Routes] | None = None
            for b in range(self.model.n_robots):
                if not self.model.eligible[x, b]:
                    continue
                for p in range(len(self._routes[b]) + 1):
                    new = [list(rt) for rt in self._routes]
                    new[b].insert(p, x)
                    e = self._eval(new)[0]
                    if best is None or e < best[0]:
                        best = (e, new)
            assert best is not None
            ok = ok and math.isfinite(best[0])
            self._routes = best[1]
            self.evaluate()
        return ok

    def switch(self, off: Sequence[int], on: Sequence[int], max_moves: int | None = None) -> bool:
        before, active, e0 = self.routes(), set(self._active), self._e
        self.remove(off, deactivate=True)
        self.insert(on)
        self.local_search(max_moves)
        if self._better(self._e[0], e0[0]):
            return True
        self._routes, self._active, self._e = before, active, e0
        return False


def improving_move(
    model: WholeModel, metric: Metric, routes: Routes, params: WholeParams | None = None
) -> Routes | None:
    """A neighbour of ``routes`` with a lower energy, if there is one (the oracle)."""
    prm = params or WholeParams()
    active = {x for rt in routes for x in rt}
    e0 = energy(model, metric, routes, active, prm.sum_weight)[0]
    near = neighbours(model, prm.neighbours)
    for new in moves(model, near, routes, prm.string):
        e = energy(model, metric, new, active, prm.sum_weight)[0]
        if e < e0 - 1e-12 * (1.0 + abs(e0)):
            return new
    return None
