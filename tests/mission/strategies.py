"""Hypothesis strategies for missions: random syntax trees and random ways of writing them.

Import from a test module in this folder (pytest puts the folder on ``sys.path``)::

    from strategies import missions, robot_exprs, goal_exprs

* :func:`missions` — random :data:`~grammps.mission.ast.Mission` trees (flat n-ary nodes);
* :func:`robot_exprs`, :func:`goal_exprs` — the two sub-languages on their own;
* :func:`names` — valid names that are not reserved words;
* :func:`spellings` — random texts of a given mission: any operator alias, redundant
  parentheses, whitespace, newlines and comments, all of which parse back to that mission;
* :func:`token_soups` — random sequences of the language's tokens (mostly not missions).
"""

from __future__ import annotations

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


def _nary(
    ops: Sequence[type[And] | type[Or] | type[Then]],
    children: st.SearchStrategy[Expr],
) -> st.SearchStrategy[Expr]:
    """An n-ary node of one of ``ops`` over 2–4 children, flattened like the parser does."""
    return st.builds(
        make,
        st.sampled_from(list(ops)),
        st.lists(children, min_size=2, max_size=4),
    )


def robot_exprs(
    robots: Sequence[str] | None = DEFAULT_ROBOTS, *, max_leaves: int = 4
) -> st.SearchStrategy[RobotExpr]:
    """Robot expressions: names combined with ``&`` and ``|``.

    Parameters
    ----------
    robots
        The names to use; ``None`` for random names.
    max_leaves
        At most about this many names in one expression (Hypothesis' ``recursive`` bound).
    """
    leaf = _pool(robots, DEFAULT_ROBOTS).map(Robot)
    return st.recursive(leaf, lambda c: _nary((And, Or), c), max_leaves=max_leaves)  # type: ignore[arg-type,return-value]


def goal_exprs(
    goals: Sequence[str] | None = DEFAULT_GOALS, *, max_leaves: int = 6
) -> st.SearchStrategy[GoalExpr]:
    """Goal expressions: names combined with ``&``, ``|`` and ``->``.

    Parameters
    ----------
    goals
        The names to use; ``None`` for random names.
    max_leaves
        At most about this many names in one expression.
    """
    leaf = _pool(goals, DEFAULT_GOALS).map(Goal)
    return st.recursive(leaf, lambda c: _nary((And, Or, Then), c), max_leaves=max_leaves)  # type: ignore[arg-type,return-value]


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
        At most about this many tasks.
    max_robot_leaves, max_goal_leaves
        At most about this many names in each task's robot and goal expression.
    """
    task = st.builds(
        Task,
        robot_exprs(robots, max_leaves=max_robot_leaves),
        goal_exprs(goals, max_leaves=max_goal_leaves),
    )
    return st.recursive(task, lambda c: _nary((And, Or, Then), c), max_leaves=max_leaves)  # type: ignore[arg-type,return-value]


# --------------------------------------------------------------------------------------------
# texts

_STRENGTH: dict[type, int] = {Then: 1, Or: 2, And: 3, Task: 4, Robot: 5, Goal: 5}


@st.composite
def _gap(draw: st.DrawFn, *, required: bool = False) -> str:
    """Whitespace between tokens: nothing, spaces, tabs, newlines, comments."""
    choice = draw(st.integers(0, 9))
    if choice < 4 and not required:
        return ""
    if choice < 7:
        return draw(st.sampled_from([" ", "  ", "\t", " \t "]))
    if choice < 9:
        return draw(st.sampled_from(["\n", "\n  ", " \r\n", "\n\n\t"]))
    comment = draw(st.text(st.characters(exclude_characters="\n\r"), max_size=12))
    return f" # {comment}\n"


@st.composite
def _spell(draw: st.DrawFn, expr: Expr, needed: int) -> str:
    parts: list[str]
    if isinstance(expr, Robot | Goal):
        body = expr.name
    elif isinstance(expr, Task):
        robots = draw(_spell(expr.robots, 5))
        goals = draw(_spell(expr.goals, 0))
        body = f"{robots}{draw(_gap())}({draw(_gap())}{goals}{draw(_gap())})"
    else:
        strength = _STRENGTH[type(expr)]
        parts = [draw(_spell(p, strength + 1)) for p in expr.parts]
        body = parts[0]
        for part in parts[1:]:
            op = draw(st.sampled_from(ALIASES[type(expr)]))
            word = op.isalpha()
            left = draw(_gap(required=word))
            right = draw(_gap(required=word))
            body += f"{left}{op}{right}{part}"
    # Parentheses where needed, and now and then where not (the parser flattens them away).
    extra = draw(st.integers(0, 5)) == 0
    if _STRENGTH[type(expr)] < needed or extra:
        body = f"({draw(_gap())}{body}{draw(_gap())})"
    return body


def spellings(mission: Expr) -> st.SearchStrategy[str]:
    """Random texts that all parse to ``mission`` (aliases, parentheses, spacing, comments)."""

    @st.composite
    def text(draw: st.DrawFn) -> str:
        return draw(_gap()) + draw(_spell(mission, 0)) + draw(_gap())

    return text()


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
