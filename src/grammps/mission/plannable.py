"""The plannable form of a mission: a tree of ``&``, ``|``, ``->`` over components.

This is what the grammar compiler (:mod:`grammps.mission.compile`) produces and what the
mission planner (:mod:`grammps.planner`) searches.

A :class:`Component` is a small problem with a direct solution. It has *slots*: a slot is one
visit of a goal by one robot chosen from the slot's eligible robots. Every slot of a component
is visited, except in a ``choose_goal`` component, where exactly one slot is, and the slots of a
``gtsp`` / ``gmtsp`` component's *choice groups*: ``groups`` lists groups of *options*, each
option a tuple of slot indices; exactly one option of each group is visited (all of its slots),
the others not at all. A slot is in at most one group; the slots in no group are always visited.
``before`` lists precedences between slots of the same component, ``(i, j)``: slot ``i``
completes before slot ``j`` does (waits included, as in the timeline of
docs/mission-language.md), whenever both are visited. The compiler states precedences
minimally (not their transitive closure): a pair ``(i, j)`` may stand for ``i`` before
everything after ``j``.

===================  =======================================  ================================
kind                 form                                      slots / before
===================  =======================================  ================================
``go``               ``r(g)``                                  one slot, one robot
``choose_goal``      ``r(g1 | … | gn)``                        one of the slots, all robot r
``choose_robot``     ``(r1 | … | rm)(g)``                      one slot, robots r1…rm
``route``            ``r(g1 -> … -> gn)``                      chain ``(0,1), (1,2), …``
``tsp``              ``r(g1 & … & gn)``                        no precedences
``ordered_tsp``      a TSP with some precedences               a partial order
``mtsp``             ``(r1 | … | rm)(g1 & … & gn)``            all slots eligible for all robots
``constrained_mtsp`` an MTSP with per-slot robot sets and/or   any
                     precedences
``gtsp``             ``r(g1 | g2) & r(g3 | g4) & …``           choice groups, all robot r
``gmtsp``            a GTSP over several robots (per-slot     choice groups, any robot sets
                     robot sets, options of several visits)
===================  =======================================  ================================

In a ``gtsp`` or ``gmtsp`` a precedence that involves a slot of a choice group holds for the
whole group: if a slot of one option must precede ``j``, so must a slot of every other option
(the compiler only produces such precedences, from ``->`` around the choice).

The tree: :class:`PAnd` (parts never share a robot), :class:`POr` (one part is chosen),
:class:`PThen` (every visit of a part completes before any visit of the next). Where the tree
cannot say an order exactly (the "N shape" of docs/mission-language.md), a :class:`PAnd`
carries explicit :class:`Edge` s between slots of its components.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, TypeAlias

__all__ = [
    "Component",
    "Edge",
    "Groups",
    "Kind",
    "PAnd",
    "PNode",
    "POr",
    "PThen",
    "Plannable",
    "Slot",
    "SlotRef",
]


class Kind(StrEnum):
    """The kinds of component."""

    GO = "go"
    CHOOSE_GOAL = "choose_goal"
    CHOOSE_ROBOT = "choose_robot"
    ROUTE = "route"
    TSP = "tsp"
    ORDERED_TSP = "ordered_tsp"
    MTSP = "mtsp"
    CONSTRAINED_MTSP = "constrained_mtsp"
    GTSP = "gtsp"
    GMTSP = "gmtsp"


#: choice groups: groups of options, an option a tuple of slot indices
Groups: TypeAlias = tuple[tuple[tuple[int, ...], ...], ...]


@dataclass(frozen=True)
class Slot:
    """One visit of ``goal`` by one of ``robots``."""

    goal: str
    robots: tuple[str, ...]

    def __post_init__(self) -> None:
        if not self.robots:
            raise ValueError("a slot needs at least one eligible robot")


#: (component id, slot index)
SlotRef: TypeAlias = tuple[int, int]


@dataclass(frozen=True)
class Component:
    """A leaf of the plannable form; see the module docstring for the kinds."""

    id: int
    kind: Kind
    slots: tuple[Slot, ...]
    before: tuple[tuple[int, int], ...] = ()
    groups: Groups = ()

    @property
    def robots(self) -> tuple[str, ...]:
        """Every robot that may take part, in order of first appearance."""
        return tuple(dict.fromkeys(r for s in self.slots for r in s.robots))

    @property
    def goals(self) -> tuple[str, ...]:
        """The goals of the slots, in slot order (repeats kept)."""
        return tuple(s.goal for s in self.slots)

    @property
    def one_of(self) -> bool:
        """True when exactly one slot is visited (``choose_goal``).

        Otherwise every slot is visited, except those of the options not taken in
        :attr:`groups`.
        """
        return self.kind is Kind.CHOOSE_GOAL

    def group_of(self) -> dict[int, tuple[int, int]]:
        """``slot -> (group, option)`` for the slots of :attr:`groups` (the others are always
        visited)."""
        return {i: (k, o) for k, grp in enumerate(self.groups) for o, opt in enumerate(grp)
                for i in opt}  # fmt: skip

    def text(self) -> str:
        """The component in mission syntax, precedences that the syntax cannot say appended.

        >>> Component(0, Kind.MTSP, (Slot("G1", ("R1", "R2")), Slot("G2", ("R1", "R2")))).text()
        '(R1 | R2)(G1 & G2)'
        >>> s = tuple(Slot(f"G{i}", ("R1",)) for i in range(1, 5))
        >>> Component(0, Kind.GTSP, s, groups=(((0,), (1,)), ((2,), (3,)))).text()
        'R1((G1 | G2) & (G3 | G4))'
        """

        def team(rs: tuple[str, ...]) -> str:
            return rs[0] if len(rs) == 1 else "(" + " | ".join(rs) + ")"

        names = [s.goal for s in self.slots]
        counts: dict[str, int] = {}
        for g in names:
            counts[g] = counts.get(g, 0) + 1
        label = [
            f"{g}#{i}" if counts[g] > 1 else g for i, g in enumerate(names)
        ]  # repeated goals are told apart by slot index
        first = self.slots[0].robots
        same = all(s.robots == first for s in self.slots)
        if self.kind is Kind.ROUTE:
            return f"{team(first)}({' -> '.join(names)})"
        if self.groups:
            return self._group_text(names, label, same, team)
        if same:
            sep = " | " if self.one_of else " & "
            body = f"{team(first)}({sep.join(names)})"
        else:
            body = " & ".join(f"{team(s.robots)}({s.goal})" for s in self.slots)
        if self.before:
            body += " with " + ", ".join(f"{label[a]} before {label[b]}" for a, b in self.before)
        return body

    def _group_text(
        self, names: list[str], label: list[str], same: bool, team: Callable[[tuple[str, ...]], str]
    ) -> str:
        """Text of a component with choice groups: ``(a | b)`` per group, ``&`` between items,
        or ``->`` when the precedences put the items in one order."""

        def visit(i: int) -> str:
            return names[i] if same else f"{team(self.slots[i].robots)}({names[i]})"

        where = self.group_of()
        items: list[str] = []
        item_of: list[int] = []
        seen: dict[int, int] = {}
        for i in range(len(self.slots)):
            if i not in where:
                item_of.append(len(items))
                items.append(visit(i))
                continue
            k = where[i][0]
            if k not in seen:
                seen[k] = len(items)
                opts = [
                    visit(o[0]) if len(o) == 1 else "(" + " & ".join(visit(j) for j in o) + ")"
                    for o in self.groups[k]
                ]
                items.append("(" + " | ".join(opts) + ")")
            item_of.append(seen[k])
        size = [0] * len(items)
        for k in item_of:
            size[k] += 1
        pairs = set(self.before)
        inner = any(item_of[a] == item_of[b] for a, b in pairs)
        between: dict[tuple[int, int], int] = {}
        for a, b in pairs:
            key = (item_of[a], item_of[b])
            between[key] = between.get(key, 0) + 1
        chain = {(i, i + 1): size[i] * size[i + 1] for i in range(len(items) - 1)}
        if not inner and len(items) > 1 and between == chain:  # every visit of one item
            # precedes every visit of the next
            sep, extra = " -> ", []
        else:
            sep, extra = " & ", list(self.before)
        body = sep.join(items)
        body = f"{team(self.slots[0].robots)}({body})" if same else body
        if extra:
            body += " with " + ", ".join(f"{label[a]} before {label[b]}" for a, b in extra)
        return body

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-able)."""
        return {
            "id": self.id,
            "kind": self.kind.value,
            "text": self.text(),
            "robots": list(self.robots),
            "slots": [{"goal": s.goal, "robots": list(s.robots)} for s in self.slots],
            "before": [list(p) for p in self.before],
            "groups": [[list(o) for o in grp] for grp in self.groups],
        }


@dataclass(frozen=True)
class Edge:
    """An explicit precedence: the visit of slot ``before`` completes before that of ``after``."""

    before: SlotRef
    after: SlotRef


@dataclass(frozen=True)
class PAnd:
    """All parts; no two parts share a robot. ``edges`` order slots across the parts."""

    parts: tuple[PNode, ...]
    edges: tuple[Edge, ...] = field(default=())


@dataclass(frozen=True)
class POr:
    """One of the parts."""

    parts: tuple[PNode, ...]


@dataclass(frozen=True)
class PThen:
    """The parts in order."""

    parts: tuple[PNode, ...]


PNode: TypeAlias = Component | PAnd | POr | PThen


def _node_dict(n: PNode) -> dict[str, Any]:
    if isinstance(n, Component):
        return {"op": "component", "id": n.id}
    d: dict[str, Any] = {
        "op": {PAnd: "and", POr: "or", PThen: "then"}[type(n)],
        "parts": [_node_dict(p) for p in n.parts],
    }
    if isinstance(n, PAnd) and n.edges:
        d["edges"] = [{"before": list(e.before), "after": list(e.after)} for e in n.edges]
    return d


@dataclass(frozen=True)
class Plannable:
    """A compiled mission: the tree, and its components by id (``components[i].id == i``)."""

    root: PNode
    components: tuple[Component, ...]

    def __post_init__(self) -> None:
        for i, c in enumerate(self.components):
            if c.id != i:
                raise ValueError("components must be numbered 0, 1, … in order")

    def walk(self) -> Iterator[PNode]:
        """Every node of the tree, parents before children."""
        stack: list[PNode] = [self.root]
        while stack:
            n = stack.pop()
            yield n
            if not isinstance(n, Component):
                stack.extend(reversed(n.parts))

    @property
    def robots(self) -> tuple[str, ...]:
        """Every robot named, in order of first appearance."""
        return tuple(dict.fromkeys(r for c in self.components for r in c.robots))

    @property
    def goals(self) -> tuple[str, ...]:
        """Every goal named, in order of first appearance."""
        return tuple(dict.fromkeys(g for c in self.components for g in c.goals))

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-able): ``{"tree": …, "components": [...]}``."""
        return {
            "tree": _node_dict(self.root),
            "components": [c.to_dict() for c in self.components],
        }
