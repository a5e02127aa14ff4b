"""Fuzz: random option values (``--time-limit``, ``--metric``, ``--seed``, ``--resolution``,
``--origin``, ``--from``/``--to``, ``--limit``) on every sub-command.

Values come from a list of hostile spellings (NaN, infinities, subnormals, huge integers,
signs, garbage) and from Hypothesis' numbers and text. ``grammps run`` gets only the tiny
scenario, ``--no-files --fast``, and few examples.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzz.harness import FUZZ, check_cli, count, scaled

_SPECIAL = [
    "0",
    "-0",
    "1",
    "-1",
    "0.1",
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "Infinity",
    "1e-320",
    "5e-324",
    "1e308",
    "1e309",
    "-1e308",
    "9" * 40,
    "-" + "9" * 40,
    "2**64",
    "1_000",
    "0x10",
    " 1",
    "",
    "abc",
    "1,2",
    "é",
]


def values() -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(_SPECIAL),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(-(2**70), 2**70).map(str),
        st.text(max_size=8),
    )


def small_limits() -> st.SearchStrategy[str]:
    """Time limits that keep a fuzz example short when they are valid."""
    return st.one_of(
        st.sampled_from(["0", "-1", "nan", "inf", "-inf", "1e-320", "5e-324", "abc", "", "0.05"]),
        st.floats(min_value=-10, max_value=0.2, allow_nan=False).map(repr),
    )


def _or_hostile(valid: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    """Mostly a valid value, now and then a hostile one."""
    return st.one_of(valid, valid, valid, values())


def _number(lo: float, hi: float) -> st.SearchStrategy[str]:
    return st.floats(lo, hi, allow_nan=False).map(repr)


METRICS = st.one_of(
    st.sampled_from(
        [
            "minmax",
            "sum",
            "weighted:1,1",
            "weighted:0,0",
            "weighted:-1,2",
            "weighted:nan,1",
            "weighted:inf,1",
            "weighted:1e308,1e308",
            "weighted:1",
            "weighted:",
            "weighted:a,b",
            "MINMAX",
            "max",
            "",
        ]
    ),
    st.text(max_size=12),
)


@settings(FUZZ, max_examples=scaled(50))
@given(
    limit=st.sampled_from(["0.05", "0.1", "0.2"]),
    metric=st.sampled_from(["minmax", "sum", "weighted:1,2", "weighted:0.5,0"]),
    seed=st.integers(0, 2**31).map(str),
    hostile=st.sampled_from(["none", "--time-limit", "--metric", "--seed"]),
    limit_value=small_limits(),
    metric_value=METRICS,
    seed_value=values(),
    json=st.booleans(),
)
def test_plan_options(
    limit: str,
    metric: str,
    seed: str,
    hostile: str,
    limit_value: str,
    metric_value: str,
    seed_value: str,
    json: bool,
) -> None:
    """Valid options, at most one of them hostile."""
    count("plan: options")
    options = {"--time-limit": limit, "--metric": metric, "--seed": seed}
    if hostile != "none":
        options[hostile] = {
            "--time-limit": limit_value,
            "--metric": metric_value,
            "--seed": seed_value,
        }[hostile]
    argv = ["plan", *(f"{k}={v}" for k, v in options.items())]
    check_cli("plan: options", [*argv, *(["--json"] if json else [])])


@pytest.fixture(scope="module")
def npy_map(tmp_path_factory: pytest.TempPathFactory) -> Path:
    f = tmp_path_factory.mktemp("fuzz-options") / "m.npy"
    a = np.ones((6, 8))
    a[2, 1:6] = np.inf
    np.save(f, a)
    return f


@FUZZ
@given(
    res=st.one_of(st.sampled_from(["1", "0.5", "2"]), _number(0.01, 10)),
    origin=st.tuples(_number(-100, 100), _number(-100, 100)),
    fractions=st.lists(st.floats(-0.2, 1.2), min_size=4, max_size=4),
    hostile=st.sampled_from(["none", "none", "--resolution", "--origin", "--from", "--to"]),
    value=values(),
)
def test_path_options(
    res: str,
    origin: tuple[str, str],
    fractions: list[float],
    hostile: str,
    value: str,
    npy_map: Path,
) -> None:
    """Valid options, the points on the 8 x 6 map or just off it; at most one option takes
    a hostile value (both its coordinates, for a point)."""
    count("path: options")
    ox, oy, r = float(origin[0]), float(origin[1]), float(res)
    fx1, fy1, fx2, fy2 = fractions
    options = {
        "--resolution": res,
        "--origin": ",".join(origin),
        "--from": f"{ox + fx1 * 8 * r!r},{oy + fy1 * 6 * r!r}",
        "--to": f"{ox + fx2 * 8 * r!r},{oy + fy2 * 6 * r!r}",
    }
    if hostile != "none":
        options[hostile] = value if hostile == "--resolution" else f"{value},{value}"
    argv = ["path", "--map", str(npy_map), *(f"{k}={v}" for k, v in options.items())]
    check_cli("path: options", argv)


@settings(FUZZ, max_examples=scaled(40))
@given(limit=_or_hostile(st.integers(-3, 30).map(str)), json=st.booleans())
def test_path_scenario_limit(limit: str, json: bool) -> None:
    from data_dir import DATA_DIR

    count("path: --limit")
    den = DATA_DIR / "movingai" / "den520d.map"
    argv = ["path", "--map", str(den), "--scen", f"{den}.scen", f"--limit={limit}"]
    try:
        if int(limit) > 20:
            argv[-1] = "--limit=20"  # a valid big limit would only take long
    except ValueError:
        pass
    check_cli("path: --limit", [*argv, *(["--json"] if json else [])])


TINY = """\
name: tiny
seed: 2
world:
  size: [12, 9]
  clutter: {count: 3, radius: [0.3, 0.5], clearance: 1}
robots:
  - {name: R1, position: [2, 2], kind: omni, speed: 1.0}
goals:
  - {name: G1, position: [9, 7]}
mission: "R1(G1)"
sim: {max_time: 40}
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    f = tmp_path_factory.mktemp("fuzz-options") / "tiny.yaml"
    f.write_text(TINY, encoding="utf-8")
    return f


@settings(FUZZ, max_examples=scaled(12))
@given(seed=_or_hostile(st.integers(-5, 2**40).map(str)))
def test_run_seeds(seed: str, tiny: Path) -> None:
    count("run: --seed")
    check_cli("run: --seed", ["run", str(tiny), f"--seed={seed}", "--no-files", "--fast", "--json"])


@settings(FUZZ, max_examples=scaled(60))
@given(
    command=st.sampled_from(["compile", "plan", "path", "run"]),
    args=st.lists(
        st.one_of(
            st.sampled_from(
                ["--json", "--scenario", "--map", "--from", "--to", "--out", "--list", "-h"]
            ),
            values(),
        ),
        max_size=4,
    ),
)
def test_random_arguments(command: str, args: list[str]) -> None:
    """Any arguments at all: a usage error, bad input or a result, never a crash."""
    count("any command: random arguments")
    if command == "run" and "--list" not in args:
        args = [*args, "--no-files", "--fast", "--list"]  # never a whole default run
    if command == "plan":
        args = [*args, "--time-limit=0.05"]
    check_cli("any command: random arguments", [command, *args])
