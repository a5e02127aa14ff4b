"""The typed syntax tree of a mission.

One set of node types serves all three expression kinds of the language:

* a *robot expression* is a :class:`Robot` or an :class:`And`/:class:`Or` of robot expressions;
* a *goal expression* is a :class:`Goal` or an :class:`And`/:class:`Or`/:class:`Then` of goal
  expressions;
* a *mission* is a :class:`Task` ``R(G)`` or an :class:`And`/:class:`Or`/:class:`Then` of missions.

The n-ary operators are kept flat: an :class:`And` never has an :class:`And` as a direct part
(``A & (B & C)`` is ``And((A, B, C))``), and likewise for :class:`Or` and :class:`Then`. All three
operators are associative in the language's meaning, so this loses nothing, and it makes the
printed form canonical (``parse(print(ast)) == ast``).

Nodes are frozen dataclasses and compare by structure; source positions ride along in
``span`` but take no part in equality.

>>> from grammps.mission.ast import And, Goal, Robot, Task
>>> Task(Robot("R1"), And((Goal("G1"), Goal("G2"))))
Task(robots=Robot(name='R1'), goals=And(parts=(Goal(name='G1'), Goal(name='G2'))))
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TypeAlias

__all__ = [
    "NAME_RE",
    "And",
    "Expr",
    "Goal",
    "GoalExpr",
    "Mission",
    "Or",
    "Robot",
    "RobotExpr",
    "Span",
    "Task",
    "Then",
    "goals_of",
    "make",
    "robots_of",
]

NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


@dataclass(frozen=True)
class Span:
    """Where a node came from in the source text (1-based line and column)."""

    line: int
    column: int
    end_line: int
    end_column: int


@dataclass(frozen=True)
class _Name:
    name: str
    span: Span | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not NAME_RE.match(self.name):
            raise ValueError(f"not a valid name: {self.name!r}")


@dataclass(frozen=True)
class Robot(_Name):
    """A robot name."""


@dataclass(frozen=True)
class Goal(_Name):
    """A goal name."""


@dataclass(frozen=True)
class _NAry:
    parts: tuple[Expr, ...]
    span: Span | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if len(self.parts) < 2:
            raise ValueError(f"{type(self).__name__} needs at least two parts")
        for p in self.parts:
            if type(p) is type(self):
                raise ValueError(f"{type(self).__name__} must be flat (use make())")


@dataclass(frozen=True)
class And(_NAry):
    """``A & B & …``: all of the parts."""


@dataclass(frozen=True)
class Or(_NAry):
    """``A | B | …``: one of the parts, the planner chooses."""


@dataclass(frozen=True)
class Then(_NAry):
    """``A -> B -> …``: the parts in order; all of A completes before any of B."""


@dataclass(frozen=True)
class Task:
    """``R(G)``: the robots of a robot expression go to the goals of a goal expression."""

    robots: RobotExpr
    goals: GoalExpr
    span: Span | None = field(default=None, compare=False, repr=False)


Expr: TypeAlias = Robot | Goal | And | Or | Then | Task
RobotExpr: TypeAlias = Robot | And | Or
GoalExpr: TypeAlias = Goal | And | Or | Then
Mission: TypeAlias = Task | And | Or | Then


def make(op: type[And] | type[Or] | type[Then], parts: Sequence[Expr]) -> Expr:
    """Build ``op(parts)`` flattened; a single part is returned as it is."""
    flat: list[Expr] = []
    for p in parts:
        if type(p) is op:
            flat.extend(p.parts)
        else:
            flat.append(p)
    if not flat:
        raise ValueError("no parts")
    if len(flat) == 1:
        return flat[0]
    return op(tuple(flat))


def _walk(e: Expr) -> Iterator[Expr]:
    """Every node of ``e``, parents before their parts, left to right (an explicit stack:
    a tree of any depth is walked without a RecursionError)."""
    stack: list[Expr] = [e]
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, Task):
            stack.append(node.goals)
            stack.append(node.robots)
        elif isinstance(node, And | Or | Then):
            stack.extend(reversed(node.parts))


def robots_of(e: Expr) -> list[str]:
    """Robot names in order of first appearance."""
    return list(dict.fromkeys(n.name for n in _walk(e) if isinstance(n, Robot)))


def goals_of(e: Expr) -> list[str]:
    """Goal names in order of first appearance."""
    return list(dict.fromkeys(n.name for n in _walk(e) if isinstance(n, Goal)))
