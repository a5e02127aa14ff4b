"""Fuzz: mutated scenario files through ``grammps compile``, ``plan`` and ``run``.

Each document starts as a shipped scenario (``grammps/data/slide.yaml`` and every file of
``grammps/sim/scenarios``) or a tiny simulation scenario, and is mutated: fields deleted,
values of the wrong type, NaN, infinities and huge numbers, unknown keys, deep nesting, YAML
alias bombs, truncated or garbled text. ``run`` gets only the tiny scenario's mutations, and
only those that load as small worlds (``--no-files --fast``), so the suite stays fast.
"""

from __future__ import annotations

import math
import random
from importlib import resources
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzz.harness import FUZZ, check_cli, count, scaled
from grammps.errors import InputError
from grammps.sim.scenario import SimScenario


def _shipped() -> dict[str, str]:
    data = resources.files("grammps")
    texts = {"slide": (data / "data" / "slide.yaml").read_text(encoding="utf-8")}
    for f in sorted((data / "sim" / "scenarios").iterdir(), key=lambda p: p.name):
        if f.name.endswith(".yaml"):
            texts[f.name.removesuffix(".yaml")] = f.read_text(encoding="utf-8")
    return texts


TINY = """\
name: tiny
seed: 2
world:
  size: [12, 9]
  obstacles:
    - {type: rect, center: [6, 6], size: [1, 3]}
  clutter: {count: 2, radius: [0.3, 0.5], clearance: 1}
robots:
  - {name: R1, position: [2, 2], kind: omni, speed: 1.0}
  - {name: R2, position: [10, 2], kind: omni, speed: 1.0}
goals:
  - {name: G1, position: [3, 7]}
  - {name: G2, position: [9, 7]}
mission: "R1(G1) & R2(G2)"
sim: {max_time: 40}
"""

SHIPPED = _shipped()

#: values a mutation may put anywhere
_ODD_VALUES: list[Any] = [
    None,
    "",
    "abc",
    "R1(G1)",
    True,
    False,
    0,
    -1,
    1,
    2**63,
    10**30,
    -(10**30),
    0.5,
    -0.5,
    1e-320,
    1e308,
    -1e308,
    math.nan,
    math.inf,
    -math.inf,
    [],
    {},
    [1],
    [1, 2, 3],
    [math.nan, 1.0],
    [1e308, 1e308],
    {"x": 1},
    "x" * 300,
]
_UNKNOWN_KEYS = ["sensr", "speeed", "positon", "mision", "extra", "robot", "goal", "wrold", "Sim"]


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path into the document (keys and indexes), the root first (iteratively)."""
    out: list[tuple[Any, ...]] = []
    stack: list[tuple[tuple[Any, ...], Any]] = [(prefix, doc)]
    while stack:
        path, node = stack.pop()
        out.append(path)
        if isinstance(node, dict):
            stack.extend(((*path, k), v) for k, v in node.items())
        elif isinstance(node, list):
            stack.extend(((*path, i), v) for i, v in enumerate(node))
    return out


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for k in path:
        doc = doc[k]
    return doc


def _mutate_tree(doc: Any, rng: random.Random, edits: int) -> Any:
    for _ in range(edits):
        paths = _paths(doc)
        path = rng.choice(paths)
        if not path:
            if rng.randrange(4) == 0:
                doc = rng.choice(_ODD_VALUES)
            continue
        parent, key = _get(doc, path[:-1]), path[-1]
        op = rng.randrange(6)
        if op == 0:  # delete the field or item
            del parent[key]
        elif op == 1:  # an odd value
            parent[key] = rng.choice(_ODD_VALUES)
        elif op == 2 and isinstance(parent, dict):  # an unknown key beside it
            parent[rng.choice(_UNKNOWN_KEYS)] = rng.choice(_ODD_VALUES)
        elif op == 3:  # wrap it
            parent[key] = rng.choice([[parent[key]], {"value": parent[key]}])
        elif op == 4 and isinstance(parent[key], int | float) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * rng.choice([-1, 0, 1e6, 1e300, -1e-300]) or 0.0
        elif op == 5 and isinstance(parent, list) and parent:  # duplicate an item
            parent.append(parent[rng.randrange(len(parent))])
    return doc


def _mutate_text(text: str, rng: random.Random) -> str:
    op = rng.randrange(6)
    lines = text.splitlines(keepends=True)
    if op == 0:  # truncate
        return text[: rng.randrange(len(text) + 1)]
    if op == 1 and lines:  # drop a line
        del lines[rng.randrange(len(lines))]
        return "".join(lines)
    if op == 2:  # deep nesting in a flow value
        depth = rng.choice([30, 100, 1000, 20_000])
        return text + f"deep: {'[' * depth}1{']' * depth}\n"
    if op == 3:  # an alias bomb
        bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n"
        for i in range(1, 9):
            bomb += f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]\n"
        return text + bomb
    if op == 4:  # garbage bytes, as text
        i = rng.randrange(len(text) + 1)
        junk = "".join(rng.choice(":-[]{}&*!|>'\"%@`\t\x00é") for _ in range(rng.randrange(1, 8)))
        return text[:i] + junk + text[i:]
    return text.replace(":", rng.choice([" :", "::", ""]), 1)  # broken mapping syntax


@st.composite
def scenario_texts(draw: st.DrawFn, bases: tuple[str, ...], *, gentle: bool = False) -> str:
    """A shipped (or the tiny) scenario, mutated; ``gentle``: one change at most, often none."""
    base = draw(st.sampled_from(bases))
    text = TINY if base == "tiny" else SHIPPED[base]
    rng = draw(st.randoms(use_true_random=False))
    hows = ["none", "none", "tree"] if gentle else ["none", "tree", "tree", "tree", "text", "both"]
    how = draw(st.sampled_from(hows))
    if how in ("tree", "both"):
        edits = 1 if gentle else draw(st.sampled_from([1, 1, 2, 4]))
        doc = _mutate_tree(yaml.safe_load(text), rng, edits)
        text = yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)
    if how in ("text", "both"):
        text = _mutate_text(text, rng)
    return text


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz-scenarios") / "s.yaml"


ALL = ("slide", *(n for n in SHIPPED if n != "slide"), "tiny")


@FUZZ
@given(text=scenario_texts(ALL), json=st.booleans())
def test_compile_scenarios(text: str, json: bool, scenario_file: Path) -> None:
    count("compile: scenario files")
    scenario_file.write_text(text, encoding="utf-8")
    check_cli(
        "compile: scenario files",
        ["compile", "--scenario", str(scenario_file), *(["--json"] if json else [])],
    )


@settings(FUZZ, max_examples=scaled(40))
@given(text=scenario_texts(ALL))
def test_plan_scenarios(text: str, scenario_file: Path) -> None:
    count("plan: scenario files")
    scenario_file.write_text(text, encoding="utf-8")
    check_cli(
        "plan: scenario files",
        ["plan", "--scenario", str(scenario_file), "--json", "--time-limit", "0.1"],
    )


def _cheap(sc: SimScenario) -> bool:
    """A world small and short enough to simulate in the fuzz loop."""
    size = sc.world.size
    return (
        size is not None
        and size[0] * size[1] <= 400
        and sc.sim.max_time <= 60
        and len(sc.robots) <= 3
        and len(sc.goals) <= 4
    )


@settings(FUZZ, max_examples=scaled(15))
@given(text=scenario_texts(("tiny",), gentle=True))
def test_run_tiny_scenarios(text: str, scenario_file: Path) -> None:
    count("run: tiny scenario files")
    scenario_file.write_text(text, encoding="utf-8")
    try:
        sc = SimScenario.load(scenario_file)  # what `grammps run` does first
    except InputError:
        check_cli(
            "run: tiny scenario files", ["run", str(scenario_file), "--no-files", "--fast"]
        )  # and it says so
        return
    if _cheap(sc):
        count("run: tiny scenarios simulated")
        check_cli(
            "run: tiny scenarios simulated",
            ["run", str(scenario_file), "--no-files", "--fast", "--json"],
        )
