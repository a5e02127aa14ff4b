"""Parse mission text into the syntax tree of :mod:`grammps.mission.ast`.

>>> from grammps.mission.parser import parse_mission
>>> parse_mission("R1(G1 and G2)")
Task(robots=Robot(name='R1'), goals=And(parts=(Goal(name='G1'), Goal(name='G2'))))

Parsing runs in two steps. The Lark grammar (``grammar.lark``, LALR(1)) reads a generic
expression language in which ``X(Y)`` applies any expression to any expression; then a
semantic pass decides, by position, what each part is: the whole text is a *mission* (tasks
combined with ``&``, ``|``, ``->``), the head of a task is a *robot expression* (``&``, ``|``
only), its parenthesised argument a *goal expression* (no tasks). The second step is what lets
errors say ``'G2' is a goal, not a task`` rather than ``unexpected token``.

The operator words ``and``, ``or`` and ``then`` are reserved (see :data:`RESERVED_WORDS`);
names are case-sensitive, so ``And`` or ``THEN`` are ordinary names.

Every failure is a :class:`~grammps.mission.errors.MissionSyntaxError` (or its subclass
:class:`~grammps.mission.errors.MissionNameError` for names the scenario does not know).
"""

from __future__ import annotations

import difflib
import functools
import importlib.resources
import re
import unicodedata
from collections.abc import Collection, Iterable, Sequence
from pathlib import Path
from typing import Literal, NoReturn, cast

from lark import Lark, Token, Tree
from lark.exceptions import LarkError, UnexpectedCharacters, UnexpectedToken

from grammps.errors import InputError
from grammps.mission.ast import (
    And,
    Expr,
    Goal,
    GoalExpr,
    Mission,
    Or,
    Robot,
    RobotExpr,
    Span,
    Task,
    Then,
)
from grammps.mission.errors import MissionNameError, MissionSyntaxError

__all__ = ["MAX_DEPTH", "MAX_MISSION_CHARS", "RESERVED_WORDS", "parse_mission", "read_mission_arg"]

#: Words that spell operators and therefore cannot be robot or goal names.
RESERVED_WORDS: frozenset[str] = frozenset({"and", "or", "then"})

#: How deeply a mission may nest (parentheses, tasks and operators together). Deeper text is
#: refused with a :class:`~grammps.mission.errors.MissionSyntaxError`: at once, before it is
#: parsed, when its parentheses alone nest deeper; in the semantic pass otherwise. Either way
#: no walk of the parser, the compiler or the planner ever recurses deeper than this.
MAX_DEPTH = 100

#: The longest mission text read or parsed, in characters (about 100,000 goals).
MAX_MISSION_CHARS = 1_000_000

#: Every spelling of an operator -> its canonical ASCII form.
_OPERATORS: dict[str, str] = {
    "&": "&",
    "and": "&",
    "∧": "&",
    "|": "|",
    "or": "|",
    "∨": "|",
    "->": "->",
    "then": "->",
    "→": "->",
    "⇒": "->",
}
_OP_RULES = frozenset({"and_op", "or_op", "then_op"})
_NARY: dict[str, type[And] | type[Or] | type[Then]] = {
    "conjunction": And,
    "choice": Or,
    "sequence": Then,
}
_MAX_SNIPPET = 32
#: A parenthesis, or a whole ``#`` comment (skipped: parentheses in it do not count)
_PAREN_OR_COMMENT = re.compile(r"[()]|#[^\n]*")

_Node = Tree[Token] | Token


@functools.cache
def _lark() -> Lark:
    """The LALR parser, built once per process (about 20 ms)."""
    grammar = importlib.resources.files("grammps.mission").joinpath("grammar.lark")
    return Lark(
        grammar.read_text(encoding="utf-8"),
        parser="lalr",
        lexer="basic",
        propagate_positions=True,
        maybe_placeholders=False,
    )


def parse_mission(
    text: str,
    *,
    robots: Collection[str] | None = None,
    goals: Collection[str] | None = None,
    source: str = "<mission>",
) -> Mission:
    """Parse a mission.

    Parameters
    ----------
    text
        The mission, e.g. ``"(R1 | R2)(G1 & G2) -> R1(G3)"``; newlines and ``#`` comments are
        allowed anywhere.
    robots, goals
        The names that exist (e.g. a scenario's). When given, any other name in a robot
        (goal) position is an error, with a "did you mean" suggestion.
    source
        The name of the text in error messages (a file name, say).

    Returns
    -------
    Mission
        The syntax tree: n-ary ``And``/``Or``/``Then`` kept flat (also through parentheses),
        each node with its ``span`` (1-based; ``end_column`` is one past the last character;
        an operator node spans its parts, without any parentheses around them).

    Raises
    ------
    MissionSyntaxError
        The text is not a mission; :class:`MissionNameError` when only the names are wrong.
        A mission nested more than :data:`MAX_DEPTH` levels deep (parentheses, tasks and
        operators counted together) is an error too ("the mission is nested too deeply"), and
        so is a text longer than :data:`MAX_MISSION_CHARS` characters.
    """
    if not isinstance(text, str):
        raise TypeError(f"mission text must be a str, not {type(text).__name__}")
    reader = _Reader(text, source, robots, goals)
    if len(text) > MAX_MISSION_CHARS:
        reader.fail(
            f"the mission is {len(text)} characters long, more than {MAX_MISSION_CHARS}",
            MAX_MISSION_CHARS,
            hint="split it, or name fewer goals",
        )
    reader.check_parentheses()
    try:
        tree = _lark().parse(text)
    except UnexpectedCharacters as exc:
        reader.unknown_character(exc)
    except UnexpectedToken as exc:
        reader.unexpected_token(exc)
    except LarkError as exc:  # pragma: no cover - LALR with a basic lexer raises only the above
        reader.fail(f"cannot parse the mission ({exc})", len(text))
    return reader.mission(tree.children[0])


def read_mission_arg(arg: str) -> tuple[str, str]:
    """The mission text of a command-line argument, and the name to report errors under.

    ``@path`` reads the mission from the file ``path`` (UTF-8; its name is the source name);
    anything else is the mission itself, with source name ``"<mission>"``. At most
    :data:`MAX_MISSION_CHARS` characters are read (``@/dev/stdin`` works; ``@/dev/zero``
    is refused once that much has been read).

    Raises
    ------
    InputError
        ``@path`` names a file that cannot be read (missing, a directory, not UTF-8, too
        long, …).
    """
    if not arg.startswith("@"):
        return arg, "<mission>"
    name = arg[1:]
    if not name:
        raise InputError("'@' must be followed by the path of a mission file, e.g. @plan.mission")
    limit = 4 * MAX_MISSION_CHARS + 4  # UTF-8 takes at most 4 bytes a character, and a BOM
    try:
        with Path(name).open("rb") as fh:
            data = fh.read(limit + 1)
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        reason = (exc.strerror if isinstance(exc, OSError) else None) or str(exc)
        raise InputError(f"cannot read mission file {name!r}: {reason}") from None
    too_long = f"cannot read mission file {name!r}: longer than {MAX_MISSION_CHARS} characters"
    if len(data) > limit:
        raise InputError(too_long)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(
            f"cannot read mission file {name!r}: not UTF-8 text (byte {exc.start})"
        ) from None
    if len(text) > MAX_MISSION_CHARS:
        raise InputError(too_long)
    return text, name


# --------------------------------------------------------------------------------------------
# helpers


def _is_op(tok: Token) -> bool:
    return tok.value in _OPERATORS and tok.type != "NAME"


def _quote(s: str) -> str:
    return "'" + s + "'"


def _shorten(s: str, keep: Literal["start", "end"] = "start") -> str:
    if len(s) <= _MAX_SNIPPET:
        return s
    if keep == "end":
        return "…" + s[-(_MAX_SNIPPET - 1) :]
    return s[: _MAX_SNIPPET - 1] + "…"


def _render_tokens(tokens: Iterable[Token]) -> str:
    """Tokens as compact text: ``(R1 | R2)(``."""
    out: list[str] = []
    for tok in tokens:
        if _is_op(tok):
            out.append(f" {tok.value} ")
        elif tok.type == "NAME" and out and out[-1] and out[-1][-1:].isalnum():
            out.append(" " + tok.value)
        else:
            out.append(tok.value)
    return "".join(out).strip()


def _render(node: _Node) -> str:
    """A parse-tree node as compact text, as written (spelling and parentheses kept).

    Iterative (an explicit stack), so that an error message can quote a subtree of any depth.
    """
    if isinstance(node, Token):
        return str(node.value)
    parts: list[str] = []
    stack: list[_Node] = [node]
    while stack:
        item = stack.pop()
        if isinstance(item, Token):
            parts.append(f" {item.value} " if _is_op(item) else str(item.value))
        elif item.data in _OP_RULES:
            parts.append(f" {item.children[0]} ")
        else:
            stack.extend(reversed(item.children))
    return "".join(parts)


_STRENGTH = {"sequence": 1, "choice": 2, "conjunction": 3}


def _operand(node: _Node, strength: int) -> str:
    """``node`` as text to put under an operator of ``strength`` (parenthesised if needed)."""
    node = _unwrap(node)
    text = _render(node)
    if isinstance(node, Tree) and _STRENGTH.get(node.data, 9) < strength:
        return f"({text})"
    return text


def _natural_key(name: str) -> list[tuple[int, int | str]]:
    return [(0, int(p)) if p.isdigit() else (1, p) for p in re.split(r"(\d+)", name) if p]


def _known_list(names: Collection[str], kind: str) -> str:
    if not names:
        return f"there are no {kind}s"
    ordered = sorted(names, key=_natural_key)
    if len(ordered) > 12:
        return f"{len(ordered)} known {kind}s: {', '.join(ordered[:10])}, …"
    return f"known {kind}s: {', '.join(ordered)}"


def _suggest(name: str, known: Collection[str]) -> tuple[str, ...]:
    folded = [k for k in known if k.lower() == name.lower()]
    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    return tuple(dict.fromkeys(folded + close))


def _node_pos(node: _Node) -> tuple[int, int, int, int, int]:
    """(start offset, end offset, line, column, end column on the first line or None)."""
    if isinstance(node, Token):
        assert node.start_pos is not None and node.end_pos is not None
        return (
            node.start_pos,
            node.end_pos,
            node.line or 1,
            node.column or 1,
            (node.end_column or 0) if node.end_line == node.line else 0,
        )
    m = node.meta
    return m.start_pos, m.end_pos, m.line, m.column, m.end_column if m.end_line == m.line else 0


def _span(node: _Node) -> Span:
    if isinstance(node, Token):
        return Span(node.line or 1, node.column or 1, node.end_line or 1, node.end_column or 1)
    m = node.meta
    return Span(m.line, m.column, m.end_line, m.end_column)


def _flat(
    op: type[And] | type[Or] | type[Then], parts: Sequence[Expr], span: Span
) -> And | Or | Then:
    """``op(parts)`` with the parts of any direct ``op`` part spliced in (cf. ``ast.make``)."""
    flat: list[Expr] = []
    for p in parts:
        if type(p) is op:
            assert isinstance(p, And | Or | Then)
            flat.extend(p.parts)
        else:
            flat.append(p)
    return op(tuple(flat), span=span)


def _unwrap(node: _Node) -> _Node:
    """The node inside any redundant parentheses."""
    while isinstance(node, Tree) and node.data == "group":
        node = node.children[1]
    return node


def _name_roles(root: _Node) -> tuple[set[str], set[str]]:
    """Names written in robot positions and in goal positions (no checks, iterative)."""
    robot_names: set[str] = set()
    goal_names: set[str] = set()
    stack: list[tuple[_Node, str]] = [(root, "mission")]
    while stack:
        node, where = stack.pop()
        if isinstance(node, Token):
            if where == "robot":
                robot_names.add(node.value)
            elif where == "goal":
                goal_names.add(node.value)
        elif node.data == "task":
            stack.append((node.children[0], "robot"))
            stack.append((node.children[2], "goal"))
        elif node.data not in _OP_RULES:
            stack.extend((c, where) for c in node.children)
    return robot_names, goal_names


def _operand_noun(open_parens: list[tuple[Token, bool]]) -> str:
    if any(is_call for _, is_call in open_parens):
        return "a goal name or '('"
    if open_parens:
        return "a name or '('"
    return "a task such as R1(G1)"


_CHAR_HINTS: dict[str, str] = {
    "-": "the sequence operator is '->', written without a space",
    "−": "the sequence operator is '->', written without a space",
    "–": "the sequence operator is '->', written without a space",
    "—": "the sequence operator is '->', written without a space",
    "⟶": "the sequence operator is '->' (or 'then', '→', '⇒')",
    "➔": "the sequence operator is '->' (or 'then', '→', '⇒')",
    "↦": "the sequence operator is '->' (or 'then', '→', '⇒')",
    ">": "the sequence operator is '->' (or 'then', '→', '⇒')",
    "=": "the sequence operator is '->' (or 'then', '→', '⇒')",
    "<": "the sequence operator is '->', pointing forward: A -> B does A first",
    ",": "join names or tasks with '&' (all of them), '|' (one of them) or '->' (in order)",
    ";": "join names or tasks with '&' (all of them), '|' (one of them) or '->' (in order)",
    "+": "join names or tasks with '&' (all of them), '|' (one of them) or '->' (in order)",
    "[": "only round parentheses '(' ')' group",
    "]": "only round parentheses '(' ')' group",
    "{": "only round parentheses '(' ')' group",
    "}": "only round parentheses '(' ')' group",
    "!": "missions have no negation: list what must be done",
    "~": "missions have no negation: list what must be done",
    "¬": "missions have no negation: list what must be done",
    ":": "write a task as R(G): the robots, then their goals in parentheses",
    '"': "names are written without quotes",
    "'": "names are written without quotes",
    "`": "names are written without quotes",
}
_INVISIBLE = frozenset("\u200b\u200c\u200d\u2060\ufeff")
_GENERIC_CHAR_HINT = (
    "a mission is made of names, '(' ')', the operators & | -> "
    "(or and, or, then, ∧, ∨, →, ⇒) and # comments"
)


class _Reader:
    """One parse: the text, the known names, and the error reporting that needs them."""

    def __init__(
        self,
        text: str,
        source: str,
        robots: Collection[str] | None,
        goals: Collection[str] | None,
    ) -> None:
        self.text = text
        self.source = source
        self.robots = None if robots is None else frozenset(robots)
        self.goals = None if goals is None else frozenset(goals)
        self.name_errors: list[MissionNameError] = []
        self.root: _Node | None = None

    # ---------------------------------------------------------------------------- reporting

    def _where(self, offset: int) -> tuple[int, int, str]:
        """(line, column, line text) of a character offset."""
        offset = max(0, min(offset, len(self.text)))
        line_start = self.text.rfind("\n", 0, offset) + 1
        line_end = self.text.find("\n", offset)
        if line_end < 0:
            line_end = len(self.text)
        line = self.text.count("\n", 0, offset) + 1
        return line, offset - line_start + 1, self.text[line_start:line_end]

    def fail(
        self, message: str, start: int, end: int | None = None, hint: str | None = None
    ) -> NoReturn:
        line, column, line_text = self._where(start)
        end_column = None
        if end is not None:
            end_column = column + min(end - start, len(line_text) - column + 1)
        raise MissionSyntaxError(
            message,
            source=self.source,
            line=line,
            column=column,
            line_text=line_text,
            end_column=end_column,
            hint=hint,
        )

    def fail_at(self, message: str, node: _Node, hint: str | None = None) -> NoReturn:
        start, end, *_ = _node_pos(node)
        self.fail(message, start, end, hint)

    # ------------------------------------------------------------------------ syntax errors

    def unknown_character(self, exc: UnexpectedCharacters) -> NoReturn:
        pos = exc.pos_in_stream or 0
        char = self.text[pos]
        if not char.isprintable():
            shown = f"unprintable character U+{ord(char):04X}"
        else:
            shown = f'"{char}"' if char == "'" else _quote(char)
            shown = f"character {shown}" + (f" (U+{ord(char):04X})" if ord(char) > 127 else "")
        plain = unicodedata.normalize("NFKC", char)
        if plain != char and (plain in _OPERATORS or plain in "()"):
            hint = f"this is not the ASCII {_quote(plain)}: type {plain} instead"
        elif char in _INVISIBLE:
            hint = "an invisible character (a zero-width space or byte-order mark): delete it"
        elif char.isdigit():
            hint = "names start with a letter or '_' (letters, digits and '_' may follow)"
        elif char.isalpha():
            hint = "names use only ASCII letters, digits and '_'"
        else:
            hint = _CHAR_HINTS.get(char, _GENERIC_CHAR_HINT)
        self.fail(f"unknown {shown}", pos, pos + 1, hint)

    def unexpected_token(self, exc: UnexpectedToken) -> NoReturn:
        _Stuck(self, exc.token).explain()

    # ----------------------------------------------------------------------- semantic pass

    def mission(self, root: _Node) -> Mission:
        self.root = root
        result = self._mission(root, 0)
        if self.name_errors:
            raise self.name_errors[0]
        return result

    def check_parentheses(self) -> None:
        """Refuse parentheses nested deeper than :data:`MAX_DEPTH`, before parsing.

        One scan of the text (``#`` comments skipped, as the lexer does). Only pairs that
        close count: an unclosed ``(`` is left to the parser, which reports it as unbalanced.
        The caret marks the first ``(`` of a pair deeper than the limit.
        """
        text = self.text
        if text.count("(") <= MAX_DEPTH:
            return
        opened: list[int] = []
        first = len(text)
        for m in _PAREN_OR_COMMENT.finditer(text):
            c = m.group()
            if c == "(":
                opened.append(m.start())
            elif c == ")" and opened:
                start = opened.pop()
                if len(opened) >= MAX_DEPTH:
                    first = min(first, start)
        if first < len(text):
            self._too_deep(first, first + 1)

    def _too_deep(self, start: int, end: int) -> NoReturn:
        self.fail(
            f"the mission is nested too deeply (more than {MAX_DEPTH} levels)",
            start,
            end,
            f"at most {MAX_DEPTH} levels of parentheses, tasks and operators: "
            "write it with fewer parentheses",
        )

    def _depth(self, node: _Node, depth: int) -> None:
        if depth > MAX_DEPTH:
            start, end, *_ = _node_pos(node)
            self._too_deep(start, end)

    def _mission(self, node: _Node, depth: int) -> Mission:
        self._depth(node, depth)
        if isinstance(node, Token):
            self._bare_name(node)
        if node.data == "group":
            return self._mission(node.children[1], depth + 1)
        if node.data == "task":
            robots = self._robots(node.children[0], depth + 1, node)
            goals = self._goals(node.children[2], depth + 1, node)
            return Task(robots, goals, span=_span(node))
        op = _NARY[node.data]
        parts = [self._mission(c, depth + 1) for c in node.children[::2]]
        return _flat(op, parts, _span(node))

    def _robots(self, node: _Node, depth: int, task: Tree[Token]) -> RobotExpr:
        self._depth(node, depth)
        if isinstance(node, Token):
            self._check_name(node, "robot")
            return Robot(node.value, span=_span(node))
        if node.data == "group":
            return self._robots(node.children[1], depth + 1, task)
        if node.data == "task":
            if _unwrap(task.children[0]) is node:
                self._applied_twice(node, task)
            self.fail_at(
                f"a task cannot stand among robots: {_quote(_shorten(_render(node)))} is a task",
                node,
                "before a task's '(' come only robot names, combined with '&' and '|', "
                "e.g. (R1 | R2)(G1)",
            )
        if node.data == "sequence":
            op = node.children[1]
            assert isinstance(op, Tree)
            arrow = op.children[0]
            assert isinstance(arrow, Token)
            self.fail_at(
                f"{_quote(arrow.value)} cannot combine robots",
                arrow,
                "robots combine with '&' (all of them) and '|' (one of them) only; to do "
                "things in order, put whole tasks in sequence: R1(G1) -> R2(G2)",
            )
        op_type = And if node.data == "conjunction" else Or
        parts = [self._robots(c, depth + 1, task) for c in node.children[::2]]
        return cast(RobotExpr, _flat(op_type, parts, _span(node)))

    def _goals(self, node: _Node, depth: int, task: Tree[Token]) -> GoalExpr:
        self._depth(node, depth)
        if isinstance(node, Token):
            self._check_name(node, "goal")
            return Goal(node.value, span=_span(node))
        if node.data == "group":
            return self._goals(node.children[1], depth + 1, task)
        if node.data == "task":
            outer = _shorten(_render(task.children[0])) + "(…)"
            self.fail_at(
                f"tasks cannot be nested: {_quote(_shorten(_render(node)))} stands where "
                "goals are expected",
                node,
                f"inside {_quote(outer)} come only goal names, combined with '&', '|' and "
                "'->'; to do one task after another, put them in sequence: "
                "R1(G1) -> R2(G2)",
            )
        parts = [self._goals(c, depth + 1, task) for c in node.children[::2]]
        return _flat(_NARY[node.data], parts, _span(node))

    # -------------------------------------------------------------------- semantic errors

    def _applied_twice(self, inner: Tree[Token], outer: Tree[Token]) -> NoReturn:
        head, _, first, _ = inner.children
        lpar, second = outer.children[1], outer.children[2]
        fix = f"{_render(head)}({_operand(first, 1)} -> {_operand(second, 1)})"
        example = f", e.g. {fix}" if len(fix) <= 2 * _MAX_SNIPPET else ""
        self.fail(
            f"a task applied twice: {_quote(_shorten(_render(inner)))} is already a task",
            _node_pos(lpar)[0],
            _node_pos(outer)[1],
            f"put all of a task's goals in one pair of parentheses{example}; separate tasks "
            "are joined with '&', '|' or '->'",
        )

    def _bare_name(self, tok: Token) -> NoReturn:
        name = tok.value
        is_robot = self.robots is not None and name in self.robots
        is_goal = self.goals is not None and name in self.goals
        if is_robot == is_goal:  # unknown, or in both namespaces: look at how it is used
            assert self.root is not None
            robot_names, goal_names = _name_roles(self.root)
            is_robot = name in robot_names and (is_robot or name not in goal_names)
            is_goal = name in goal_names and not is_robot

        # Where the name is a part of an operator next to a task, suggest a fix in place:
        # R1(G1) & G2 -> R1(G1 & G2); R1 & R2(G1) -> (R1 & R2)(G1).
        parent, index = self._parent_of(tok)
        fix = None
        if parent is not None and index is not None:
            siblings = parent.children
            op_tree = siblings[index - 1] if index > 0 else siblings[index + 1]
            assert isinstance(op_tree, Tree)
            op = str(op_tree.children[0])
            strength = _STRENGTH[parent.data]
            if not is_robot and index >= 2:
                left = _unwrap(siblings[index - 2])
                if isinstance(left, Tree) and left.data == "task":
                    head, _, goals, _ = left.children
                    fix = f"{_render(head)}({_operand(goals, strength)} {op} {name})"
            if not is_goal and index + 2 < len(siblings) and _OPERATORS[op] != "->":
                right = _unwrap(siblings[index + 2])
                if isinstance(right, Tree) and right.data == "task":
                    head, _, goals, _ = right.children
                    fix = f"({name} {op} {_operand(head, strength)})({_render(goals)})"
        if fix is not None and len(fix) > 2 * _MAX_SNIPPET:
            fix = None

        q = _quote(name)
        if is_robot:
            message = f"{q} is a robot, not a task"
            hint = f"send it to goals with {name}(G)"
            hint += f", or group it with the other robots: {fix}" if fix else ""
        elif is_goal:
            message = f"{q} is a goal, not a task"
            hint = f"send robots to it with R({name})"
            hint += f", or put it inside the task's parentheses: {fix}" if fix else ""
        else:
            message = f"{q} is not a task"
            hint = (
                "a mission combines tasks R(G), robots R going to goals G: "
                f"write {name}(G) if {q} is a robot, or R({name}) if it is a goal"
            )
            if fix:
                hint += f", e.g. {fix}"
        self.fail_at(message, tok, hint)

    def _parent_of(self, tok: Token) -> tuple[Tree[Token] | None, int | None]:
        """The n-ary mission-level node that has ``tok`` as a part (maybe in parentheses)."""
        stack: list[_Node] = [] if self.root is None else [self.root]
        while stack:
            node = stack.pop()
            if isinstance(node, Tree) and node.data in _NARY:
                for i, child in enumerate(node.children):
                    if _unwrap(child) is tok:
                        return node, i
                stack.extend(node.children[::2])
            elif isinstance(node, Tree) and node.data == "group":
                stack.append(node.children[1])
        return None, None

    def _check_name(self, tok: Token, role: Literal["robot", "goal"]) -> None:
        known, other = (self.robots, self.goals) if role == "robot" else (self.goals, self.robots)
        name = tok.value
        if known is None or name in known or self.name_errors:
            return  # only the first wrong name is reported: build one message, not thousands
        other_role = "goal" if role == "robot" else "robot"
        start, _, line, column, end_column = _node_pos(tok)
        _, _, line_text = self._where(start)
        q = _quote(name)
        suggestions = _suggest(name, known)
        if other is not None and name in other:
            message = f"{q} is a {other_role}, not a {role}"
            hint = "in a task R(G) the robots come before the parentheses, the goals inside"
            if suggestions:
                hint += f"; did you mean the {role} {suggestions[0]}?"
        else:
            message = f"unknown {role} {q}"
            known_text = _known_list(known, role)
            hint = known_text
            if suggestions:
                hint = f"did you mean {' or '.join(suggestions)}? ({known_text})"
        self.name_errors.append(
            MissionNameError(
                message,
                name=name,
                role=role,
                suggestions=suggestions,
                source=self.source,
                line=line,
                column=column,
                line_text=line_text,
                end_column=end_column or None,
                hint=hint,
            )
        )


class _Stuck:
    """Why the LALR parser stopped at ``tok``, told from the tokens read before it.

    The parser's own list of expected terminals is unreliable after LALR's default
    reductions, so the diagnosis rests on the previous token and the open parentheses.
    """

    def __init__(self, reader: _Reader, tok: Token) -> None:
        self.reader = reader
        self.tok = tok
        self.at_end = tok.type == "$END"
        self.start = len(reader.text) if self.at_end else (tok.start_pos or 0)
        self.end = max(self.start + 1, tok.end_pos or 0)
        self.before = self._tokens_before(self.start)
        self.prev = self.before[-1] if self.before else None
        #: unclosed '(' before the error, each with whether it opens a task's goals
        self.open_parens: list[tuple[Token, bool]] = []
        #: index in `before` of each ')' -> index of its '('
        self.opener: dict[int, int] = {}
        stack: list[int] = []
        for i, t in enumerate(self.before):
            if t.type == "LPAR":
                stack.append(i)
            elif t.type == "RPAR" and stack:
                self.opener[i] = stack.pop()
        for i in stack:
            call = i > 0 and self.before[i - 1].type in ("NAME", "RPAR")
            self.open_parens.append((self.before[i], call))

    def _tokens_before(self, pos: int) -> list[Token]:
        out: list[Token] = []
        try:
            for tok in _lark().lex(self.reader.text):
                if tok.start_pos is None or tok.start_pos >= pos:
                    break
                out.append(tok)
        except UnexpectedCharacters:  # pragma: no cover - the parser stopped before it
            pass
        return out

    @property
    def found(self) -> str:
        if self.at_end:
            return "the end of the mission"
        if self.tok.type == "NAME":
            return f"name {_quote(self.tok.value)}"
        return _quote(self.tok.value)

    @property
    def noun(self) -> str:
        """What may start an operand here."""
        return _operand_noun(self.open_parens)

    @property
    def in_goals(self) -> bool:
        return any(call for _, call in self.open_parens)

    def _operand_start(self, i: int) -> int:
        """Index of the first token of the operand (name, group or task) ending at ``i``."""
        while self.before[i].type == "RPAR" and i in self.opener:
            i = self.opener[i]
            if i == 0 or self.before[i - 1].type not in ("NAME", "RPAR"):
                break
            i -= 1
        return i

    def context(self) -> str:
        """The text just before the error, quoted: 'R1(', '(R1 | R2)(', '&', 'R1(G1)'."""
        last = len(self.before) - 1
        first = last
        prev = self.before[last]
        if prev.type == "LPAR" and last > 0 and self.before[last - 1].type in ("NAME", "RPAR"):
            first = self._operand_start(last - 1)
        elif prev.type == "RPAR":
            first = self._operand_start(last)
        return _quote(_shorten(_render_tokens(self.before[first:]), keep="end"))

    def explain(self) -> NoReturn:
        prev = self.prev
        if prev is None or prev.type == "LPAR" or _is_op(prev):
            self._operand_due(prev)
        self._operator_due(prev)

    def _operand_due(self, prev: Token | None) -> NoReturn:
        """A name or '(' was due, after ``prev`` (nothing, '(' or an operator)."""
        fail, tok, noun = self.reader.fail, self.tok, self.noun
        reserved = ""
        if not self.at_end and tok.type != "NAME" and tok.value in RESERVED_WORDS:
            reserved = " ('and', 'or' and 'then' are operators, not names)"
        if prev is None:
            if self.at_end:
                fail(
                    "the mission is empty",
                    0,
                    hint="write at least one task R(G), robots R going to goals G: R1(G1)",
                )
            if tok.type == "RPAR":
                self._stray_rpar()
            fail(
                f"the mission cannot start with {self.found}",
                self.start,
                self.end,
                f"expected {noun}{reserved}",
            )
        prev_start = prev.start_pos or 0
        if prev.type == "LPAR":
            if self.at_end:
                fail(
                    "unbalanced parentheses: this '(' is never closed",
                    prev_start,
                    prev.end_pos,
                    f"expected {noun} after {self.context()}, and a ')' to close it",
                )
            if tok.type == "RPAR":
                if self.open_parens[-1][1]:
                    head = self.context()[1:-2]
                    fail(
                        f"empty parentheses: '{head}()' has no goals",
                        prev_start,
                        self.end,
                        f"write the goals inside the parentheses, e.g. {head}(G1)",
                    )
                fail(
                    "empty parentheses: '()' holds nothing",
                    prev_start,
                    self.end,
                    f"expected {noun} after '('",
                )
            fail(
                f"{self.found} has nothing on its left",
                self.start,
                self.end,
                f"expected {noun} after {self.context()}{reserved}",
            )
        op = _quote(prev.value)
        if self.at_end:
            fail(
                f"the mission ends after {op}: the operator has nothing on its right",
                prev_start,
                prev.end_pos,
                f"expected {noun} after {op}, or remove it",
            )
        if tok.type == "RPAR":
            fail(
                f"{op} has nothing on its right before ')'",
                prev_start,
                self.end,
                f"expected {noun} after {op}, or remove it",
            )
        if prev.value == tok.value and prev.end_pos == tok.start_pos and tok.value in "&|":
            fail(
                f"{_quote(prev.value * 2)} is not an operator",
                prev_start,
                self.end,
                f"write a single {_quote(tok.value)}",
            )
        fail(
            f"two operators in a row: {op} then {_quote(tok.value)}",
            self.start,
            self.end,
            f"expected {noun} between them{reserved}",
        )

    def _operator_due(self, prev: Token) -> NoReturn:
        """An operator, '(' or ')' was due: ``prev`` (a name or ')') ended an operand."""
        fail, tok = self.reader.fail, self.tok
        if self.at_end:
            lpar = self.open_parens[-1][0]
            count = len(self.open_parens)
            message = "unbalanced parentheses: this '(' is never closed"
            if count > 1:
                message = f"unbalanced parentheses: {count} of them are never closed, the last here"
            fail(
                message,
                lpar.start_pos or 0,
                lpar.end_pos,
                "expected a ')' to close it before the end of the mission",
            )
        if tok.type == "RPAR":
            self._stray_rpar()
        if tok.type == "NAME":
            hint = "join them with '&' (all), '|' (one of them) or '->' (in order)"
            if prev.type == "NAME" and not self.in_goals:
                hint += f", or make a task: {prev.value}({tok.value})"
            if tok.value.lower() in RESERVED_WORDS:
                hint = f"operators are lower-case: write {_quote(tok.value.lower())}"
            elif prev.type == "NAME" and prev.value.lower() in RESERVED_WORDS:
                hint = f"operators are lower-case: write {_quote(prev.value.lower())}"
            message = (
                f"two names in a row: {_quote(prev.value)} then {_quote(tok.value)}"
                if prev.type == "NAME"
                else f"missing operator between {self.context()} and {_quote(tok.value)}"
            )
            fail(message, self.start, self.end, hint)
        fail(  # pragma: no cover - '(' and every operator may follow an operand
            f"unexpected {self.found}",
            self.start,
            self.end,
            "expected an operator, '(' or ')'",
        )

    def _stray_rpar(self) -> NoReturn:
        self.reader.fail(
            "unbalanced parentheses: ')' has no matching '('",
            self.start,
            self.end,
            "remove it, or add the '(' that it closes",
        )
