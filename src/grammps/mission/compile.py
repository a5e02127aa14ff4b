"""The grammar compiler: a mission into plannable form.

It follows the paper's three steps, on the reduced mission (:mod:`grammps.mission.reduce`):

1. *Break down what is not plannable*: reduce every task to atomic visits ``r(g)``.
2. *Break down and resolve conjunctions with robot conflicts*: the parts of an ``&`` are
   grouped by shared robots, and each group is gathered into slots (a goal and the robots that
   may visit it), precedences between slots, and *choice groups*. A ``|`` inside a group is
   not distributed out of the ``&`` (``X[A | B] ≡ X[A] | X[B]`` would multiply the mission's
   size by the number of choices): it stays a choice inside the component, one option per
   branch, exactly one option visited. Only a ``|`` nested inside a branch of another ``|`` is
   expanded, locally (``(A -> (B | C)) | D ≡ (A -> B) | (A -> C) | D``), into at most
   :data:`MAX_ALTERNATIVES` options; beyond that, that ``|`` alone is distributed out of the
   conjunction, within a budget of :data:`MAX_BRANCHES` branches for the whole mission, and a
   mission that needs more is refused (:class:`MissionTooLargeError`, bad input) rather than
   enumerated.
3. *Recombine compatible parts into components as large as possible*: a group of visits with
   fixed robots becomes one component per robot (go, route, TSP, a TSP with precedences, a
   GTSP when it has choices), with explicit edges for the orders between robots that the tree
   cannot state; a group with choices of robot becomes one MTSP (or a constrained MTSP when
   slots have different robot sets or precedences), or a GMTSP when it has choice groups;
   consecutive parts of a ``->`` on the same single robot merge into one route, ordered TSP or
   GTSP; a ``|`` of visits of one robot is a choice of goal, of one goal by several robots a
   choice of robot.

Precedences are stated minimally: ``A -> B`` orders the last visits of A (those nothing in A
follows) before the first visits of B, never every pair, and nothing is closed transitively
except where a robot's own order runs through another robot's visits (then the robot's
component gets the implied order, as its Hasse diagram). Every step is linear in the size of
the mission and of its plannable form.

Every rewrite is an identity of the language's meaning (docs/mission-language.md), so the
optimum is preserved; the property tests check it against the reference evaluator.

>>> from grammps.mission.ast import And, Goal, Or, Robot, Task
>>> p = compile_mission(Task(Robot("R1"), And((Goal("G1"), Goal("G2"), Goal("G3")))))
>>> [c.kind.value for c in p.components]
['tsp']
>>> choice = Or((Goal("G1"), Goal("G2")))
>>> p = compile_mission(And((Task(Robot("R1"), choice), Task(Robot("R1"), Goal("G3")))))
>>> [(c.kind.value, c.text()) for c in p.components]
[('gtsp', 'R1((G1 | G2) & G3)')]
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from grammps.errors import InputError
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
from grammps.mission.printer import format_mission
from grammps.mission.reduce import is_visit, reduce_mission

__all__ = [
    "MAX_ALTERNATIVES",
    "MAX_BRANCHES",
    "MissionTooLargeError",
    "compile_mission",
    "is_plannable",
]

#: Most options one ``|`` inside a conjunction with shared robots may expand into, when
#: choices are nested inside its branches (each combination of the inner choices is an option).
MAX_ALTERNATIVES = 256

#: Beyond that, such a ``|`` is distributed out of its conjunction instead
#: (``(A | B) & C ≡ (A & C) | (B & C)``), as long as the whole mission's form keeps at most this
#: many branches from distributions.
MAX_BRANCHES = 64

_Pair = tuple[int, int]
_Groups = list[list[list[int]]]


class MissionTooLargeError(InputError):
    """A mission whose plannable form would exceed a size limit (exit status 2)."""


class _TooManyOptions(Exception):
    """A ``|`` (``where``) whose nested choices expand into too many options."""

    def __init__(self, where: Or) -> None:
        super().__init__("too many options")
        self.where = where


def _too_large(where: Or) -> MissionTooLargeError:
    text = format_mission(where)
    if len(text) > 80:
        text = text[:77] + "..."
    spans = [t.span for t in _tasks(where) if t.span is not None]
    at = f" (from line {spans[0].line}, column {spans[0].column})" if spans else ""
    return MissionTooLargeError(
        f"the mission is too large to plan: a choice between {len(where.parts)} branches{at}, "
        f"{text!r}, shares robots with other parts of a conjunction and nests further choices, "
        f"which would make more than {MAX_ALTERNATIVES} options (or, distributed out of the "
        f"conjunction, more than {MAX_BRANCHES} branches); state the nested choices at the top "
        f"level of the mission, or split the conjunction"
    )


def _tasks(e: Mission) -> list[Task]:
    """The tasks of ``e``, left to right."""
    out: list[Task] = []
    stack: list[Mission] = [e]
    while stack:
        n = stack.pop()
        if isinstance(n, Task):
            out.append(n)
        else:
            stack.extend(reversed(n.parts))  # type: ignore[arg-type]
    return out


def _substitute(e: Mission, target: Or, by: Mission) -> Mission:
    """``e`` with the node ``target`` (by identity) replaced by ``by``."""
    if e is target:
        return by
    if isinstance(e, And | Or | Then):
        parts = [_substitute(p, target, by) for p in e.parts]  # type: ignore[arg-type]
        if all(a is b for a, b in zip(parts, e.parts, strict=True)):
            return e
        return make(type(e), parts)  # type: ignore[return-value]
    return e


@dataclass(eq=False)
class _Proto:
    """A component under construction (identity matters; ids are given at the end)."""

    kind: Kind
    slots: list[Slot]
    before: list[_Pair] = field(default_factory=list)
    groups: _Groups = field(default_factory=list)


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

#: kinds whose every slot is visited by one fixed robot
_ONE_ROBOT = (Kind.GO, Kind.ROUTE, Kind.TSP, Kind.ORDERED_TSP, Kind.CHOOSE_GOAL, Kind.GTSP)


def _visit(e: Mission) -> tuple[str, str]:
    assert isinstance(e, Task) and isinstance(e.robots, Robot) and isinstance(e.goals, Goal)
    return e.robots.name, e.goals.name


# -- gathering a group of visits: slots, precedences, choice groups --------------------------


@dataclass
class _Form:
    """Slots, precedences between them and choice groups, built by appending."""

    slots: list[Slot] = field(default_factory=list)
    before: list[_Pair] = field(default_factory=list)
    groups: _Groups = field(default_factory=list)

    def absorb(self, other: _Form) -> int:
        """Append ``other`` (without its groups); return the offset of its slots."""
        k = len(self.slots)
        self.slots.extend(other.slots)
        self.before.extend((a + k, b + k) for a, b in other.before)
        return k


@dataclass
class _Alt:
    """One option of a choice: a form without choice groups, and its first and last visits."""

    form: _Form
    sources: list[int]
    sinks: list[int]


def _gather(e: Mission, f: _Form) -> tuple[list[int], list[int]]:
    """Append the visits of ``e`` to ``f``; return its first and last visits (sources and
    sinks of its precedences)."""
    if isinstance(e, Task):
        r, g = _visit(e)
        f.slots.append(Slot(g, (r,)))
        i = len(f.slots) - 1
        return [i], [i]
    if isinstance(e, And):
        src: list[int] = []
        snk: list[int] = []
        for p in e.parts:
            a, b = _gather(p, f)  # type: ignore[arg-type]
            src.extend(a)
            snk.extend(b)
        return src, snk
    if isinstance(e, Then):
        first: list[int] = []
        prev: list[int] | None = None
        for p in e.parts:
            a, b = _gather(p, f)  # type: ignore[arg-type]
            if prev is None:
                first = a
            else:
                f.before.extend((x, y) for x in prev for y in a)
            prev = b
        assert prev is not None
        return first, prev
    assert isinstance(e, Or)
    return _gather_or(e, f)


def _gather_or(e: Or, f: _Form) -> tuple[list[int], list[int]]:
    alts: list[_Alt] = []
    for p in e.parts:
        sub = _Form()
        src, snk = _gather(p, sub)  # type: ignore[arg-type]
        alts.extend(_expand(sub, src, snk, MAX_ALTERNATIVES - len(alts), e))
    # options of a single visit to the same goal are one option: a choice of robot
    merged: list[_Alt] = []
    by_goal: dict[str, int] = {}
    for a in alts:
        if len(a.form.slots) != 1:
            merged.append(a)
            continue
        s = a.form.slots[0]
        k = by_goal.get(s.goal)
        if k is None:
            by_goal[s.goal] = len(merged)
            merged.append(a)
        else:
            t = merged[k].form.slots[0]
            merged[k].form.slots[0] = Slot(t.goal, tuple(dict.fromkeys(t.robots + s.robots)))
    sources: list[int] = []
    sinks: list[int] = []
    options: list[list[int]] = []
    for a in merged:
        k = f.absorb(a.form)
        options.append(list(range(k, len(f.slots))))
        sources.extend(i + k for i in a.sources)
        sinks.extend(i + k for i in a.sinks)
    if len(options) > 1:
        f.groups.append(options)
    return sources, sinks


def _expand(sub: _Form, src: list[int], snk: list[int], room: int, where: Or) -> list[_Alt]:
    """The options a branch of an ``|`` stands for: itself, or, when it holds choices, one
    option per combination of them (at most ``room``)."""
    if not sub.groups:
        return [_Alt(sub, src, snk)]
    count = math.prod(len(grp) for grp in sub.groups)
    if count > room:
        raise _TooManyOptions(where)
    in_group = {i for grp in sub.groups for opt in grp for i in opt}
    fixed = [i for i in range(len(sub.slots)) if i not in in_group]
    out = []
    for combo in itertools.product(*sub.groups):
        keep = sorted(fixed + [i for opt in combo for i in opt])
        new = {i: k for k, i in enumerate(keep)}
        form = _Form(
            [sub.slots[i] for i in keep],
            [(new[a], new[b]) for a, b in sub.before if a in new and b in new],
        )
        out.append(_Alt(form, [new[i] for i in src if i in new], [new[i] for i in snk if i in new]))
    return out


# -- orders ------------------------------------------------------------------------------------


def _total_order(n: int, before: Sequence[_Pair]) -> list[int] | None:
    """The slots in order when ``before`` orders them totally, else None (linear)."""
    indeg = [0] * n
    succ: list[list[int]] = [[] for _ in range(n)]
    for a, b in before:
        succ[a].append(b)
        indeg[b] += 1
    ready = [i for i in range(n) if indeg[i] == 0]
    order: list[int] = []
    while ready:
        if len(ready) > 1:
            return None
        v = ready.pop()
        order.append(v)
        for w in succ[v]:
            indeg[w] -= 1
            if indeg[w] == 0:
                ready.append(w)
    return order if len(order) == n else None


def _topological(n: int, succ: list[list[int]]) -> list[int]:
    indeg = [0] * n
    for ss in succ:
        for b in ss:
            indeg[b] += 1
    ready = [i for i in range(n) if indeg[i] == 0]
    order: list[int] = []
    while ready:
        v = ready.pop()
        order.append(v)
        for w in succ[v]:
            indeg[w] -= 1
            if indeg[w] == 0:
                ready.append(w)
    assert len(order) == n, "precedences of a mission form no cycle"
    return order


def _own_covers(robot: list[int], before: Sequence[_Pair]) -> list[_Pair]:
    """The Hasse diagram of each robot's own order: pairs ``(a, b)`` of slots of one robot
    where ``b`` follows ``a`` (directly or through other robots' visits) with no visit of that
    robot in between.

    Reachability is kept as bitsets, in reverse topological order: ``reach[v]`` the slots after
    ``v``, ``later[v]`` those after ``v`` with a visit of their own robot before them.
    """
    n = len(robot)
    succ: list[list[int]] = [[] for _ in range(n)]
    for a, b in before:
        succ[a].append(b)
    own: dict[int, int] = {}
    for i, r in enumerate(robot):
        own[r] = own.get(r, 0) | 1 << i
    reach = [0] * n
    later = [0] * n
    out: list[_Pair] = []
    for v in reversed(_topological(n, succ)):
        a = 0
        b = 0
        for s in succ[v]:
            a |= reach[s] | 1 << s
            b |= later[s]
        mine = a & own[robot[v]]
        c = mine & ~b
        while c:
            low = c & -c
            out.append((v, low.bit_length() - 1))
            c ^= low
        reach[v] = a
        later[v] = b | mine
    return out


def _ends(n: int, before: Sequence[_Pair]) -> tuple[list[int], list[int]]:
    """Sources (no predecessor) and sinks (no successor) of ``n`` slots."""
    has_in = [False] * n
    has_out = [False] * n
    for a, b in before:
        has_out[a] = True
        has_in[b] = True
    return [i for i in range(n) if not has_in[i]], [i for i in range(n) if not has_out[i]]


def _dedupe(before: Sequence[_Pair]) -> list[_Pair]:
    return sorted(set(before))


# -- components --------------------------------------------------------------------------------


def _single_robot_proto(
    slots: list[Slot], before: list[_Pair], groups: _Groups
) -> tuple[_Proto, list[int]]:
    """go / route / tsp / ordered_tsp / choose_goal / gtsp for slots of one fixed robot.

    Also returns where each given slot ended up (a route lists its slots in route order).
    """
    n = len(slots)
    same = list(range(n))
    before = _dedupe(before)
    if groups:
        one = groups[0]
        if len(groups) == 1 and not before and len(one) == n and all(len(o) == 1 for o in one):
            first = [o[0] for o in one]
            where = [0] * n
            for k, i in enumerate(first):
                where[i] = k
            return _Proto(Kind.CHOOSE_GOAL, [slots[i] for i in first]), where
        return _Proto(Kind.GTSP, slots, before, groups), same
    if n == 1:
        return _Proto(Kind.GO, slots), same
    if not before:
        return _Proto(Kind.TSP, slots), same
    order = _total_order(n, before)
    if order is not None:
        pos = [0] * n
        for k, i in enumerate(order):
            pos[i] = k
        chain = [slots[i] for i in order]
        return _Proto(Kind.ROUTE, chain, [(i, i + 1) for i in range(n - 1)]), pos
    return _Proto(Kind.ORDERED_TSP, slots, before), same


def _proto_groups(p: _Proto) -> _Groups:
    if p.kind is Kind.CHOOSE_GOAL:
        return [[[i] for i in range(len(p.slots))]]
    return p.groups


def _fixed_single(p: _Proto) -> str | None:
    """The robot of a component that visits every slot with one fixed robot, else None."""
    if p.kind in _ONE_ROBOT:
        return p.slots[0].robots[0]
    return None


def _merge_run(run: list[_Proto]) -> _Proto:
    """Consecutive parts of a ``->``, all on one robot, as one component."""
    slots: list[Slot] = []
    before: list[_Pair] = []
    groups: _Groups = []
    prev: list[int] | None = None
    for p in run:
        k = len(slots)
        slots.extend(p.slots)
        before.extend((a + k, b + k) for a, b in p.before)
        groups.extend([[i + k for i in o] for o in grp] for grp in _proto_groups(p))
        src, snk = _ends(len(p.slots), p.before)
        if prev is not None:
            before.extend((x, y + k) for x in prev for y in src)
        prev = [i + k for i in snk]
    return _single_robot_proto(slots, before, groups)[0]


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


class _Compiler:
    def __init__(self) -> None:
        self.branches = 1  # branches the distributions so far have made of the mission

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
        run: list[_Proto] = []

        def flush() -> None:
            if run:
                merged.append(run[0] if len(run) == 1 else _merge_run(run))
                run.clear()

        for n in parts:
            r = _fixed_single(n) if isinstance(n, _Proto) else None
            if r is None:
                flush()
                merged.append(n)
                continue
            if run and _fixed_single(run[0]) != r:
                flush()
            run.append(n)  # type: ignore[arg-type]
        flush()
        return merged[0] if len(merged) == 1 else _Then(tuple(merged))

    # -- &
    def _and(self, e: And) -> _Node:
        parts = list(e.parts)
        parent = list(range(len(parts)))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        owner: dict[str, int] = {}
        for i, p in enumerate(parts):
            for r in robots_of(p):
                j = owner.setdefault(r, i)
                if j != i:
                    a, b = find(i), find(j)
                    if a != b:
                        parent[max(a, b)] = min(a, b)
        groups: dict[int, list[Mission]] = {}
        for i, p in enumerate(parts):
            groups.setdefault(find(i), []).append(p)  # type: ignore[arg-type]
        out: list[_Node] = []
        for g in groups.values():
            out.append(self.node(g[0]) if len(g) == 1 else self._group(g))
        return _and_node(out)

    def _group(self, parts: list[Mission]) -> _Node:
        """Parts of an ``&`` that (transitively) share robots."""
        f = _Form()
        try:
            for p in parts:
                _gather(p, f)
        except _TooManyOptions as t:
            return self._distribute(parts, t.where)
        slots, groups = f.slots, f.groups
        before = _dedupe(f.before)
        if all(len(s.robots) == 1 for s in slots):
            robot = [s.robots[0] for s in slots]
            if len(set(robot)) == 1:
                return _single_robot_proto(slots, before, groups)[0]
            in_group = {i for grp in groups for opt in grp for i in opt}
            local = all(len({robot[i] for opt in grp for i in opt}) == 1 for grp in groups)
            crossing = any(
                robot[a] != robot[b] and (a in in_group or b in in_group) for a, b in before
            )
            if local and not crossing:
                return self._split_fixed(slots, before, groups, robot)
        if groups:
            return _Proto(Kind.GMTSP, slots, before, groups)
        robot_set = set(slots[0].robots)
        if not before and all(set(s.robots) == robot_set for s in slots):
            return _Proto(Kind.MTSP, slots)
        return _Proto(Kind.CONSTRAINED_MTSP, slots, before)

    def _distribute(self, parts: list[Mission], where: Or) -> _Node:
        """``X[A | B] ≡ X[A] | X[B]`` for the one ``|`` whose options would be too many,
        within the mission's budget of branches."""
        k = len(where.parts)
        if self.branches * k > MAX_BRANCHES:
            raise _too_large(where)
        self.branches *= k
        whole = make(And, parts)
        branches = [_substitute(whole, where, alt) for alt in where.parts]  # type: ignore[arg-type]
        return self.node(make(Or, branches))  # type: ignore[arg-type]

    def _split_fixed(
        self, slots: list[Slot], before: list[_Pair], groups: _Groups, robot_names: list[str]
    ) -> _Node:
        """Slots with fixed robots: one component per robot, edges for cross-robot orders."""
        index = {r: k for k, r in enumerate(dict.fromkeys(robot_names))}
        robot = [index[r] for r in robot_names]
        crossing = [(a, b) for a, b in before if robot[a] != robot[b]]
        own = _own_covers(robot, before) if crossing else before
        by_robot: dict[int, list[int]] = {}
        for i, r in enumerate(robot):
            by_robot.setdefault(r, []).append(i)
        local = [0] * len(slots)
        for idx in by_robot.values():
            for k, i in enumerate(idx):
                local[i] = k
        own_pairs: dict[int, list[_Pair]] = {r: [] for r in by_robot}
        for a, b in own:
            own_pairs[robot[a]].append((local[a], local[b]))
        own_groups: dict[int, _Groups] = {r: [] for r in by_robot}
        for grp in groups:
            own_groups[robot[grp[0][0]]].append([[local[i] for i in o] for o in grp])
        where: dict[int, tuple[_Proto, int]] = {}
        protos: list[_Node] = []
        for r, idx in by_robot.items():
            proto, pos = _single_robot_proto([slots[i] for i in idx], own_pairs[r], own_groups[r])
            for k, i in enumerate(idx):
                where[i] = (proto, pos[k])
            protos.append(proto)
        edges = tuple((where[a], where[b]) for a, b in crossing)
        if len(protos) == 1:
            return protos[0]
        return _And(tuple(protos), edges)


def _finish(root: _Node) -> Plannable:
    comps: list[Component] = []
    ids: dict[int, int] = {}

    def conv(n: _Node) -> PNode:
        if isinstance(n, _Proto):
            groups = tuple(tuple(tuple(o) for o in grp) for grp in n.groups)
            c = Component(len(comps), n.kind, tuple(n.slots), tuple(n.before), groups)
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
    """Compile a mission into plannable form (see the module docstring).

    Raises :class:`MissionTooLargeError` when a choice nested inside another, in a
    conjunction with shared robots, would expand into more than :data:`MAX_ALTERNATIVES`
    options and distributing it out of the conjunction would make the form more than
    :data:`MAX_BRANCHES` branches.
    """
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


def _groups_ok(c: Component) -> bool:
    """Choice groups: at least two non-empty options each, every slot in at most one."""
    seen: set[int] = set()
    for grp in c.groups:
        if len(grp) < 2:
            return False
        for opt in grp:
            if not opt:
                return False
            for i in opt:
                if i in seen or not 0 <= i < len(c.slots):
                    return False
                seen.add(i)
    return True


def _component_ok(c: Component) -> bool:
    n = len(c.slots)
    if n == 0 or any(not (0 <= a < n and 0 <= b < n and a != b) for a, b in c.before):
        return False
    if not _groups_ok(c) or (bool(c.groups) != (c.kind in (Kind.GTSP, Kind.GMTSP))):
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
        case Kind.GTSP:
            return one_robot
        case Kind.GMTSP:
            return len(c.robots) >= 2
