"""Hypothesis strategies for missions: random syntax trees and random ways of writing them.

Import from any test module (``pythonpath = ["tests"]`` in pyproject)::

    from mission.strategies import goal_exprs, missions, robot_exprs

* :func:`missions` — random :data:`~grammps.mission.ast.Mission` trees (flat n-ary nodes);
* :func:`robot_exprs`, :func:`goal_exprs` — the two sub-languages on their own;
* :func:`names` — valid names that are not reserved words;
* :func:`spellings` — random texts of a given mission: any operator alias, redundant
  parentheses, whitespace, newlines and comments, all of which parse back to that mission;
* :func:`token_soups` — random sequences of the language's tokens (mostly not missions).
"""

from __future__ import annotations

import random
from collections.abc import Sequence

from hypothesis import strategies as st

from grammps.mission.ast import (
    And,
    Expr,
    Goal,
    GoalExpr,
    Mission,
    Or,
    Robot,
    RobotExpr,
    Task,
    Then,
    make,
)

__all__ = [
    "ALIASES",
    "DEFAULT_GOALS",
    "DEFAULT_ROBOTS",
    "goal_exprs",
    "missions",
    "names",
    "robot_exprs",
    "spellings",
    "token_soups",
]

DEFAULT_ROBOTS: tuple[str, ...] = ("R1", "R2", "R3", "R4")
DEFAULT_GOALS: tuple[str, ...] = ("G1", "G2", "G3", "G4", "G5", "G6")

#: Every spelling of each operator, canonical first.
ALIASES: dict[type, tuple[str, ...]] = {
    And: ("&", "and", "∧"),
    Or: ("|", "or", "∨"),
    Then: ("->", "then", "→", "⇒"),
}
_RESERVED = frozenset({"and", "or", "then"})


def names() -> st.SearchStrategy[str]:
    """Valid names, reserved words excluded; biased to look like keywords now and then."""
    tricky = st.sampled_from(["_", "a", "And", "OR", "Then", "andy", "or_", "then1", "_and"])
    regular = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,6}", fullmatch=True)
    return st.one_of(tricky, regular).filter(lambda n: n not in _RESERVED)


def _pool(given: Sequence[str] | None, default: Sequence[str]) -> st.SearchStrategy[str]:
    if given is None:
        return st.one_of(st.sampled_from(default), names())
    if not given:
        raise ValueError("need at least one name")
    return st.sampled_from(list(given))


Op = type[And] | type[Or] | type[Then]


def _tree(draw: st.DrawFn, leaf: st.SearchStrategy[Expr], ops: Sequence[Op], budget: int) -> Expr:
    """A random flat tree of ``ops`` with at most ``budget`` leaves.

    Each node is a leaf unless a coin says otherwise, so examples shrink towards single leaves;
    this is several times faster to draw than ``st.recursive``.
    """
    if budget <= 1 or not draw(st.booleans()):
        return draw(leaf)
    op = draw(st.sampled_from(list(ops)))
    k = draw(st.integers(2, min(4, budget)))
    parts: list[Expr] = []
    left = budget
    for i in range(k):
        share = max(1, left // (k - i))
        parts.append(_tree(draw, leaf, ops, share))
        left -= share
    return make(op, parts)


def robot_exprs(
    robots: Sequence[str] | None = DEFAULT_ROBOTS, *, max_leaves: int = 3
) -> st.SearchStrategy[RobotExpr]:
    """Robot expressions: names combined with ``&`` and ``|``.

    Parameters
    ----------
    robots
        The names to use; ``None`` for random names (see :func:`names`).
    max_leaves
        At most this many names in one expression.
    """
    leaf = _pool(robots, DEFAULT_ROBOTS).map(Robot)

    @st.composite
    def draw_robots(draw: st.DrawFn) -> RobotExpr:
        return _tree(draw, leaf, (And, Or), max_leaves)  # type: ignore[return-value]

    return draw_robots()


def goal_exprs(
    goals: Sequence[str] | None = DEFAULT_GOALS, *, max_leaves: int = 4
) -> st.SearchStrategy[GoalExpr]:
    """Goal expressions: names combined with ``&``, ``|`` and ``->``.

    Parameters
    ----------
    goals
        The names to use; ``None`` for random names (see :func:`names`).
    max_leaves
        At most this many names in one expression.
    """
    leaf = _pool(goals, DEFAULT_GOALS).map(Goal)

    @st.composite
    def draw_goals(draw: st.DrawFn) -> GoalExpr:
        return _tree(draw, leaf, (And, Or, Then), max_leaves)  # type: ignore[return-value]

    return draw_goals()


def missions(
    robots: Sequence[str] | None = DEFAULT_ROBOTS,
    goals: Sequence[str] | None = DEFAULT_GOALS,
    *,
    max_leaves: int = 5,
    max_robot_leaves: int = 3,
    max_goal_leaves: int = 4,
) -> st.SearchStrategy[Mission]:
    """Missions: tasks ``R(G)`` combined with ``&``, ``|`` and ``->``.

    Parameters
    ----------
    robots, goals
        The names to use (e.g. a scenario's); ``None`` for random names.
    max_leaves
        At most this many tasks.
    max_robot_leaves, max_goal_leaves
        At most this many names in each task's robot and goal expression.
    """
    task = st.builds(
        Task,
        robot_exprs(robots, max_leaves=max_robot_leaves),
        goal_exprs(goals, max_leaves=max_goal_leaves),
    )

    @st.composite
    def draw_mission(draw: st.DrawFn) -> Mission:
        return _tree(draw, task, (And, Or, Then), max_leaves)  # type: ignore[return-value]

    return draw_mission()


# --------------------------------------------------------------------------------------------
# texts

_STRENGTH: dict[type, int] = {Then: 1, Or: 2, And: 3, Task: 4, Robot: 5, Goal: 5}


def _gap(rng: random.Random, *, required: bool = False) -> str:
    """Whitespace between tokens: nothing, spaces, tabs, newlines, comments."""
    choice = rng.randrange(10)
    if choice < 4 and not required:
        return ""
    if choice < 7:
        return rng.choice([" ", "  ", "\t", " \t ", "\u00a0"])
    if choice < 9:
        return rng.choice(["\n", "\n  ", " \r\n", "\n\n\t"])
    return rng.choice([" # comment\n", "# (R1 & -> ) 机器人\n", "#\n", " ## R1(G1)\n"])


def _spell(rng: random.Random, expr: Expr, needed: int) -> str:
    if isinstance(expr, Robot | Goal):
        body = expr.name
    elif isinstance(expr, Task):
        robots = _spell(rng, expr.robots, 5)
        goals = _spell(rng, expr.goals, 0)
        body = f"{robots}{_gap(rng)}({_gap(rng)}{goals}{_gap(rng)})"
    else:
        strength = _STRENGTH[type(expr)]
        parts = [_spell(rng, p, strength + 1) for p in expr.parts]
        body = parts[0]
        for part in parts[1:]:
            op = rng.choice(ALIASES[type(expr)])
            word = op.isalpha()  # a word operator must not touch a name
            body += f"{_gap(rng, required=word)}{op}{_gap(rng, required=word)}{part}"
    # Parentheses where needed, and now and then where not (the parser flattens them away).
    if _STRENGTH[type(expr)] < needed or rng.randrange(6) == 0:
        body = f"({_gap(rng)}{body}{_gap(rng)})"
    return body


def spellings(mission: Expr) -> st.SearchStrategy[str]:
    """Random texts that all parse to ``mission``: any operator alias, redundant parentheses,
    spaces, tabs, newlines and comments (drawn from a seeded ``Random``, which is fast)."""
    return st.randoms(use_true_random=True).map(
        lambda rng: _gap(rng) + _spell(rng, mission, 0) + _gap(rng)
    )


_SOUP_TOKENS = (
    "R1", "R2", "G1", "G2", "x", "and", "or", "then", "And", "andy",
    "(", ")", "&", "|", "->", "∧", "∨", "→", "⇒", "-", ">", "#", "#c\n",
    "\n", " ", "\t", "&&", "()", ",", "@", "1", "é",
)  # fmt: skip


def token_soups() -> st.SearchStrategy[str]:
    """Random sequences of the language's tokens and near-misses, glued with or without spaces."""
    return st.lists(
        st.tuples(st.sampled_from(_SOUP_TOKENS), st.sampled_from(["", " ", "\n"])),
        max_size=16,
    ).map(lambda items: "".join(tok + sep for tok, sep in items))
