"""Fuzzing the parser: whatever the text, it returns a mission or raises its own error."""

from __future__ import annotations

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from grammps.mission.ast import Mission
from grammps.mission.errors import MissionNameError, MissionSyntaxError
from grammps.mission.parser import parse_mission
from grammps.mission.printer import format_mission
from mission.strategies import missions, names, token_soups

FUZZ = settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FEWER = settings(FUZZ, max_examples=300)


def check(text: str, **kwargs: object) -> Mission | MissionSyntaxError:
    """Parse ``text``; on success check the round trip, on failure check the error's fields."""
    try:
        m = parse_mission(text, source="fuzz.mission", **kwargs)  # type: ignore[arg-type]
    except MissionSyntaxError as e:
        lines = text.split("\n")
        assert 1 <= e.line <= len(lines), (e.line, text)
        assert e.line_text == lines[e.line - 1]
        assert 1 <= e.column <= len(e.line_text) + 1, (e.column, e.line_text)
        assert e.column < e.end_column <= len(e.line_text) + 2
        shown = str(e).split("\n")
        assert shown[0] == f"fuzz.mission:{e.line}:{e.column}: {e.message}"
        assert len(shown) == 4 and e.hint and shown[3] == e.hint
        assert "^" in shown[2] and not shown[2].strip("\t ^")
        assert all(c.isprintable() or c == "\t" for line in shown for c in line)
        return e
    assert parse_mission(format_mission(m)) == m
    return m


@FUZZ
@given(st.text(max_size=40))
@example("")
@example("\x00")
@example("R1(G1)\udcff")
def test_any_text(text: str) -> None:
    check(text)


@FUZZ
@given(st.binary(max_size=40))
def test_any_bytes(data: bytes) -> None:
    check(data.decode("utf-8", errors="surrogateescape"))
    check(data.decode("latin-1"))


@FUZZ
@given(token_soups())
@example("R1(G1)(G2)")
@example("((((")
@example("))))")
@example("R1(G1) and and")
def test_token_soups(text: str) -> None:
    check(text)


@FEWER
@given(token_soups())
def test_token_soups_with_known_names(text: str) -> None:
    result = check(text, robots=["R1", "R2"], goals=["G1", "G2"])
    if isinstance(result, MissionNameError):
        assert result.role in ("robot", "goal")
        assert result.name not in (["R1", "R2"] if result.role == "robot" else ["G1", "G2"])


@st.composite
def mutated(draw: st.DrawFn) -> str:
    """A valid mission's text with a few characters deleted, inserted or swapped."""
    text = format_mission(draw(missions(max_leaves=3)))
    rng = draw(st.randoms(use_true_random=True))
    for _ in range(rng.randint(1, 3)):
        i = rng.randrange(len(text) + 1)
        kind = rng.choice(["delete", "insert", "swap"])
        if kind == "delete":
            text = text[:i] + text[i + 1 :]
        elif kind == "insert":
            text = text[:i] + rng.choice("()&|->RG1 \n#x") + text[i:]
        elif i + 1 < len(text):
            text = text[:i] + text[i + 1] + text[i] + text[i + 2 :]
    return text


@FEWER
@given(mutated())
def test_mutated_missions(text: str) -> None:
    check(text)


@FEWER
@given(st.lists(names(), min_size=1, max_size=4), token_soups())
def test_known_name_lists_of_any_names(known: list[str], text: str) -> None:
    check(text, robots=known, goals=known)
