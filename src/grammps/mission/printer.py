"""Print a mission in the canonical ASCII form, with as few parentheses as the grammar needs.

>>> from grammps.mission.ast import And, Goal, Or, Robot, Task, Then
>>> r1, r2 = Robot("R1"), Robot("R2")
>>> format_mission(Then((
...     Task(Or((r1, r2)), And(tuple(Goal(f"G{i}") for i in range(1, 5)))),
...     Task(And((r1, r2)), Goal("G5")),
... )))
'(R1 | R2)(G1 & G2 & G3 & G4) -> (R1 & R2)(G5)'

Operators bind ``&`` tighter than ``|`` tighter than ``->``, and a task ``R(G)`` tightest of
all, so a part is parenthesised exactly when it binds more loosely than its parent, and a task's
robots whenever they are more than one name. For every tree of :mod:`grammps.mission.ast` that
uses no reserved word as a name, ``parse_mission(format_mission(m)) == m``.
"""

from __future__ import annotations

from grammps.mission.ast import And, Expr, Goal, Or, Robot, Task, Then
from grammps.mission.parser import RESERVED_WORDS

__all__ = ["format_mission"]

_SYMBOL: dict[type, str] = {And: " & ", Or: " | ", Then: " -> "}
# Binding strength: a part binding more loosely than its parent needs parentheses.
_STRENGTH: dict[type, int] = {Then: 1, Or: 2, And: 3, Task: 4, Robot: 5, Goal: 5}


def format_mission(expr: Expr) -> str:
    """The canonical text of a mission (or of a robot or goal expression).

    Parameters
    ----------
    expr
        Any node of :mod:`grammps.mission.ast`.

    Returns
    -------
    str
        One line of ASCII text: ``&``, ``|``, ``->``, ``R(G)``, minimal parentheses.

    Raises
    ------
    ValueError
        A name is a reserved word (``and``, ``or``, ``then``): the text could not be parsed
        back.
    """
    out: list[str] = []
    # An explicit stack instead of recursion: deep trees print without a RecursionError.
    stack: list[Expr | str] = [expr]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
        elif isinstance(item, Robot | Goal):
            if item.name in RESERVED_WORDS:
                raise ValueError(f"{item.name!r} is a reserved word, not a valid name")
            out.append(item.name)
        elif isinstance(item, Task):
            stack.append(")")
            stack.append(item.goals)
            stack.append("(")
            _push(stack, item.robots, 5)
        else:
            strength = _STRENGTH[type(item)]
            for i, part in enumerate(reversed(item.parts)):
                _push(stack, part, strength + 1)
                if i < len(item.parts) - 1:
                    stack.append(_SYMBOL[type(item)])
    return "".join(out)


def _push(stack: list[Expr | str], part: Expr, needed: int) -> None:
    """Push ``part``, parenthesised if it binds more loosely than ``needed``."""
    if _STRENGTH[type(part)] < needed:
        stack.extend((")", part, "("))
    else:
        stack.append(part)
