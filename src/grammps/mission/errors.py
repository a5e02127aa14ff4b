"""Errors in mission text: where they are and what was expected, written for people.

A :class:`MissionSyntaxError` prints as one paragraph::

    plan.mission:1:4: empty parentheses: 'R1()' has no goals
      R1()
        ^^
    write the goals inside the parentheses, e.g. R1(G1)

that is ``source:line:column: message``, the offending line, a caret under the spot, and a
last line saying what was expected or how to fix it.
"""

from __future__ import annotations

import unicodedata
from typing import Any

from grammps.errors import InputError

__all__ = ["MissionNameError", "MissionSyntaxError"]


_MAX_SHOWN = 100  # longest part of a source line shown under the message


def _display(line: str) -> str:
    """``line`` made safe to print: no control characters, no trailing carriage return."""
    line = line.rstrip("\r")
    return "".join(c if c == "\t" or c.isprintable() else "\N{REPLACEMENT CHARACTER}" for c in line)


def _width(c: str) -> int:
    if c == "\t":
        return 0  # copied as a tab, see _caret
    if unicodedata.combining(c):
        return 0
    return 2 if unicodedata.east_asian_width(c) in ("W", "F") else 1


def _caret(line: str, start: int, stop: int) -> str:
    """The caret line under ``line[start:stop]`` (0-based), aligned also past tabs."""
    pad = "".join("\t" if c == "\t" else " " * _width(c) for c in line[:start])
    n = sum(max(1, _width(c)) for c in line[start:stop])
    return pad + "^" * max(1, n)


def _rebuild(cls: type[MissionSyntaxError], state: dict[str, Any]) -> MissionSyntaxError:
    err = cls.__new__(cls)
    err.__dict__.update(state)
    err.args = (state["message"],)
    return err


class MissionSyntaxError(InputError):
    """A mission text that is not a mission: malformed, or naming robots/goals wrongly.

    Parameters
    ----------
    message
        What is wrong, in a few words (the first line of ``str(err)``).
    source
        The name of the text: a file name, or ``"<mission>"``.
    line, column
        Where, 1-based; the column counts characters (code points).
    line_text
        The source line at ``line`` (without its newline), shown under the message.
    end_column
        One past the last column of the offending spot on ``line`` (default: one character).
    hint
        The last line: what was expected there, or how to fix it.
    """

    message: str
    source: str
    line: int
    column: int
    end_column: int
    line_text: str
    hint: str | None

    def __init__(
        self,
        message: str,
        *,
        source: str,
        line: int,
        column: int,
        line_text: str,
        end_column: int | None = None,
        hint: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.source = source
        self.line = line
        self.column = column
        self.line_text = line_text
        self.end_column = column + 1 if end_column is None or end_column <= column else end_column
        self.hint = hint

    def __str__(self) -> str:
        shown = _display(self.line_text)
        start = min(self.column - 1, len(shown))
        stop = min(self.end_column - 1, len(shown))
        if len(shown) > _MAX_SHOWN:  # a window around the spot
            left = max(0, min(start - _MAX_SHOWN // 2, len(shown) - _MAX_SHOWN))
            right = left + _MAX_SHOWN
            cut_left = "…" if left > 0 else ""
            shown = cut_left + shown[left:right] + ("…" if right < len(shown) else "")
            start = start - left + len(cut_left)
            stop = min(stop - left + len(cut_left), start + _MAX_SHOWN // 2)
        parts = [
            f"{self.source}:{self.line}:{self.column}: {self.message}",
            "  " + shown,
            "  " + _caret(shown, start, stop),
        ]
        if self.hint:
            parts.append(self.hint)
        return "\n".join(parts)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (type(self), dict(self.__dict__)))


class MissionNameError(MissionSyntaxError):
    """A well-formed mission that names an unknown robot or goal, or one in the wrong place.

    Besides the fields of :class:`MissionSyntaxError` it carries ``name`` (the offending name),
    ``role`` (``"robot"`` or ``"goal"``: what its position needs) and ``suggestions`` (close
    known names, best first).
    """

    name: str
    role: str
    suggestions: tuple[str, ...]

    def __init__(
        self,
        message: str,
        *,
        name: str,
        role: str,
        suggestions: tuple[str, ...] = (),
        source: str,
        line: int,
        column: int,
        line_text: str,
        end_column: int | None = None,
        hint: str | None = None,
    ) -> None:
        super().__init__(
            message,
            source=source,
            line=line,
            column=column,
            line_text=line_text,
            end_column=end_column,
            hint=hint,
        )
        self.name = name
        self.role = role
        self.suggestions = suggestions
