"""The grammar compiler: a mission into plannable form.

It follows the paper's three steps, on the reduced mission (:mod:`grammps.mission.reduce`):

1. *Break down what is not plannable*: reduce every task to atomic visits ``r(g)``.
2. *Break down and resolve conjunctions with robot conflicts*: the parts of an ``&`` are
   grouped by shared robots. A group whose parts are only visits, choices of robot for one
   goal, ``&`` and ``->`` becomes a component; any other ``|`` inside a group (a choice of goal,
   a choice of robot for a whole sequence) is lifted out of the ``&`` by distribution,
   ``X[A | B] ≡ X[A] | X[B]``, and the branches are compiled again.
3. *Recombine compatible parts into components as large as possible*: a group of visits with
   fixed robots becomes one component per robot (go, route, TSP, or a TSP with precedences),
   with explicit edges for the orders between robots that the tree cannot state; a group with
   choices of robot becomes one MTSP (or a constrained MTSP when slots have different robot
   sets or precedences); consecutive parts of a ``->`` on the same single robot merge into one
   route or ordered TSP; a ``|`` of visits of one robot is a choice of goal, of one goal by
   several robots a choice of robot.

Every rewrite is an identity of the spec's meaning, so the optimum is preserved; the property
tests check it against the reference evaluator.

>>> from grammps.mission.ast import And, Goal, Robot, Task
>>> p = compile_mission(Task(Robot("R1"), And((Goal("G1"), Goal("G2"), Goal("G3")))))
>>> [c.kind.value for c in p.components]
['tsp']
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

from grammps.mission.ast import And, Goal, Mission, Or, Robot, Task, Then, make, robots_of
from grammps.mission.plannable import (
    Component,
    Edge,
    Kind,
    PAnd,
    Plannable,
    PNode,
    POr,
    PThen,
    Slot,
)
from grammps.mission.reduce import is_visit, reduce_mission

__all__ = ["compile_mission", "is_plannable"]


@dataclass(eq=False)
class _Proto:
    """A component under construction (identity matters; ids are given at the end)."""

    kind: Kind
    slots: list[Slot]
    before: list[tuple[int, int]] = field(default_factory=list)


@dataclass(frozen=True)
class _And:
    parts: tuple[_Node, ...]
    edges: tuple[tuple[tuple[_Proto, int], tuple[_Proto, int]], ...] = ()


@dataclass(frozen=True)
class _Or:
    parts: tuple[_Node, ...]


@dataclass(frozen=True)
class _Then:
    parts: tuple[_Node, ...]


_Node = _Proto | _And | _Or | _Then


def _visit(e: Mission) -> tuple[str, str]:
    assert isinstance(e, Task) and isinstance(e.robots, Robot) and isinstance(e.goals, Goal)
    return e.robots.name, e.goals.name


def _is_robot_choice(e: Mission) -> bool:
    """An ``|`` of visits of one goal by distinct robots: one slot of an MTSP."""
    if not (isinstance(e, Or) and all(is_visit(p) for p in e.parts)):
        return False
    vs = [_visit(p) for p in e.parts]  # type: ignore[arg-type]
    return len({g for _, g in vs}) == 1 and len({r for r, _ in vs}) == len(vs)


def _closure(n: int, pairs: Sequence[tuple[int, int]]) -> set[tuple[int, int]]:
    reach = [set() for _ in range(n)]  # type: list[set[int]]
    for a, b in pairs:
        reach[a].add(b)
    changed = True
    while changed:
        changed = False
        for a in range(n):
            extra = set().union(*(reach[b] for b in reach[a])) - reach[a] if reach[a] else set()
            if extra:
                reach[a] |= extra
                changed = True
    return {(a, b) for a in range(n) for b in reach[a]}


def _single_robot_proto(
    slots: list[Slot], before: set[tuple[int, int]]
) -> tuple[_Proto, list[int]]:
    """go / route / tsp / ordered_tsp for slots of one fixed robot.

    Also returns where each given slot ended up (a route lists its slots in route order).
    """
    n = len(slots)
    same = list(range(n))
    if n == 1:
        return _Proto(Kind.GO, slots), same
    if not before:
        return _Proto(Kind.TSP, slots), same
    closure = _closure(n, sorted(before))
    if len(closure) == n * (n - 1) // 2 and all((b, a) not in closure for a, b in closure):
        # a total order: a route, slots in that order (the first precedes all n - 1 others)
        rank = sorted(range(n), key=lambda i: sum(1 for a, _ in closure if a == i), reverse=True)
        pos = [0] * n
        for k, i in enumerate(rank):
            pos[i] = k
        chain = [slots[i] for i in rank]
        return _Proto(Kind.ROUTE, chain, [(i, i + 1) for i in range(n - 1)]), pos
    return _Proto(Kind.ORDERED_TSP, slots, sorted(before)), same


class _Compiler:
    def node(self, e: Mission) -> _Node:
        if isinstance(e, Task):
            r, g = _visit(e)
            return _Proto(Kind.GO, [Slot(g, (r,))])
        if isinstance(e, Or):
            return self._or(e)
        if isinstance(e, Then):
            return self._then(e)
        assert isinstance(e, And)
        return self._and(e)

    # -- |
    def _or(self, e: Or) -> _Node:
        by_robot: dict[str, list[str]] = {}
        rest: list[Mission] = []
        for p in e.parts:
            if is_visit(p):
                r, g = _visit(p)  # type: ignore[arg-type]
                by_robot.setdefault(r, []).append(g)
            else:
                rest.append(p)  # type: ignore[arg-type]
        out: list[_Node] = []
        singles: dict[str, list[str]] = {}
        for r, gs in by_robot.items():
            if len(gs) > 1:
                out.append(_Proto(Kind.CHOOSE_GOAL, [Slot(g, (r,)) for g in gs]))
            else:
                singles.setdefault(gs[0], []).append(r)
        for g, rs in singles.items():
            kind = Kind.CHOOSE_ROBOT if len(rs) > 1 else Kind.GO
            out.append(_Proto(kind, [Slot(g, tuple(rs))]))
        out.extend(self.node(p) for p in rest)
        if len(out) == 1:
            return out[0]
        flat: list[_Node] = []
        for n in out:
            flat.extend(n.parts if isinstance(n, _Or) else [n])
        return _Or(tuple(flat))

    # -- ->
    def _then(self, e: Then) -> _Node:
        parts: list[_Node] = []
        for p in e.parts:
            n = self.node(p)  # type: ignore[arg-type]
            parts.extend(n.parts if isinstance(n, _Then) else [n])
        merged: list[_Node] = []
        for n in parts:
            prev = merged[-1] if merged else None
            if (
                isinstance(prev, _Proto)
                and isinstance(n, _Proto)
                and _fixed_single(prev) is not None
                and _fixed_single(prev) == _fixed_single(n)
            ):
                k = len(prev.slots)
                slots = prev.slots + n.slots
                before = set(prev.before) | {(a + k, b + k) for a, b in n.before}
                before |= {(a, b + k) for a in range(k) for b in range(len(n.slots))}
                merged[-1] = _single_robot_proto(slots, before)[0]
            else:
                merged.append(n)
        return merged[0] if len(merged) == 1 else _Then(tuple(merged))

    # -- &
    def _and(self, e: And) -> _Node:
        parts = list(e.parts)
        robot_sets = [set(robots_of(p)) for p in parts]
        # union-find over parts sharing a robot
        parent = list(range(len(parts)))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i in range(len(parts)):
            for j in range(i):
                if robot_sets[i] & robot_sets[j]:
                    parent[find(i)] = find(j)
        groups: dict[int, list[Mission]] = {}
        for i, p in enumerate(parts):
            groups.setdefault(find(i), []).append(p)  # type: ignore[arg-type]
        out: list[_Node] = []
        for g in groups.values():
            out.append(self.node(g[0]) if len(g) == 1 else self._group(g))
        return _and_node(out)

    def _group(self, parts: list[Mission]) -> _Node:
        """Parts of an ``&`` that (transitively) share robots."""
        gathered = _gather(make(And, parts))  # type: ignore[arg-type]
        if gathered is None:
            for i, p in enumerate(parts):
                alts = _split_first_or(p)
                if alts is not None:
                    branches = [make(And, [*parts[:i], a, *parts[i + 1 :]]) for a in alts]
                    return self.node(make(Or, branches))  # type: ignore[arg-type]
            raise AssertionError("a group that neither gathers nor splits")  # pragma: no cover
        slots, before = gathered
        if all(len(s.robots) == 1 for s in slots):
            return self._split_fixed(slots, before)
        robot_set = set(slots[0].robots)
        if not before and all(set(s.robots) == robot_set for s in slots):
            return _Proto(Kind.MTSP, slots)
        return _Proto(Kind.CONSTRAINED_MTSP, slots, sorted(before))

    def _split_fixed(self, slots: list[Slot], before: set[tuple[int, int]]) -> _Node:
        """Slots with fixed robots: one component per robot, edges for cross-robot orders."""
        closure = _closure(len(slots), sorted(before))
        by_robot: dict[str, list[int]] = {}
        for i, s in enumerate(slots):
            by_robot.setdefault(s.robots[0], []).append(i)
        where: dict[int, tuple[_Proto, int]] = {}
        protos: list[_Node] = []
        for idx in by_robot.values():
            local = {i: k for k, i in enumerate(idx)}
            own = {(local[a], local[b]) for a, b in closure if a in local and b in local}
            proto, order = _single_robot_proto([slots[i] for i in idx], own)
            for k, i in enumerate(idx):
                where[i] = (proto, order[k])
            protos.append(proto)
        edges = tuple(
            (where[a], where[b]) for a, b in sorted(before) if slots[a].robots != slots[b].robots
        )
        if len(protos) == 1:
            return protos[0]
        return _And(tuple(protos), edges)


def _fixed_single(p: _Proto) -> str | None:
    """The robot of a component that visits every slot with one fixed robot, else None."""
    if p.kind in (Kind.GO, Kind.ROUTE, Kind.TSP, Kind.ORDERED_TSP):
        return p.slots[0].robots[0]
    return None


def _and_node(parts: list[_Node]) -> _Node:
    flat: list[_Node] = []
    edges: list[tuple[tuple[_Proto, int], tuple[_Proto, int]]] = []
    for n in parts:
        if isinstance(n, _And):
            flat.extend(n.parts)
            edges.extend(n.edges)
        else:
            flat.append(n)
    return flat[0] if len(flat) == 1 else _And(tuple(flat), tuple(edges))


def _gather(e: Mission) -> tuple[list[Slot], set[tuple[int, int]]] | None:
    """Slots and precedences of a tree of visits, robot choices, ``&`` and ``->``."""
    if is_visit(e):
        r, g = _visit(e)
        return [Slot(g, (r,))], set()
    if _is_robot_choice(e):
        vs = [_visit(p) for p in e.parts]  # type: ignore[union-attr,arg-type]
        return [Slot(vs[0][1], tuple(r for r, _ in vs))], set()
    if isinstance(e, And | Then):
        slots: list[Slot] = []
        before: set[tuple[int, int]] = set()
        ranges: list[range] = []
        for p in e.parts:
            sub = _gather(p)  # type: ignore[arg-type]
            if sub is None:
                return None
            k = len(slots)
            slots.extend(sub[0])
            before |= {(a + k, b + k) for a, b in sub[1]}
            ranges.append(range(k, len(slots)))
        if isinstance(e, Then):
            for ra, rb in itertools.pairwise(ranges):
                before |= {(a, b) for a in ra for b in rb}
        return slots, before
    return None


def _split_first_or(e: Mission) -> list[Mission] | None:
    """``X[A | B]`` as ``[X[A], X[B]]`` for the first non-slot ``|`` in ``e``, else None."""
    if isinstance(e, Or):
        return None if _is_robot_choice(e) else list(e.parts)  # type: ignore[arg-type]
    if isinstance(e, And | Then):
        for i, p in enumerate(e.parts):
            alts = _split_first_or(p)  # type: ignore[arg-type]
            if alts is not None:
                ps = list(e.parts)
                return [make(type(e), [*ps[:i], a, *ps[i + 1 :]]) for a in alts]  # type: ignore[misc]
    return None


def _finish(root: _Node) -> Plannable:
    comps: list[Component] = []
    ids: dict[int, int] = {}

    def conv(n: _Node) -> PNode:
        if isinstance(n, _Proto):
            c = Component(len(comps), n.kind, tuple(n.slots), tuple(n.before))
            ids[id(n)] = c.id
            comps.append(c)
            return c
        kids = tuple(conv(p) for p in n.parts)
        if isinstance(n, _And):
            edges = tuple(Edge((ids[id(a[0])], a[1]), (ids[id(b[0])], b[1])) for a, b in n.edges)
            return PAnd(kids, edges)
        return (POr if isinstance(n, _Or) else PThen)(kids)

    return Plannable(conv(root), tuple(comps))


def compile_mission(mission: Mission) -> Plannable:
    """Compile a mission into plannable form (see the module docstring)."""
    return _finish(_Compiler().node(reduce_mission(mission)))


def is_plannable(p: Plannable) -> bool:
    """Check the plannable form's invariants: no two parts of an ``&`` share a robot, every
    component is well formed for its kind, every edge joins slots of that ``&``'s parts."""

    def robots(n: PNode) -> set[str]:
        if isinstance(n, Component):
            return set(n.robots)
        return set().union(*(robots(q) for q in n.parts))

    def comp_ids(n: PNode) -> set[int]:
        if isinstance(n, Component):
            return {n.id}
        return set().union(*(comp_ids(q) for q in n.parts))

    for c in p.components:
        if not _component_ok(c):
            return False
    for n in p.walk():
        if isinstance(n, Component):
            continue
        if len(n.parts) < 2:
            return False
        if isinstance(n, PAnd):
            seen: set[str] = set()
            for q in n.parts:
                rs = robots(q)
                if rs & seen:
                    return False
                seen |= rs
            inside = comp_ids(n)
            for e in n.edges:
                for cid, si in (e.before, e.after):
                    if cid not in inside or not 0 <= si < len(p.components[cid].slots):
                        return False
    return True


def _component_ok(c: Component) -> bool:
    n = len(c.slots)
    if n == 0 or any(not (0 <= a < n and 0 <= b < n and a != b) for a, b in c.before):
        return False
    one_robot = len(c.robots) == 1 and all(len(s.robots) == 1 for s in c.slots)
    match c.kind:
        case Kind.GO:
            return n == 1 and one_robot
        case Kind.CHOOSE_GOAL:
            return n >= 2 and one_robot and not c.before
        case Kind.CHOOSE_ROBOT:
            return n == 1 and len(c.slots[0].robots) >= 2
        case Kind.ROUTE:
            return one_robot and list(c.before) == [(i, i + 1) for i in range(n - 1)]
        case Kind.TSP:
            return n >= 2 and one_robot and not c.before
        case Kind.ORDERED_TSP:
            return n >= 2 and one_robot
        case Kind.MTSP:
            rs = set(c.slots[0].robots)
            return len(rs) >= 2 and not c.before and all(set(s.robots) == rs for s in c.slots)
        case Kind.CONSTRAINED_MTSP:
            return len(c.robots) >= 2
