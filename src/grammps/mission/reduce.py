"""Reduction of a mission to a tree of ``&``, ``|``, ``->`` over atomic visits ``r(g)``.

The language's reduction rules (docs/mission-language.md), the first that matches applied
recursively:

1. ``(R1 & R2)(G)  ≡  R1(G) & R2(G)``
2. ``R(G1 & G2)    ≡  R(G1) & R(G2)``
3. ``R(G1 | G2)    ≡  R(G1) | R(G2)``
4. ``(R1 | R2)(G)  ≡  R1(G) | R2(G)``   (G is now a goal or a ``->`` sequence)
5. ``r(G1 -> G2)   ≡  r(G1) -> r(G2)``

The result is again a :data:`~grammps.mission.ast.Mission` whose every :class:`Task` is a
single robot and a single goal, so it prints and parses like any mission.

>>> from grammps.mission.ast import And, Goal, Or, Robot, Task
>>> reduce_mission(Task(Or((Robot("R1"), Robot("R2"))), And((Goal("G1"), Goal("G2"))))) == And((
...     Or((Task(Robot("R1"), Goal("G1")), Task(Robot("R2"), Goal("G1")))),
...     Or((Task(Robot("R1"), Goal("G2")), Task(Robot("R2"), Goal("G2")))),
... ))
True
"""

from __future__ import annotations

from grammps.mission.ast import And, Goal, Mission, Or, Robot, Task, Then, make

__all__ = ["is_visit", "reduce_mission"]


def is_visit(e: object) -> bool:
    """True for an atomic visit: a task of one robot and one goal."""
    return isinstance(e, Task) and isinstance(e.robots, Robot) and isinstance(e.goals, Goal)


def _reduce_task(t: Task) -> Mission:
    r, g = t.robots, t.goals
    if isinstance(r, And):  # rule 1
        parts = [_reduce_task(Task(p, g)) for p in r.parts]  # type: ignore[arg-type]
        return make(And, parts)  # type: ignore[return-value]
    if isinstance(g, And):  # rule 2
        return make(And, [_reduce_task(Task(r, p)) for p in g.parts])  # type: ignore[return-value,arg-type]
    if isinstance(g, Or):  # rule 3
        return make(Or, [_reduce_task(Task(r, p)) for p in g.parts])  # type: ignore[return-value,arg-type]
    if isinstance(r, Or):  # rule 4
        return make(Or, [_reduce_task(Task(p, g)) for p in r.parts])  # type: ignore[return-value,arg-type]
    if isinstance(g, Then):  # rule 5 (r is a single robot here)
        return make(Then, [_reduce_task(Task(r, p)) for p in g.parts])  # type: ignore[return-value,arg-type]
    if isinstance(r, Robot) and isinstance(g, Goal):
        return Task(r, g, t.span)
    raise TypeError(f"not a robot or goal expression: {t!r}")


def reduce_mission(m: Mission) -> Mission:
    """The mission as a tree of ``&``, ``|``, ``->`` over atomic visits (flattened)."""
    if isinstance(m, Task):
        return _reduce_task(m)
    if isinstance(m, And | Or | Then):
        return make(type(m), [reduce_mission(p) for p in m.parts])  # type: ignore[arg-type,return-value]
    raise TypeError(f"not a mission: {m!r}")
