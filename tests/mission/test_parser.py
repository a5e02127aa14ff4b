"""The mission parser: syntax, aliases, positions, names, and the errors people see."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from grammps.errors import InputError
from grammps.mission.ast import And, Goal, Or, Robot, Span, Task, Then
from grammps.mission.errors import MissionNameError, MissionSyntaxError
from grammps.mission.parser import MAX_DEPTH, RESERVED_WORDS, parse_mission, read_mission_arg

R1, R2, R3 = Robot("R1"), Robot("R2"), Robot("R3")
G1, G2, G3, G4, G5 = (Goal(f"G{i}") for i in range(1, 6))


def error(text: str, **kwargs: object) -> MissionSyntaxError:
    with pytest.raises(MissionSyntaxError) as info:
        parse_mission(text, **kwargs)  # type: ignore[arg-type]
    return info.value


# ------------------------------------------------------------------------------ valid missions


class TestSyntax:
    def test_spec_examples(self) -> None:
        assert parse_mission("(R1 | R2)(G1 & G2 & G3 & G4) -> (R1 & R2)(G5)") == Then(
            (Task(Or((R1, R2)), And((G1, G2, G3, G4))), Task(And((R1, R2)), G5))
        )
        assert parse_mission("((R1 & R2) | R3)(G1 -> (G2 | G3))") == Task(
            Or((And((R1, R2)), R3)), Then((G1, Or((G2, G3))))
        )
        assert parse_mission("R1(G1 & G2 & G3)") == Task(R1, And((G1, G2, G3)))

    def test_single_task(self) -> None:
        assert parse_mission("R1(G1)") == Task(R1, G1)
        assert parse_mission("  R1 ( G1 )  ") == Task(R1, G1)

    @pytest.mark.parametrize(
        ("op", "node"),
        [
            ("&", And),
            ("and", And),
            ("∧", And),
            ("|", Or),
            ("or", Or),
            ("∨", Or),
            ("->", Then),
            ("then", Then),
            ("→", Then),
            ("⇒", Then),
        ],
    )
    def test_every_alias_in_every_position(self, op: str, node: type) -> None:
        goals = parse_mission(f"R1(G1 {op} G2)")
        assert goals == Task(R1, node((G1, G2)))
        missions = parse_mission(f"R1(G1) {op} R2(G2)")
        assert missions == node((Task(R1, G1), Task(R2, G2)))
        if node is not Then:
            assert parse_mission(f"(R1 {op} R2)(G1)") == Task(node((R1, R2)), G1)

    def test_symbol_aliases_need_no_spaces(self) -> None:
        assert parse_mission("R1(G1∧G2∨G3→G4⇒G5)") == parse_mission("R1(G1 & G2 | G3 -> G4 -> G5)")
        assert parse_mission("R1(G1)&R2(G2)|R3(G3)->R1(G4)") == parse_mission(
            "R1(G1) & R2(G2) | R3(G3) -> R1(G4)"
        )

    def test_precedence_and_binds_tighter_than_or_tighter_than_then(self) -> None:
        assert parse_mission("R1(G1 -> G2 | G3 & G4)") == Task(
            R1, Then((G1, Or((G2, And((G3, G4))))))
        )
        assert parse_mission("R1(G1 & G2 | G3 -> G4)") == Task(
            R1, Then((Or((And((G1, G2)), G3)), G4))
        )
        assert parse_mission("(R1 | R2 & R3)(G1)") == Task(Or((R1, And((R2, R3)))), G1)

    def test_parentheses_override_precedence(self) -> None:
        assert parse_mission("R1((G1 -> G2) & G3)") == Task(R1, And((Then((G1, G2)), G3)))
        assert parse_mission("((R1 | R2) & R3)(G1)") == Task(And((Or((R1, R2)), R3)), G1)

    def test_chains_are_flat_and_left_to_right(self) -> None:
        assert parse_mission("R1(G1 -> G2 -> G3 -> G4)") == Task(R1, Then((G1, G2, G3, G4)))
        assert parse_mission("R1(G1 | G2 | G3)") == Task(R1, Or((G1, G2, G3)))

    def test_flattens_through_parentheses(self) -> None:
        flat = Task(R1, And((G1, G2, G3, G4)))
        assert parse_mission("R1((G1 & G2) & (G3 & G4))") == flat
        assert parse_mission("R1(G1 & (G2 & (G3 & G4)))") == flat
        assert parse_mission("((R1 | (R2 | R3)))(G1)") == Task(Or((R1, R2, R3)), G1)
        assert parse_mission("(R1(G1) -> R2(G2)) -> (R3(G3))") == Then(
            (Task(R1, G1), Task(R2, G2), Task(R3, G3))
        )
        # different operators do not merge
        assert parse_mission("R1((G1 | G2) & G3)") == Task(R1, And((Or((G1, G2)), G3)))

    def test_redundant_parentheses(self) -> None:
        assert parse_mission("(((R1)))(((G1)))") == Task(R1, G1)
        assert parse_mission("((R1(G1)))") == Task(R1, G1)

    def test_comments_and_newlines(self) -> None:
        text = """
        # the trash run
        (R1 | R2)       # either robot
          (G1           # pick up
           -> G2)       # and drop
        then
        R3(G3)          # # nested hash
        """
        assert parse_mission(text) == Then((Task(Or((R1, R2)), Then((G1, G2))), Task(R3, G3)))
        assert parse_mission("R1(G1)#no space\n") == Task(R1, G1)
        assert parse_mission("R1(G1)\r\n& R2(G2)\r\n") == And((Task(R1, G1), Task(R2, G2)))

    def test_names(self) -> None:
        assert parse_mission("_(a_1)") == Task(Robot("_"), Goal("a_1"))
        assert parse_mission("Robot_007(Dock)") == Task(Robot("Robot_007"), Goal("Dock"))
        # a name may be both a robot and a goal: separate namespaces
        assert parse_mission("X(X)") == Task(Robot("X"), Goal("X"))

    def test_operator_words_are_reserved_but_only_exactly(self) -> None:
        assert frozenset({"and", "or", "then"}) == RESERVED_WORDS
        m = parse_mission("android(order & thenceforth & And & OR & THEN & and_ & or1)")
        assert m == Task(
            Robot("android"),
            And(
                tuple(Goal(n) for n in ["order", "thenceforth", "And", "OR", "THEN", "and_", "or1"])
            ),
        )
        for word in RESERVED_WORDS:
            with pytest.raises(MissionSyntaxError):
                parse_mission(f"R1({word})")
            with pytest.raises(MissionSyntaxError):
                parse_mission(f"{word}(G1)")

    def test_word_operators_need_separation_from_names(self) -> None:
        # "G1andG2" is one name, not G1 & G2
        assert parse_mission("R1(G1andG2)") == Task(R1, Goal("G1andG2"))
        # but parentheses separate them
        assert parse_mission("R1(G1)and(R2(G2))") == And((Task(R1, G1), Task(R2, G2)))
        assert error("(R1)and(R2)(G1)").hint == (
            "a mission combines tasks R(G), robots R going to goals G: write R1(G) if 'R1' is "
            "a robot, or R(R1) if it is a goal, e.g. (R1 and R2)(G1)"
        )

    def test_unicode_whitespace(self) -> None:
        assert parse_mission("R1(G1\u00a0&\u2003G2)") == Task(R1, And((G1, G2)))


class TestSpans:
    def test_positions_of_every_node(self) -> None:
        m = parse_mission("(R1 | R2)(G1\n  & G2)")
        assert isinstance(m, Task)
        assert m.span == Span(1, 1, 2, 8)
        assert m.robots.span == Span(1, 2, 1, 9)
        assert isinstance(m.robots, Or)
        assert m.robots.parts[1].span == Span(1, 7, 1, 9)
        assert m.goals.span == Span(1, 11, 2, 7)
        assert isinstance(m.goals, And)
        assert m.goals.parts[1].span == Span(2, 5, 2, 7)

    def test_spans_do_not_count_in_equality(self) -> None:
        assert parse_mission("R1(G1)") == parse_mission("\n\n   R1(  G1 )")


class TestKnownNames:
    robots = ("R1", "R2", "R3")
    goals = ("G1", "G2", "G3", "G4", "G5")

    def parse(self, text: str) -> object:
        return parse_mission(text, robots=self.robots, goals=self.goals, source="s.mission")

    def name_error(self, text: str) -> MissionNameError:
        with pytest.raises(MissionNameError) as info:
            self.parse(text)
        return info.value

    def test_known_names_pass(self) -> None:
        assert self.parse("(R1 | R3)(G1 & G5)") == Task(Or((R1, R3)), And((G1, G5)))

    def test_any_collection_works(self) -> None:
        assert parse_mission("R1(G1)", robots={"R1"}, goals=iter_names("G1")) == Task(R1, G1)

    def test_unknown_robot_with_suggestion(self) -> None:
        e = self.name_error("R1(G1) & r2(G2)")
        assert (e.line, e.column, e.name, e.role) == (1, 10, "r2", "robot")
        assert e.suggestions[0] == "R2"
        assert e.message == "unknown robot 'r2'"
        assert e.hint == "did you mean R2? (known robots: R1, R2, R3)"

    def test_unknown_goal_without_close_match_lists_the_known(self) -> None:
        e = self.name_error("R1(Kitchen)")
        assert e.message == "unknown goal 'Kitchen'"
        assert e.suggestions == ()
        assert e.hint == "known goals: G1, G2, G3, G4, G5"

    def test_long_lists_are_cut(self) -> None:
        goals = [f"G{i}" for i in range(1, 31)]
        with pytest.raises(MissionNameError) as info:
            parse_mission("R1(Z)", goals=goals)
        assert info.value.hint == "30 known goals: G1, G2, G3, G4, G5, G6, G7, G8, G9, G10, …"

    def test_no_names_at_all(self) -> None:
        with pytest.raises(MissionNameError) as info:
            parse_mission("R1(G1)", robots=[])
        assert info.value.hint == "there are no robots"

    def test_goal_used_as_robot(self) -> None:
        e = self.name_error("G1(G2)")
        assert e.message == "'G1' is a goal, not a robot"
        assert e.role == "robot"

    def test_robot_used_as_goal(self) -> None:
        e = self.name_error("R1(G1 -> R2)")
        assert e.message == "'R2' is a robot, not a goal"
        assert (e.line, e.column, e.end_column) == (1, 10, 12)

    def test_only_the_given_namespace_is_checked(self) -> None:
        assert parse_mission("Anyone(G1)", goals=["G1"]) == Task(Robot("Anyone"), G1)
        assert parse_mission("R1(Anywhere)", robots=["R1"]) == Task(R1, Goal("Anywhere"))

    def test_first_name_error_in_text_order(self) -> None:
        e = self.name_error("R1(G1 & X)\n& R9(Y)")
        assert e.name == "X"

    def test_structural_errors_come_before_name_errors(self) -> None:
        e = error("R9(G1) & G2", robots=self.robots, goals=self.goals)
        assert not isinstance(e, MissionNameError)
        assert e.message == "'G2' is a goal, not a task"

    def test_bare_names_use_the_scenario_roles(self) -> None:
        e = error("R2 & R1(G1)", robots=self.robots, goals=self.goals)
        assert e.message == "'R2' is a robot, not a task"
        assert e.hint is not None and "(R2 & R1)(G1)" in e.hint
        e = error("R1(G1) & G2", robots=self.robots, goals=self.goals)
        assert e.hint is not None and "R1(G1 & G2)" in e.hint


def iter_names(*names: str) -> frozenset[str]:
    return frozenset(names)


# ----------------------------------------------------------------------------- malformed texts

# (text, line, column, message, words that the hint must contain)
MALFORMED: list[tuple[str, int, int, str, str]] = [
    ("", 1, 1, "the mission is empty", "R1(G1)"),
    ("  # just a comment\n\n", 1, 1, "the mission is empty", "R(G)"),
    ("R1()", 1, 3, "empty parentheses: 'R1()' has no goals", "R1(G1)"),
    ("(R1 | R2)()", 1, 10, "empty parentheses: '(R1 | R2)()' has no goals", "(R1 | R2)(G1)"),
    ("()", 1, 1, "empty parentheses: '()' holds nothing", "expected"),
    ("R1(G1) & ()", 1, 10, "empty parentheses: '()' holds nothing", "expected"),
    ("R1(G1) & G2", 1, 10, "'G2' is not a task", "R1(G1 & G2)"),
    ("R1(G1) -> R2(G2) -> G3", 1, 21, "'G3' is not a task", "R2(G2 -> G3)"),
    ("R1(G1 | G3) & G2", 1, 15, "'G2' is not a task", "R1((G1 | G3) & G2)"),
    ("R1(G1 & G3) | G2", 1, 15, "'G2' is not a task", "R1(G1 & G3 | G2)"),
    ("R1 & (R2 | R3)(G1)", 1, 1, "'R1' is not a task", "(R1 & (R2 | R3))(G1)"),
    ("R1 -> R2(G1)", 1, 1, "'R1' is not a task", "R(R1) if it is a goal"),
    ("G1", 1, 1, "'G1' is not a task", "R(G1)"),
    ("R1 & R2(G1)", 1, 1, "'R1' is not a task", "(R1 & R2)(G1)"),
    ("R1(G1) & R1", 1, 10, "'R1' is a robot, not a task", "R1(G)"),
    ("R1(G1) & G1", 1, 10, "'G1' is a goal, not a task", "R(G1)"),
    ("(G1 | G2)", 1, 2, "'G1' is not a task", "R(G1)"),
    ("R1(R2(G1))", 1, 4, "tasks cannot be nested: 'R2(G1)' stands where goals are expected", "->"),
    ("R1(G1 & (R2(G2)))", 1, 10, "tasks cannot be nested", "R1(…)"),
    ("R1(G1)(G2)", 1, 7, "a task applied twice: 'R1(G1)' is already a task", "R1(G1 -> G2)"),
    ("R1(G1)\n(G2)", 2, 1, "a task applied twice", "joined with"),
    ("(R1(G1))(G2)", 1, 9, "a task applied twice", "R1(G1 -> G2)"),
    ("(R1 | R2)(G1 & G2)(G3)", 1, 19, "a task applied twice", "(R1 | R2)(G1 & G2 -> G3)"),
    ("R1(G1 -> G2)(G3 | G4)", 1, 13, "a task applied twice", "R1(G1 -> G2 -> G3 | G4)"),
    ("(R1(G1) | R2)(G3)", 1, 2, "a task cannot stand among robots: 'R1(G1)' is a task", "'|'"),
    ("(R1 -> R2)(G1)", 1, 5, "'->' cannot combine robots", "R1(G1) -> R2(G2)"),
    ("(R1 | R2 then R3)(G1)", 1, 10, "'then' cannot combine robots", "'&'"),
    ("(R1 ⇒ R2)(G1)", 1, 5, "'⇒' cannot combine robots", "'|'"),
    ("R1(G1", 1, 3, "unbalanced parentheses: this '(' is never closed", "')'"),
    ("R1((G1 & G2)", 1, 3, "unbalanced parentheses: this '(' is never closed", "')'"),
    ("((R1(G1)", 1, 2, "unbalanced parentheses: 2 of them are never closed", "')'"),
    ("R1(", 1, 3, "unbalanced parentheses: this '(' is never closed", "after 'R1('"),
    ("R1(G1))", 1, 7, "unbalanced parentheses: ')' has no matching '('", "remove"),
    (")R1(G1)", 1, 1, "unbalanced parentheses: ')' has no matching '('", "remove"),
    ("R1(G1) &", 1, 8, "the mission ends after '&'", "a task"),
    ("R1(G1) then\n# done\n", 1, 8, "the mission ends after 'then'", "a task"),
    ("R1(G1 |)", 1, 7, "'|' has nothing on its right before ')'", "a goal name"),
    ("& R1(G1)", 1, 1, "the mission cannot start with '&'", "a task"),
    ("R1(-> G1)", 1, 4, "'->' has nothing on its left", "after 'R1('"),
    ("R1(G1) & | R2(G2)", 1, 10, "two operators in a row: '&' then '|'", "between them"),
    ("R1(G1) && R2(G2)", 1, 8, "'&&' is not an operator", "single '&'"),
    ("R1(G1 || G2)", 1, 7, "'||' is not an operator", "single '|'"),
    ("R1 G1", 1, 4, "two names in a row: 'R1' then 'G1'", "R1(G1)"),
    ("R1(G1 G2)", 1, 7, "two names in a row: 'G1' then 'G2'", "'&'"),
    ("R1(G1) R2(G2)", 1, 8, "missing operator between 'R1(G1)' and 'R2'", "'->'"),
    ("R1(G1) AND R2(G2)", 1, 8, "missing operator", "lower-case: write 'and'"),
    ("R1(G1 Then G2)", 1, 7, "two names in a row", "lower-case: write 'then'"),
    ("R1(and)", 1, 4, "'and' has nothing on its left", "not names"),
    ("then(G1)", 1, 1, "the mission cannot start with 'then'", "not names"),
    ("R1(G1) $ R2(G2)", 1, 8, "unknown character '$'", "# comments"),
    ("R1(G1) - > R2(G2)", 1, 8, "unknown character '-'", "'->'"),
    ("R1(G1) => R2(G2)", 1, 8, "unknown character '='", "'->'"),
    ("R1(G1) — R2(G2)", 1, 8, "unknown character '—' (U+2014)", "'->'"),
    ("R1(G1) ＆ R2(G2)", 1, 8, "unknown character '＆' (U+FF06)", "not the ASCII '&'"),
    ("R1(G1), R2(G2)", 1, 7, "unknown character ','", "'&'"),
    ("R1[G1]", 1, 3, "unknown character '['", "round parentheses"),
    ("R1(!G1)", 1, 4, "unknown character '!'", "negation"),
    ("R1('G1')", 1, 4, 'unknown character "\'"', "quotes"),
    ("1R(G1)", 1, 1, "unknown character '1'", "start with a letter"),
    ("R1(Gé)", 1, 5, "unknown character 'é' (U+00E9)", "ASCII"),
    ("R1(G1)\x1b[0m", 1, 7, "unknown unprintable character U+001B", "# comments"),
    ("\ufeffR1(G1)", 1, 1, "unknown unprintable character U+FEFF", "invisible"),
    ("R1(G1\u200b)", 1, 6, "unknown unprintable character U+200B", "invisible"),
    ("R1: G1", 1, 3, "unknown character ':'", "R(G)"),
]


class TestErrors:
    @pytest.mark.parametrize(("text", "line", "column", "message", "hint"), MALFORMED)
    def test_message_and_position(
        self, text: str, line: int, column: int, message: str, hint: str
    ) -> None:
        e = error(text)
        assert e.message.startswith(message), e.message
        assert (e.line, e.column) == (line, column), str(e)
        assert e.hint is not None and hint in e.hint, e.hint
        assert type(e) is MissionSyntaxError

    def test_is_an_input_error(self) -> None:
        assert issubclass(MissionSyntaxError, InputError)
        assert issubclass(MissionNameError, MissionSyntaxError)

    def test_str_is_one_paragraph_with_caret(self) -> None:
        e = error("R1(G1) &\n  R2(G2) & G3 # oops", source="plan.mission")
        assert str(e) == (
            "plan.mission:2:12: 'G3' is not a task\n"
            "    R2(G2) & G3 # oops\n"
            "             ^^\n"
            "a mission combines tasks R(G), robots R going to goals G: write G3(G) if 'G3' is "
            "a robot, or R(G3) if it is a goal, e.g. R2(G2 & G3)"
        )

    def test_brief_example(self) -> None:
        e = error("R1(")
        assert str(e).splitlines()[-1] == (
            "expected a goal name or '(' after 'R1(', and a ')' to close it"
        )

    def test_caret_aligns_past_tabs_and_wide_characters(self) -> None:
        lines = str(error("\tR1(G1)\t$")).splitlines()
        assert lines[1] == "  \tR1(G1)\t$"
        assert lines[2] == "  \t      \t^"
        lines = str(error("R1(G1) # 机器人\n ＆ R3(G3)")).splitlines()
        assert lines[1:3] == ["   ＆ R3(G3)", "   ^^"]
        lines = str(error("R1(机器人)")).splitlines()  # non-ASCII letters are not names
        assert lines[2] == "     ^^"

    def test_long_lines_are_cut_around_the_spot(self) -> None:
        tasks = " & ".join(f"R{i}(G{i})" for i in range(100))
        lines = str(error(f"{tasks} & G9 & {tasks}")).splitlines()
        assert lines[0].startswith(f"<mission>:1:{len(tasks) + 4}: 'G9' is a goal, not a task")
        assert lines[1].startswith("  …") and lines[1].endswith("…")
        assert len(lines[1]) == 2 + 1 + 100 + 1
        assert lines[1][lines[2].index("^") :].startswith("G9 ")
        assert lines[2].endswith(" ^^")
        end = str(error(f"{tasks} $")).splitlines()
        assert end[1].startswith("  …") and end[1].endswith("$")
        assert end[2].index("^") == len(end[1]) - 1

    def test_control_characters_are_not_printed(self) -> None:
        text = str(error("R1(G1) \x1b[31m"))
        assert "\x1b" not in text
        assert "\N{REPLACEMENT CHARACTER}" in text

    def test_caret_stays_on_the_first_line_of_a_long_span(self) -> None:
        lines = str(error("R1(G1) & (R2\n | R3)")).splitlines()
        assert lines[0].startswith("<mission>:1:11: 'R2' is not a task")
        assert lines[2] == "            ^^"
        lines = str(error("R1(R2(G1 &\n G2))")).splitlines()
        assert lines[2] == "     ^^^^^^^"

    def test_crlf_lines(self) -> None:
        lines = str(error("R1(G1) &\r\nR2(G2) $\r\n")).splitlines()
        assert lines[0].startswith("<mission>:2:8:")
        assert lines[1] == "  R2(G2) $"

    def test_every_operator_spelling_of_the_grammar_is_known(self) -> None:
        from grammps.mission.parser import _OPERATORS, _lark

        literals = {
            t.pattern.value
            for t in _lark().terminals
            if t.pattern.type == "str" and t.name not in ("LPAR", "RPAR")
        }
        assert literals == set(_OPERATORS)

    def test_pickles(self) -> None:
        for e in (error("R1()"), error("R1(X)", goals=["G1"])):
            back = pickle.loads(pickle.dumps(e))
            assert type(back) is type(e)
            assert str(back) == str(e)
            assert back.__dict__ == e.__dict__

    def test_deep_nesting_is_an_error_not_a_crash(self) -> None:
        e = error("(" * 5000 + "R1(G1)" + ")" * 5000)
        assert "nested too deeply" in e.message
        deep = "R1(" + "(" * 5000 + "G1" + ")" * 5000 + ")"
        assert "nested too deeply" in error(deep).message
        unclosed = error("R1(" * 5000)
        assert unclosed.message.startswith("unbalanced parentheses")

    def test_reasonable_nesting_parses(self) -> None:
        depth = MAX_DEPTH // 3
        text = "R1(" + "(G1 & " * depth + "G2" + ")" * depth + ")"
        m = parse_mission(text)
        assert isinstance(m, Task)
        assert m.goals == And(tuple([G1] * depth + [G2]))

    def test_long_flat_missions(self) -> None:
        text = " & ".join(f"R{i}(G{i})" for i in range(3000))
        m = parse_mission(text)
        assert isinstance(m, And)
        assert len(m.parts) == 3000

    def test_not_a_string(self) -> None:
        with pytest.raises(TypeError):
            parse_mission(b"R1(G1)")  # type: ignore[arg-type]


# ------------------------------------------------------------------------------ command line


class TestReadMissionArg:
    def test_literal_text(self) -> None:
        assert read_mission_arg("R1(G1)") == ("R1(G1)", "<mission>")

    def test_file(self, tmp_path: Path) -> None:
        path = tmp_path / "trash.mission"
        path.write_text("# trash\nR1(G1 -> G2)\n", encoding="utf-8")
        text, source = read_mission_arg(f"@{path}")
        assert source == str(path)
        assert parse_mission(text, source=source) == Task(R1, Then((G1, G2)))

    def test_errors_name_the_file(self, tmp_path: Path) -> None:
        path = tmp_path / "bad.mission"
        path.write_text("R1(G1) &\n", encoding="utf-8")
        text, source = read_mission_arg(f"@{path}")
        with pytest.raises(MissionSyntaxError) as info:
            parse_mission(text, source=source)
        assert str(info.value).startswith(f"{path}:1:8: the mission ends after '&'")

    def test_byte_order_mark_is_skipped(self, tmp_path: Path) -> None:
        path = tmp_path / "bom.mission"
        path.write_bytes("\ufeffR1(G1)".encode())
        assert read_mission_arg(f"@{path}")[0] == "R1(G1)"

    def test_missing_file(self, tmp_path: Path) -> None:
        with pytest.raises(InputError, match=r"cannot read mission file '.*nope': No such file"):
            read_mission_arg(f"@{tmp_path / 'nope'}")

    def test_directory(self, tmp_path: Path) -> None:
        with pytest.raises(InputError, match="cannot read mission file"):
            read_mission_arg(f"@{tmp_path}")

    def test_not_utf8(self, tmp_path: Path) -> None:
        path = tmp_path / "latin1.mission"
        path.write_bytes(b"R1(G\xe9)")
        with pytest.raises(InputError, match=r"not UTF-8 text \(byte 4\)"):
            read_mission_arg(f"@{path}")

    def test_bare_at(self) -> None:
        with pytest.raises(InputError, match="must be followed by the path"):
            read_mission_arg("@")
