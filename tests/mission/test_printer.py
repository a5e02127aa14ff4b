"""The canonical printer, and the round trips between it and the parser."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grammps.mission.ast import And, Goal, Mission, Or, Robot, Task, Then, goals_of, robots_of
from grammps.mission.parser import parse_mission
from grammps.mission.printer import format_mission
from mission.strategies import ALIASES, goal_exprs, missions, names, robot_exprs, spellings

R1, R2, R3 = Robot("R1"), Robot("R2"), Robot("R3")
G1, G2, G3, G4 = (Goal(f"G{i}") for i in range(1, 5))


@pytest.mark.parametrize(
    ("text", "canonical"),
    [
        (
            "(R1 | R2)(G1 & G2 & G3 & G4) -> (R1 & R2)(G5)",
            "(R1 | R2)(G1 & G2 & G3 & G4) -> (R1 & R2)(G5)",
        ),
        ("((R1 & R2) | R3)(G1 -> (G2 | G3))", "(R1 & R2 | R3)(G1 -> G2 | G3)"),
        ("(R1 or R2)(G1 and G2) then R1(G3)", "(R1 | R2)(G1 & G2) -> R1(G3)"),
        ("R1(G1∧G2∨G3→G4⇒G5)", "R1(G1 & G2 | G3 -> G4 -> G5)"),
        ("((R1))((G1))", "R1(G1)"),
        ("R1((G1 | G2) & G3)", "R1((G1 | G2) & G3)"),
        ("R1((G1 -> G2) | G3)", "R1((G1 -> G2) | G3)"),
        ("R1((G1 -> G2) & (G3 -> G4))", "R1((G1 -> G2) & (G3 -> G4))"),
        ("(R1(G1) -> R2(G2)) & R3(G3)", "(R1(G1) -> R2(G2)) & R3(G3)"),
        ("(R1(G1) | R2(G2)) & R3(G3)", "(R1(G1) | R2(G2)) & R3(G3)"),
        ("R1(G1) & R2(G2) | R3(G3)", "R1(G1) & R2(G2) | R3(G3)"),
        ("R1(G1) | (R2(G2) & R3(G3))", "R1(G1) | R2(G2) & R3(G3)"),
        ("R1(G1) -> (R2(G2) -> R3(G3))", "R1(G1) -> R2(G2) -> R3(G3)"),
        ("((R1 | R2) & R3)(G1)", "((R1 | R2) & R3)(G1)"),
        ("# comment\nR1(\n  G1 # first\n  -> G2\n)\n", "R1(G1 -> G2)"),
    ],
)
def test_canonical_form(text: str, canonical: str) -> None:
    assert format_mission(parse_mission(text)) == canonical


def test_sub_expressions_print_too() -> None:
    assert format_mission(R1) == "R1"
    assert format_mission(Or((R1, And((R2, R3))))) == "R1 | R2 & R3"
    assert format_mission(Then((G1, Or((G2, G3))))) == "G1 -> G2 | G3"


def test_non_flat_trees_keep_their_structure() -> None:
    # ast.py forbids an And directly in an And, but a Then under an And under a Then is fine
    m = Task(R1, Then((G1, And((G2, Then((G3, G4)))))))
    assert format_mission(m) == "R1(G1 -> G2 & (G3 -> G4))"
    assert parse_mission(format_mission(m)) == m


def test_reserved_words_cannot_be_printed() -> None:
    with pytest.raises(ValueError, match="reserved word"):
        format_mission(Task(Robot("and"), G1))


def test_deep_trees_print_without_recursion() -> None:
    goals: Goal | And | Or = G1
    for i in range(3000):
        goals = (And if i % 2 else Or)((goals, G2))
    text = format_mission(Task(R1, goals))
    assert text.count("(") == text.count(")") == 1501


# ------------------------------------------------------------------------------- properties


@settings(max_examples=400, deadline=None)
@given(missions())
def test_round_trip(m: Mission) -> None:
    text = format_mission(m)
    assert parse_mission(text) == m
    assert format_mission(parse_mission(text)) == text
    assert text.isascii()


@settings(max_examples=200, deadline=None)
@given(missions(robots=None, goals=None))
def test_round_trip_random_names(m: Mission) -> None:
    assert parse_mission(format_mission(m)) == m


@settings(max_examples=400, deadline=None)
@given(st.data())
def test_every_spelling_parses_to_the_same_tree(data: st.DataObject) -> None:
    m = data.draw(missions(), label="mission")
    text = data.draw(spellings(m), label="text")
    assert parse_mission(text) == m


@settings(max_examples=200, deadline=None)
@given(missions())
def test_all_aliases_at_once(m: Mission) -> None:
    canonical = format_mission(m)
    for index in range(1, 4):
        # replace every canonical operator by its index-th alias (where there is one)
        text = canonical
        for spelled in ALIASES.values():
            alias = spelled[min(index, len(spelled) - 1)]
            text = text.replace(f" {spelled[0]} ", f" {alias} ")
        assert parse_mission(text) == m


@settings(max_examples=200, deadline=None)
@given(missions(max_leaves=3))
def test_known_names_accept_their_own_mission(m: Mission) -> None:
    assert parse_mission(format_mission(m), robots=robots_of(m), goals=goals_of(m)) == m


@settings(max_examples=200, deadline=None)
@given(robot_exprs(), goal_exprs(), names())
def test_a_task_wraps_any_robot_and_goal_expression(
    robots: Robot | And | Or, goals: Goal | And | Or | Then, name: str
) -> None:
    m = Task(robots, goals)
    assert parse_mission(format_mission(m)) == m
    alone = Task(Robot(name), Goal(name))
    assert format_mission(alone) == f"{name}({name})"
