"""Fuzz: random and mutated mission texts through ``grammps compile`` and ``grammps plan``.

Missions are random syntax trees written in random ways (aliases, parentheses, comments),
then mutated character by character; token soups and arbitrary text too. Names are the
built-in slide example's (R1, R2; G1..G5) most of the time, so that many texts are valid and
reach the compiler and the planner.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzz.harness import FUZZ, check_cli, count, scaled
from grammps.mission.printer import format_mission
from mission.strategies import missions, spellings, token_soups

ROBOTS = ("R1", "R2")
GOALS = ("G1", "G2", "G3", "G4", "G5")

#: characters a mutation inserts: the language's, near misses, and worse
_NOISE = [*"()&|-> \n\t#,;RG12_xX", "->", "and", "or", "then", "→", "∧", "\x00", "é", "\u200b"]


def _mutate(text: str, rng: random.Random, edits: int) -> str:
    chars = list(text)
    for _ in range(edits):
        op = rng.randrange(5)
        i = rng.randrange(len(chars) + 1)
        if op == 0 and chars:  # delete
            del chars[min(i, len(chars) - 1)]
        elif op == 1:  # insert
            chars.insert(i, rng.choice(_NOISE))
        elif op == 2 and chars:  # replace
            chars[min(i, len(chars) - 1)] = rng.choice(_NOISE)
        elif op == 3 and chars:  # duplicate a slice
            j = rng.randrange(len(chars) + 1)
            a, b = sorted((i, j))
            chars[a:a] = chars[a:b][:40]
        else:  # wrap a slice in parentheses
            j = rng.randrange(len(chars) + 1)
            a, b = sorted((i, j))
            chars[b:b] = [")"]
            chars[a:a] = ["("]
    return "".join(chars)


@st.composite
def mission_texts(draw: st.DrawFn) -> str:
    """A mission text: valid, mutated, a token soup or any text."""
    kind = draw(st.sampled_from(["valid", "valid", "mutated", "mutated", "soup", "text"]))
    if kind == "soup":
        return draw(token_soups())
    if kind == "text":
        return draw(st.text(max_size=60))
    m = draw(missions(ROBOTS, GOALS, max_leaves=4))
    text = draw(st.one_of(st.just(format_mission(m)), spellings(m)))
    if kind == "mutated":
        rng = draw(st.randoms(use_true_random=False))
        text = _mutate(text, rng, draw(st.integers(1, 4)))
    return text


@pytest.fixture(scope="module")
def mission_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz-missions") / "m.mission"


@FUZZ
@given(text=mission_texts(), json=st.booleans(), as_file=st.booleans())
def test_compile_missions(text: str, json: bool, as_file: bool, mission_file: Path) -> None:
    count("compile: missions")
    arg = text
    if as_file or text.startswith("@"):
        mission_file.write_text(text, encoding="utf-8", errors="surrogateescape")
        arg = f"@{mission_file}"
    check_cli("compile: missions", ["compile", *(["--json"] if json else []), "--", arg])


@settings(FUZZ, max_examples=scaled(40))
@given(text=mission_texts(), limit=st.sampled_from(["0.05", "0.1", "0.2"]))
def test_plan_missions(text: str, limit: str, mission_file: Path) -> None:
    count("plan: missions")
    mission_file.write_text(text, encoding="utf-8", errors="surrogateescape")
    check_cli("plan: missions", ["plan", "--json", "--time-limit", limit, f"@{mission_file}"])
