"""Deep and long missions: every walk on the parse path survives any depth and any length.

A mission nested deeper than :data:`~grammps.mission.parser.MAX_DEPTH` is refused with a
:class:`MissionSyntaxError` (line, column, caret), whatever its shape and wherever the error
sits; error messages that quote a part of the text quote it at any depth; long flat missions
(ten thousand goals) parse in near-linear time. Checked at fixed depths up to 100,000 and with
Hypothesis over random shapes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grammps.cli import main
from grammps.mission.ast import And, Expr, Goal, Or, Robot, Task, Then, goals_of, robots_of
from grammps.mission.compile import compile_mission
from grammps.mission.errors import MissionSyntaxError
from grammps.mission.parser import MAX_DEPTH, MAX_MISSION_CHARS, parse_mission
from grammps.mission.printer import format_mission

DEPTHS = [MAX_DEPTH + 1, 990, 1_000, 5_000, 100_000]
#: Shapes the parser itself must read to the end before it can tell (no deep pairs of
#: parentheses to refuse at once): at 100,000 levels a few seconds each, so marked slow.
_READ_TO_THE_END = {
    "task applied again and again",
    "unclosed parentheses",
    "unclosed goal parentheses",
}

D = Callable[[int], str]


def _wrap(n: int, inner: str) -> str:
    return "(" * n + inner + ")" * n


#: Shapes of deep text; each is refused at any depth above the limit.
SHAPES: dict[str, D] = {
    "parenthesised mission": lambda n: _wrap(n, "R1(G1)"),
    "parenthesised goals": lambda n: "R1(" + _wrap(n, "G1") + ")",
    "parenthesised robots": lambda n: _wrap(n, "R1") + "(G1)",
    "nested conjunctions": lambda n: "(R1(G1) & " * n + "R1(G2)" + ")" * n,
    "nested goal choices": lambda n: "R1(" + "(G1 | " * n + "G2" + ")" * n + ")",
    "alternating operators": lambda n: (
        "".join(f"(R1(G{i % 3}) {('&', '|', '->')[i % 3]} " for i in range(n)) + "R1(G0)" + ")" * n
    ),
    "task applied again and again": lambda n: "R1" + "(G1)" * n,
    "task nested in goals": lambda n: "R1(R2(" + _wrap(n, "G1") + "))",
    "task among robots": lambda n: "(R1(" + _wrap(n, "G1") + "))(G1)",
    "goal where a task belongs, deep neighbour": lambda n: "G1 & R1(" + _wrap(n, "G2") + ")",
    "robot where a task belongs, deep neighbour": lambda n: "R2 | R1(" + _wrap(n, "G2") + ")",
    "sequence of robots, deep goals": lambda n: "(R1 -> R2)(" + _wrap(n, "G1") + ")",
    "unclosed parentheses": lambda n: "(" * n + "R1(G1)",
    "unclosed goal parentheses": lambda n: "R1(" + "(" * n + "G1",
    "unopened parentheses": lambda n: "R1(G1)" + ")" * n,
    "one ')' too many": lambda n: _wrap(n, "R1(G1)") + ")",
    "error at the bottom": lambda n: _wrap(n, "R1(G1 G2)"),
    "error after the nest": lambda n: _wrap(n, "R1(G1)") + " G2",
    "empty parentheses at the bottom": lambda n: "R1(" + _wrap(n, "") + ")",
    "operator with nothing after it": lambda n: _wrap(n, "R1(G1) &"),
    "unknown character at the bottom": lambda n: _wrap(n, "R1(G1 ; G2)"),
    "unknown names at depth": lambda n: "R1(" + _wrap(n, "Gx") + ")",
    "deep over many lines": lambda n: "(\n" * n + "R1(G1)" + "\n)" * n,
}


def _refused(text: str, **kwargs: object) -> MissionSyntaxError:
    """Parse ``text``, expecting a MissionSyntaxError; check it points at a real spot."""
    with pytest.raises(MissionSyntaxError) as info:
        parse_mission(text, source="deep.mission", **kwargs)  # type: ignore[arg-type]
    e = info.value
    lines = text.split("\n")
    assert 1 <= e.line <= len(lines)
    assert e.line_text == lines[e.line - 1]
    assert 1 <= e.column <= len(e.line_text) + 1
    shown = str(e).split("\n")
    assert shown[0] == f"deep.mission:{e.line}:{e.column}: {e.message}"
    assert "^" in shown[2] and not shown[2].strip("\t ^")
    assert len(str(e)) < 2_000  # a window of the line, not the whole text
    return e


@pytest.mark.parametrize(
    ("shape", "depth"),
    [
        pytest.param(shape, depth, marks=[pytest.mark.slow] if slow else [])
        for shape in SHAPES
        for depth in DEPTHS
        for slow in [depth > 10_000 and shape in _READ_TO_THE_END]
    ],
)
def test_deep_text_is_refused_not_crashed(shape: str, depth: int) -> None:
    _refused(SHAPES[shape](depth), robots=["R1", "R2"], goals=["G0", "G1", "G2"])
    _refused(SHAPES[shape](depth))  # without known names too


@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 1_000, 100_000])
def test_the_limit_is_named_with_its_place(depth: int) -> None:
    message = f"the mission is nested too deeply (more than {MAX_DEPTH} levels)"
    e = _refused(_wrap(depth, "R1(G1)"))
    assert e.message == message
    assert (e.line, e.column) == (1, MAX_DEPTH + 1)  # the first '(' past the limit
    e = _refused("R1(G1) &\n  " + _wrap(depth, "R2(G2)"))
    assert e.message == message and (e.line, e.column) == (2, MAX_DEPTH + 3)


def test_operators_count_towards_the_limit() -> None:
    """Each '(' holding an operator is two levels: 60 of them are too deep, 40 are not."""
    deep = "(R1(G1) & " * 60 + "R1(G2)" + ")" * 60  # 61 pairs of parentheses deep
    e = _refused(deep)
    assert "nested too deeply" in e.message and e.line == 1
    shallow = "(R1(G1) & " * 40 + "R1(G2)" + ")" * 40
    assert isinstance(parse_mission(shallow), And)


def test_parentheses_in_comments_do_not_count() -> None:
    text = "R1(G1) # " + "(" * 500 + ")" * 500 + "\n& R2(G2)"
    assert parse_mission(text) == And(
        (Task(Robot("R1"), Goal("G1")), Task(Robot("R2"), Goal("G2")))
    )


def test_up_to_the_limit_parses() -> None:
    """Nesting within the limit parses, in every position."""
    n = MAX_DEPTH - 2
    assert parse_mission(_wrap(n, "R1(G1)")) == Task(Robot("R1"), Goal("G1"))
    assert parse_mission("R1(" + _wrap(n - 2, "G1") + ")") == Task(Robot("R1"), Goal("G1"))
    assert parse_mission(_wrap(n - 2, "R1") + "(G1)") == Task(Robot("R1"), Goal("G1"))
    mixed = "R1(" + "".join(f"(G{i} {'&|'[i % 2]} " for i in range(n // 2 - 2)) + "G0"
    m = parse_mission(mixed + ")" * (n // 2 - 2) + ")")
    assert isinstance(m, Task)
    assert parse_mission(format_mission(m)) == m


@pytest.mark.parametrize("kind", ["mission", "goals"])
def test_deepest_accepted_mission_compiles_and_plans(kind: str, tmp_path: Path) -> None:
    """The deepest mission the parser accepts goes through compile and plan (CLI, in-process).

    Names are the built-in slide example's (robots R1, R2; goals G1 to G5).
    """
    k = (MAX_DEPTH - 4) // 2
    if kind == "mission":
        text = "".join(f"(R{1 + i % 2}(G{1 + i % 5}) {'&|'[i % 2]} " for i in range(k))
        text += "R2(G5)" + ")" * k
    else:
        text = "R1(" + "".join(f"(G{1 + i % 5} {('&', '->')[i % 2]} " for i in range(k))
        text += "G5" + ")" * k + ")"
    parse_mission(text)  # within the limit
    f = tmp_path / "deep.mission"
    f.write_text(text, encoding="utf-8")
    assert main(["compile", f"@{f}"]) == 0
    assert main(["compile", "--json", f"@{f}"]) == 0
    assert main(["plan", "--json", "--time-limit", "0.5", f"@{f}"]) in (0, 1)


def test_deep_mission_file_through_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "deep.mission"
    f.write_text(_wrap(50_000, "R1(G1)"), encoding="utf-8")
    for command in ("compile", "plan"):
        assert main([command, f"@{f}"]) == 2
        err = capsys.readouterr().err
        assert "nested too deeply" in err and str(f) in err and "Traceback" not in err


# ----------------------------------------------------------------------- random deep shapes

_OPEN = st.sampled_from(["(", "(G1 & ", "(G1 | ", "(G1 -> ", "(R1(G1) & ", "R1(", "R1 & (", " "])
_CLOSE = st.sampled_from([")", ")", ")", "", " )", ")(G1)", ") & G2"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    opens=st.lists(_OPEN, min_size=1, max_size=8),
    depth=st.integers(0, 3_000),
    core=st.sampled_from(["R1(G1)", "G1", "R1", "", "R1(G1 G2)", "R1(Gx)", "&", "R1(R2(G1))"]),
    closes=st.lists(_CLOSE, min_size=1, max_size=8),
    extra=st.integers(-3, 3),
)
def test_random_deep_shapes(
    opens: list[str], depth: int, core: str, closes: list[str], extra: int
) -> None:
    """Whatever the shape, a deep text parses (and prints back) or fails with its own error."""
    left = "".join(opens[i % len(opens)] for i in range(depth))
    right = "".join(closes[i % len(closes)] for i in range(max(0, depth + extra)))
    text = left + core + right
    try:
        m = parse_mission(text, source="deep.mission", robots=["R1", "R2"], goals=["G1", "G2"])
    except MissionSyntaxError as e:
        assert str(e).startswith(f"deep.mission:{e.line}:{e.column}: ")
        return
    assert parse_mission(format_mission(m)) == m


# ----------------------------------------------------------------------- trees built in code


def _deep_tree(depth: int) -> Task:
    goals: Expr = Goal("G0")
    for i in range(depth):
        op = (And, Or, Then)[i % 3]
        goals = op((Goal(f"G{i + 1}"), goals))
    robots: Expr = Robot("R0")
    for i in range(depth):
        robots = (And, Or)[i % 2]((Robot(f"R{i + 1}"), robots))
    return Task(robots, goals)  # type: ignore[arg-type]


@pytest.mark.parametrize("depth", [1_000, 20_000])
def test_walks_of_deep_trees(depth: int) -> None:
    """Names and the printer walk trees of any depth (built in code, not parsed)."""
    t = _deep_tree(depth)
    assert goals_of(t) == [f"G{i}" for i in range(depth, -1, -1)]
    assert robots_of(t) == [f"R{i}" for i in range(depth, -1, -1)]
    text = format_mission(t)
    assert text.count("(") == text.count(")") and len(text) > 4 * depth
    e = _refused(text)  # too deep to read back: refused, not crashed
    assert "nested too deeply" in e.message


def test_parsed_deep_mission_compiles() -> None:
    m = parse_mission("R1(" + "".join(f"(G{i} & " for i in range(40)) + "G40" + ")" * 41)
    assert len(compile_mission(m).components) >= 1


# ----------------------------------------------------------------------- long flat missions


def _timed(f: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


@pytest.mark.parametrize(
    "make",
    [
        lambda n: " & ".join(f"R1(G{i})" for i in range(n)),
        lambda n: "R1(" + " & ".join(f"G{i}" for i in range(n)) + ")",
        lambda n: "R1(" + " -> ".join(f"G{i}" for i in range(n)) + ")",
        lambda n: " -> ".join(f"R1(G{i})" for i in range(n)),
        lambda n: "\n".join(f"R1(G{i}) &" for i in range(n)) + " R1(G)",
    ],
    ids=["and of tasks", "and of goals", "sequence of goals", "sequence of tasks", "lines"],
)
def test_long_flat_missions_parse_in_near_linear_time(make: Callable[[int], str]) -> None:
    n = 10_000
    goals = [f"G{i}" for i in range(n)] + ["G"]
    small_text, large_text = make(n // 10), make(n)
    small = min(_timed(lambda: parse_mission(small_text, goals=goals)) for _ in range(3))
    m = parse_mission(large_text, robots=["R1"], goals=goals)
    assert len(goals_of(m)) >= n
    large = min(_timed(lambda: parse_mission(large_text, goals=goals)) for _ in range(2))
    # Quadratic work would make 10,000 goals a hundred times dearer than 1,000: allow 30x
    # (the best of two runs, against timer noise and collector pauses on a busy machine).
    assert large < max(30 * small, 2.0)
    assert large < 10.0


def test_many_wrong_names_report_the_first_fast() -> None:
    """Thousands of unknown names: the first is reported, without a message for each."""
    n = 5_000
    text = "R1(" + " & ".join(f"X{i}" for i in range(n)) + ")"
    t0 = time.perf_counter()
    e = _refused(text, robots=["R1"], goals=[f"G{i}" for i in range(n)])
    assert time.perf_counter() - t0 < 10.0
    assert e.message == "unknown goal 'X0'" and e.column == 4


# ----------------------------------------------------------------------- too much text


def test_text_longer_than_the_limit_is_refused_at_once() -> None:
    text = "R1(G1) & " * (MAX_MISSION_CHARS // 9) + "R1(G1)" + " " * 20
    assert len(text) > MAX_MISSION_CHARS
    t0 = time.perf_counter()
    e = _refused(text)
    assert time.perf_counter() - t0 < 2.0  # refused before the parser reads it
    assert "characters long" in e.message and e.column == MAX_MISSION_CHARS + 1


def test_mission_files_are_read_only_so_far(tmp_path: Path) -> None:
    from grammps.errors import InputError
    from grammps.mission.parser import read_mission_arg

    if Path("/dev/zero").exists():
        with pytest.raises(InputError, match="longer than"):
            read_mission_arg("@/dev/zero")  # endless: read up to the limit, then refused
    big = tmp_path / "big.mission"
    big.write_text("R1(G1) & " * (MAX_MISSION_CHARS // 9 + 1), encoding="utf-8")
    with pytest.raises(InputError, match="longer than"):
        read_mission_arg(f"@{big}")
    with pytest.raises(InputError, match="cannot read mission file"):
        read_mission_arg("@no\0such.mission")  # a NUL in the name (only in-process)
    ok = tmp_path / "ok.mission"
    ok.write_text("\ufeffR1(G1)\n", encoding="utf-8")
    assert read_mission_arg(f"@{ok}") == ("R1(G1)\n", str(ok))
