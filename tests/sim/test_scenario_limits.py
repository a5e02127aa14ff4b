"""Hostile scenario files: refused once, at the edge, with the field's path (exit status 2).

Unknown fields (with the nearest known name), NaN / infinite / absurd numbers, what a run would
allocate, robots and goals inside obstacles, time steps too long for a robot, seeds, sensor
ranges, and files that are not scenarios at all (deep, binary, huge, empty, ...).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from matplotlib.path import Path as MplPath

from grammps.cli import main
from grammps.errors import InputError
from grammps.mission.metric import Metric
from grammps.scenario import MAX_DEPTH, MAX_FILE_BYTES, Scenario, load_yaml
from grammps.sim.scenario import (
    ClutterSpec,
    PriorSpec,
    SimGoalSpec,
    SimParams,
    SimRobotSpec,
    SimScenario,
    WorldSpec,
    shipped_scenarios,
)

# a scenario using every field (valid: the tests below break one thing at a time)
RICH: dict[str, Any] = {
    "name": "rich",
    "description": "every field",
    "seed": 0,
    "world": {
        "size": [40, 30],
        "origin": [0, 0],
        "resolution": 0.25,
        "obstacles": [
            {"type": "circle", "center": [20, 25], "radius": 1},
            {"type": "rect", "center": [30, 5], "size": [2, 2], "angle": 10},
            {"type": "polygon", "points": [[10, 20], [12, 20], [11, 22]]},
        ],
        "clutter": {"count": 3, "radius": [0.5, 1.0], "clearance": 2, "region": [1, 1, 39, 29]},
    },
    "prior": {
        "known": "shapes",
        "obstacles": [{"type": "circle", "center": [25, 15], "radius": 1}],
    },
    "robots": [
        {
            "name": "R1",
            "position": [3, 3],
            "heading": 0,
            "kind": "car",
            "speed": 1.0,
            "width": 2,
            "length": 4,
            "min_turn_radius": 5,
            "sensor": {"range": 8, "fov": 120},
            "priority": 0,
        }
    ],
    "goals": [{"name": "G1", "position": [35, 25], "tolerance": 1.5}],
    "mission": "R1(G1)",
    "metric": "minmax",
    "events": [
        {"type": "fail", "robot": "R1", "at": 300},
        {
            "type": "obstacle",
            "at": 20,
            "shape": {"type": "circle", "center": [15, 10], "radius": 1},
        },
    ],
    "sim": {
        "dt": 0.2,
        "path_period": 0.6,
        "mission_period": 5.0,
        "map_resolution": 0.5,
        "caution": 1.5,
        "caution_cost": 3.0,
        "plan_time_limit": 2.0,
        "max_time": 1800,
        "goal_tolerance": 1.5,
        "safety_gap": 0.2,
        "stop_distance": 10,
        "frame_period": 2.0,
    },
}

# a base scenario (grammps plan / compile) using every field
BASE: dict[str, Any] = {
    "name": "base",
    "robots": [{"name": "R1", "position": [0, 0], "speed": 1.0}],
    "goals": [{"name": "G1", "position": [3, 4]}, {"name": "G2", "position": [6, 8]}],
    "mission": "R1(G1 & G2)",
    "metric": "sum",
    "costs": {
        "robot_to_goal": {"R1": {"G1": 5.0, "G2": 10.0}},
        "goal_to_goal": {"G1": {"G2": 5.0}},
    },
}


def _set(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A deep copy of ``data`` with the field at the dotted ``path`` set to ``value``."""
    out = copy.deepcopy(data)
    node: Any = out
    parts = path.split(".")
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node.setdefault(p, {})
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return out


def _drop(data: dict[str, Any], path: str) -> dict[str, Any]:
    out = copy.deepcopy(data)
    node: Any = out
    parts = path.split(".")
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    del node[parts[-1]]
    return out


def _refused(data: Any, cls: type[Scenario] = SimScenario) -> str:
    """The message with which ``data`` is refused (the test fails if it is accepted)."""
    with pytest.raises(InputError) as exc:
        cls.from_data(data, "s.yaml")
    return str(exc.value)


def _write(tmp_path: Path, data: Any, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """Run the command line in-process: exit status 2, a message, no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.strip() and "Traceback" not in err
    return err


def test_the_rich_scenarios_are_valid() -> None:
    sc = SimScenario.from_data(RICH, "s.yaml")
    assert sc.robots[0].sensor_range == 8 and sc.prior_spec.known == "shapes"
    base = Scenario.from_data(BASE, "s.yaml")
    assert base.goal_names == ["G1", "G2"]


# -- 1. unknown fields ------------------------------------------------------------------------

UNKNOWN_SIM = [
    ("robots.0.sensr", {"range": 3}, "sensor"),
    ("robots.0.sped", 2, "speed"),
    ("robots.0.headng", 0, "heading"),
    ("robots.0.knd", "omni", "kind"),
    ("robots.0.sensor.rnge", 3, "range"),
    ("robots.0.sensor.fvo", 90, "fov"),
    ("goals.0.tolerence", 1, "tolerance"),
    ("goals.0.positon", [1, 1], "position"),
    ("world.sizes", [1, 1], "size"),
    ("world.obstacle", [], "obstacles"),
    ("world.resolutoin", 0.5, "resolution"),
    ("world.obstacles.0.radus", 3, "radius"),
    ("world.obstacles.1.angel", 3, "angle"),
    ("world.obstacles.2.point", [], "points"),
    ("world.clutter.cont", 3, "count"),
    ("world.clutter.clearence", 3, "clearance"),
    ("prior.knwn", "world", "known"),
    ("prior.obstacles.0.centre", [1, 1], "center"),
    ("events.0.robto", "R1", "robot"),
    ("events.0.on_gaol", "G1", "on_goal"),
    ("events.1.shap", {}, "shape"),
    ("events.1.shape.radiu", 1, "radius"),
    ("sim.dtt", 0.1, "dt"),
    ("sim.max_tim", 10, "max_time"),
    ("sim.map_resoluton", 0.5, "map_resolution"),
    ("sim.frame_perod", 1, "frame_period"),
    ("missoin", "R1(G1)", "mission"),
    ("wrld", {}, "world"),
    ("seeds", 3, "seed"),
    ("evnts", [], "events"),
]


@pytest.mark.parametrize("path, value, meant", UNKNOWN_SIM)
def test_unknown_simulation_fields_are_refused_with_a_suggestion(
    path: str, value: Any, meant: str
) -> None:
    msg = _refused(_set(RICH, path, value))
    assert f"{path}: unknown field; did you mean {meant!r}?" in msg


UNKNOWN_BASE = [
    ("robots.0.sped", 2, "speed"),
    ("robots.0.positon", [1, 1], "position"),
    ("goals.1.nme", "G3", "name"),
    ("costs.robot_to_gaol", {}, "robot_to_goal"),
    ("costs.goal_to_goals", {}, "goal_to_goal"),
    ("mision", "R1(G1)", "mission"),
    ("metrc", "sum", "metric"),
    ("robot", [], "robots"),
]


@pytest.mark.parametrize("path, value, meant", UNKNOWN_BASE)
def test_unknown_base_fields_are_refused_with_a_suggestion(
    path: str, value: Any, meant: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _set(BASE, path, value)
    assert f"{path}: unknown field; did you mean {meant!r}?" in _refused(data, Scenario)
    err = _exit_2(["compile", "--scenario", str(_write(tmp_path, data))], capsys)
    assert f"{path}: unknown field; did you mean {meant!r}?" in err


def test_an_unknown_field_with_no_close_name_lists_the_known_ones() -> None:
    msg = _refused(_set(RICH, "robots.0.zzqqxx", 1))
    assert "robots.0.zzqqxx: unknown field (known fields: " in msg and "sensor" in msg


_FIELDS_AT: dict[str, set[str]] = {
    "robots.0": set(SimRobotSpec.model_fields),
    "goals.0": set(SimGoalSpec.model_fields),
    "world": set(WorldSpec.model_fields),
    "world.clutter": set(ClutterSpec.model_fields),
    "prior": set(PriorSpec.model_fields),
    "sim": set(SimParams.model_fields),
    "": set(SimScenario.model_fields),
}


@settings(max_examples=60, deadline=None)
@given(
    name=st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789", min_size=1, max_size=12),
    where=st.sampled_from(["robots.0", "goals.0", "world", "sim", "world.clutter", "", "prior"]),
)
def test_any_unknown_field_anywhere_is_refused_with_its_path(name: str, where: str) -> None:
    data = copy.deepcopy(RICH)
    node: Any = data
    for p in where.split(".") if where else []:
        node = node[int(p)] if isinstance(node, list) else node[p]
    assume(name not in _FIELDS_AT[where])
    node[name] = 1
    path = f"{where}.{name}" if where else name
    msg = _refused(data)
    assert f"  {path}: unknown field" in msg


@pytest.mark.parametrize("name", sorted(shipped_scenarios()))
def test_plan_and_compile_read_the_shipped_simulation_scenarios(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(shipped_scenarios()[name])
    assert main(["compile", "--scenario", path]) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_a_simulation_scenario_read_by_plan_is_checked_as_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    err = _exit_2(
        ["compile", "--scenario", str(_write(tmp_path, _set(RICH, "sim.dtt", 1)))], capsys
    )
    assert "sim.dtt: unknown field; did you mean 'dt'?" in err
    # a sim field without a world: read as a simulation scenario, so it asks for the world
    data = {**BASE, "sim": {"dt": 0.1}}
    err = _exit_2(["compile", "--scenario", str(_write(tmp_path, data))], capsys)
    assert "world: Field required" in err


# -- 2. and 3. numbers: NaN, infinities, absurd magnitudes --------------------------------------

BAD_COORD = [math.nan, math.inf, -math.inf, 1e308, -1e308, 2e7, -2e7]
BAD_LENGTH = [math.nan, math.inf, -math.inf, 1e308, 0.0, -1.0, 2e7]
BAD_SPEED = [math.nan, math.inf, -math.inf, 1e308, 0.0, -1.0, 1e-9, 2e6]
BAD_ANGLE = [math.nan, math.inf, -math.inf, 1e308, -1e308]
BAD_TIME = [math.nan, math.inf, -math.inf, 1e308, -1.0]
BAD_PERIOD = [math.nan, math.inf, -math.inf, 1e308, 0.0, -1.0]
BAD_COST = [math.nan, math.inf, -math.inf, 1e308, 1e13, -1.0]
BAD_WHOLE = [True, 1.5, -1, 10**30, "x"]

SIM_NUMBERS: list[tuple[str, list[Any]]] = [
    ("robots.0.position.0", BAD_COORD),
    ("robots.0.position.1", BAD_COORD),
    ("goals.0.position.0", BAD_COORD),
    ("goals.0.position.1", BAD_COORD),
    ("robots.0.speed", BAD_SPEED),
    ("robots.0.heading", BAD_ANGLE),
    ("robots.0.width", BAD_LENGTH),
    ("robots.0.length", BAD_LENGTH),
    ("robots.0.min_turn_radius", BAD_LENGTH),
    ("robots.0.sensor.range", BAD_LENGTH),
    ("robots.0.sensor.fov", [math.nan, math.inf, 0.0, -1.0, 361.0, 1e308]),
    ("goals.0.tolerance", BAD_LENGTH),
    ("world.size.0", BAD_LENGTH),
    ("world.size.1", BAD_LENGTH),
    ("world.origin.0", BAD_COORD),
    ("world.origin.1", BAD_COORD),
    ("world.resolution", [*BAD_LENGTH, 1e-320, 11.0]),
    ("world.obstacles.0.center.0", BAD_COORD),
    ("world.obstacles.0.center.1", BAD_COORD),
    ("world.obstacles.0.radius", BAD_LENGTH),
    ("world.obstacles.1.size.0", BAD_LENGTH),
    ("world.obstacles.1.size.1", BAD_LENGTH),
    ("world.obstacles.1.angle", BAD_ANGLE),
    ("world.obstacles.2.points.1.0", BAD_COORD),
    ("world.obstacles.2.points.2.1", BAD_COORD),
    ("world.clutter.radius.0", BAD_LENGTH),
    ("world.clutter.radius.1", BAD_LENGTH),
    ("world.clutter.clearance", [math.nan, math.inf, -1.0, 1e308]),
    ("world.clutter.region.0", BAD_COORD),
    ("world.clutter.region.3", BAD_COORD),
    ("world.clutter.count", [*BAD_WHOLE, 10**6]),
    ("world.clutter.seed", BAD_WHOLE),
    ("prior.obstacles.0.center.0", BAD_COORD),
    ("prior.obstacles.0.radius", BAD_LENGTH),
    ("events.0.at", BAD_TIME),
    ("events.1.at", BAD_TIME),
    ("events.1.shape.center.1", BAD_COORD),
    ("events.1.shape.radius", BAD_LENGTH),
    ("seed", BAD_WHOLE),
    ("robots.0.priority", [True, 1.5, 10**30, -(10**30), "x"]),
    ("sim.dt", [*BAD_PERIOD, 6.0]),
    ("sim.path_period", BAD_PERIOD),
    ("sim.mission_period", BAD_PERIOD),
    ("sim.map_resolution", [*BAD_LENGTH, 1e-320]),
    ("sim.caution", [math.nan, math.inf, -1.0, 1e308]),
    ("sim.caution_cost", [math.nan, math.inf, 0.5, 1e308]),
    ("sim.plan_time_limit", [*BAD_PERIOD, 1e5]),
    ("sim.max_time", [*BAD_PERIOD, 1e7]),
    ("sim.goal_tolerance", BAD_LENGTH),
    ("sim.safety_gap", [math.nan, math.inf, -1.0, 1e308]),
    ("sim.stop_distance", BAD_LENGTH),
    ("sim.frame_period", BAD_PERIOD),
]


@pytest.mark.parametrize(
    "path, value", [(p, v) for p, values in SIM_NUMBERS for v in values], ids=repr
)
def test_bad_numbers_in_a_simulation_scenario_are_refused_with_their_path(
    path: str, value: Any
) -> None:
    msg = _refused(_set(RICH, path, value))
    assert f"  {path}: " in msg, msg
    assert "contains NaN" not in msg


BASE_NUMBERS: list[tuple[str, list[Any]]] = [
    ("robots.0.position.0", BAD_COORD),
    ("robots.0.position.1", BAD_COORD),
    ("goals.1.position.0", BAD_COORD),
    ("robots.0.speed", BAD_SPEED),
    ("costs.robot_to_goal.R1.G1", BAD_COST),
    ("costs.goal_to_goal.G1.G2", BAD_COST),
]


@pytest.mark.parametrize(
    "path, value", [(p, v) for p, values in BASE_NUMBERS for v in values], ids=repr
)
def test_bad_numbers_in_a_base_scenario_are_refused_with_their_path(path: str, value: Any) -> None:
    assert f"  {path}: " in _refused(_set(BASE, path, value), Scenario)


@pytest.mark.parametrize(
    "path, value",
    [
        ("robots.0.position.0", math.nan),
        ("goals.0.position.1", -math.inf),
        ("world.origin.0", math.nan),
        ("world.clutter.region.0", math.nan),
        ("robots.0.speed", 1e308),
        ("world.obstacles.0.radius", 1e308),
    ],
)
def test_bad_numbers_exit_2_through_the_command_line(
    path: str, value: float, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = str(_write(tmp_path, _set(RICH, path, value)))
    for argv in (["run", p, "--no-files"], ["compile", "--scenario", p]):
        assert f"{path}: " in _exit_2(argv, capsys)


@pytest.mark.parametrize("text", ["nan", "NaN", ".nan", ".inf", "-.inf", "1.0e+400", "'1e999'"])
def test_yaml_spellings_of_nan_and_infinity_are_refused(text: str, tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text(
        yaml.safe_dump(RICH).replace("position:\n  - 3\n  - 3", f"position:\n  - {text}\n  - 3")
    )
    assert f"position:\n  - {text}" in p.read_text()
    with pytest.raises(InputError, match=r"robots\.0\.position\.0: "):
        SimScenario.load(p)


@settings(max_examples=150, deadline=None)
@given(
    x=st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from([1e308, -1e308, 1e-320, 0.0, 40.0])
)
def test_any_float_position_is_accepted_only_inside_the_world(x: float) -> None:
    data = _set(RICH, "robots.0.position.0", x)
    ok = math.isfinite(x) and 0 < x < 40  # no obstacle at y = 3
    try:
        sc = SimScenario.from_data(data, "s.yaml")
    except InputError as exc:
        assert "robots.0.position" in str(exc) or "robots.0 (R1)" in str(exc)
        assert not (math.isfinite(x) and 2.5 < x < 37.5)  # a valid start was refused
        return
    assert ok and sc.robots[0].position[0] == x


@settings(max_examples=100, deadline=None)
@given(c=st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_cost_is_accepted_only_in_range(c: float) -> None:
    data = _set(BASE, "costs.robot_to_goal.R1.G1", c)
    ok = math.isfinite(c) and 0 <= c <= 1e12
    if ok:
        Scenario.from_data(data, "s.yaml")
    else:
        assert "costs.robot_to_goal.R1.G1: " in _refused(data, Scenario)


WEIGHTS = ["nan", "inf", "-inf", "1e308", "-1", "2e6", "1e400"]


@pytest.mark.parametrize("weight", WEIGHTS)
@pytest.mark.parametrize("first", [True, False])
def test_weighted_metric_weights_are_bounded(
    weight: str, first: bool, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = f"weighted:{weight},1" if first else f"weighted:1,{weight}"
    label = "A" if first else "B"
    with pytest.raises(InputError, match=f"weight {label}"):
        Metric.parse(text)
    assert "  metric: " in _refused(_set(BASE, "metric", text), Scenario)
    assert "  metric: " in _refused(_set(RICH, "metric", text))
    assert f"weight {label}" in _exit_2(["plan", "R1(G1)", "--metric", text], capsys)


def test_large_but_sane_weights_and_costs_still_plan() -> None:
    m = Metric.parse("weighted:1e6,1e-300")
    assert m.cost(1e12, 1e12) < math.inf
    Scenario.from_data(_set(BASE, "costs.robot_to_goal.R1.G1", 1e12), "s.yaml")


# -- 3. what a run would allocate ------------------------------------------------------------


@pytest.mark.parametrize(
    "size, resolution",
    [
        ([1e6, 1e6], 0.5),
        ([1e7, 1e7], 10.0),
        ([5000, 5000], 0.25),
        ([1e5, 10], 0.25),  # 400,000 cells along one side
        ([30, 1e7], 0.001),
    ],
)
def test_a_world_raster_too_large_is_refused_saying_how_many_cells(
    size: list[float], resolution: float, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _set(_set(RICH, "world.size", size), "world.resolution", resolution)
    data = _set(data, "sim.map_resolution", resolution * 2)
    msg = _refused(data)
    rows, cols = round(size[1] / resolution), round(size[0] / resolution)
    assert "world.resolution: " in msg and f"{rows * cols:,} raster cells" in msg
    assert "20,000,000" in msg
    assert "raster cells" in _exit_2(["run", str(_write(tmp_path, data)), "--no-files"], capsys)


def test_a_shared_map_too_large_is_refused() -> None:
    data = _set(_set(RICH, "world.size", [2000, 2000]), "world.resolution", 0.5)
    msg = _refused(data)
    assert "sim.map_resolution: the shared map" in msg and "4,000,000" in msg


@pytest.mark.parametrize(
    "changes",
    [
        {"world.size": [600, 600]},  # 5.8 M raster cells x 901 animation frames
        {"world.size": [200, 200], "sim.frame_period": 0.2, "sim.max_time": 1800},
        {"world.size": [1500, 1500], "world.resolution": 1.0, "sim.map_resolution": 1.0},
    ],
)
def test_a_run_keeping_too_many_grids_is_refused(changes: dict[str, Any]) -> None:
    data = RICH
    for k, v in changes.items():
        data = _set(data, k, v)
    assert "GiB of grids" in _refused(data)


def test_too_many_steps_are_refused() -> None:
    data = _set(_set(RICH, "sim.max_time", 1e6), "sim.dt", 0.1)
    assert "steps" in _refused(data)


@pytest.mark.parametrize(
    "changes, message",
    [
        (
            {
                "world.size": [800, 800],
                "world.resolution": 1.0,
                "sim.map_resolution": 1.0,
                "sim.frame_period": 100,
                "world.clutter": {"count": 5000, "radius": [1, 2]},
            },
            "drawing the obstacles",
        ),
        (
            {
                "world.size": [800, 800],
                "world.resolution": 1.0,
                "sim.map_resolution": 1.0,
                "sim.frame_period": 100,
                "world.obstacles": [
                    {
                        "type": "polygon",
                        "points": [
                            [400 + 399 * math.cos(k / 1000), 400 + 399 * math.sin(k / 1000)]
                            for k in range(6283)
                        ],
                    }
                ],
            },
            "drawing the obstacles",
        ),
        (
            {
                "goals": [{"name": f"G{i}", "position": [35, 10 + i * 0.01]} for i in range(500)],
                "mission": "R1(G1)",
                "world.clutter.count": 10000,
                "world.clutter.region": None,
                "world.clutter.clearance": 0.1,
            },
            "world.clutter.count: placing",
        ),
    ],
)
def test_obstacles_too_costly_to_draw_are_refused(changes: dict[str, Any], message: str) -> None:
    data = RICH
    for k, v in changes.items():
        data = _set(data, k, v)
    assert message in _refused(data)


@pytest.mark.parametrize(
    "changes",
    [
        {"robots.0.width": 1e6, "robots.0.length": 1e6},  # larger than the world
        {"robots.0.width": 29, "robots.0.length": 29, "robots.0.speed": 0.1},  # grown 29 cells
        {"sim.caution": 1e6},
        {"sim.caution": 40.0},  # 80 cells of the shared map
    ],
)
def test_bodies_and_caution_zones_are_bounded(changes: dict[str, Any]) -> None:
    data = RICH
    for k, v in changes.items():
        data = _set(data, k, v)
    try:
        SimScenario.from_data(data, "s.yaml")
    except InputError as exc:
        assert "robots.0" in str(exc) or "sim.caution" in str(exc)
    else:
        # 29 m wide in a 40 x 30 world: fits, and 29 cells of growth are within the bound
        assert changes.get("robots.0.width") == 29


# -- 4. robots and goals inside obstacles ----------------------------------------------------

SHAPES = [
    {"type": "circle", "center": [20, 15], "radius": 2},
    {"type": "rect", "center": [20, 15], "size": [6, 1], "angle": 90},
    {"type": "rect", "center": [20, 15], "size": [3, 3], "angle": 45},
    {"type": "polygon", "points": [[18, 13], [23, 14], [19, 18]]},
]


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("point", [[20, 15], [20.2, 15.3]])
def test_a_goal_inside_a_prior_obstacle_is_refused(
    shape: dict[str, Any], point: list[float], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _set(RICH, "prior.obstacles", [RICH["prior"]["obstacles"][0], shape])
    data = _set(
        data, "goals", [{"name": "G1", "position": [35, 25]}, {"name": "G7", "position": point}]
    )
    assert "goals.1 (G7) lies inside prior.obstacles.1" in _refused(data)
    err = _exit_2(["run", str(_write(tmp_path, data)), "--no-files"], capsys)
    assert "goals.1 (G7) lies inside prior.obstacles.1" in err


@pytest.mark.parametrize("shape", SHAPES)
def test_a_robot_inside_a_prior_or_true_obstacle_is_refused(shape: dict[str, Any]) -> None:
    data = _set(RICH, "robots.0.position", [20, 15])
    prior = _set(data, "prior.obstacles", [shape])
    assert "robots.0 (R1) starts inside prior.obstacles.0" in _refused(prior)
    true = _set(data, "world.obstacles", [shape])
    assert "robots.0 (R1) starts inside world.obstacles.0" in _refused(true)


@pytest.mark.parametrize("shape", SHAPES)
def test_a_goal_inside_an_unknown_true_obstacle_is_accepted_unless_the_prior_is_the_world(
    shape: dict[str, Any],
) -> None:
    data = _set(RICH, "world.obstacles", [shape])
    data = _set(data, "goals.0.position", [20, 15])
    SimScenario.from_data(data, "s.yaml")  # the robots find out (walled-goal relies on it)
    known = _set(data, "prior", "world")
    assert "goals.0 (G1) lies inside world.obstacles.0" in _refused(known)


def test_the_walled_goal_scenario_still_validates() -> None:
    sc = SimScenario.load(shipped_scenarios()["walled-goal"])
    assert "G3" in sc.goal_names


def _oracle_inside(shape: dict[str, Any], x: float, y: float) -> bool | None:
    """Independent answer (matplotlib's Path); None when the point is too near the edge."""
    if shape["type"] == "circle":
        d = math.dist(shape["center"], (x, y)) - shape["radius"]
        return None if abs(d) < 1e-6 else d < 0
    if shape["type"] == "rect":
        (cx, cy), (w, h), a = shape["center"], shape["size"], math.radians(shape["angle"])
        corners = [
            (cx + math.cos(a) * dx - math.sin(a) * dy, cy + math.sin(a) * dx + math.cos(a) * dy)
            for dx, dy in ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))
        ]
    else:
        corners = [tuple(p) for p in shape["points"]]
    if _edge_distance(corners, (x, y)) < 1e-6:
        return None
    return bool(MplPath(np.array(corners)).contains_point((x, y)))


def _edge_distance(corners: list[Any], p: tuple[float, float]) -> float:
    out = math.inf
    n = len(corners)
    for i in range(n):
        (ax, ay), (bx, by) = corners[i], corners[(i + 1) % n]
        dx, dy = bx - ax, by - ay
        t = 0.0 if dx == dy == 0 else ((p[0] - ax) * dx + (p[1] - ay) * dy) / (dx * dx + dy * dy)
        t = min(1.0, max(0.0, t))
        out = min(out, math.hypot(p[0] - ax - t * dx, p[1] - ay - t * dy))
    return out


_shape_st = st.one_of(
    st.builds(
        lambda c, r: {"type": "circle", "center": c, "radius": r},
        st.tuples(st.floats(5, 35), st.floats(5, 25)).map(list),
        st.floats(0.1, 6),
    ),
    st.builds(
        lambda c, w, h, a: {"type": "rect", "center": c, "size": [w, h], "angle": a},
        st.tuples(st.floats(5, 35), st.floats(5, 25)).map(list),
        st.floats(0.1, 8),
        st.floats(0.1, 8),
        st.floats(-360, 360),
    ),
    st.lists(st.tuples(st.floats(2, 38), st.floats(2, 28)).map(list), min_size=3, max_size=6).map(
        lambda pts: {"type": "polygon", "points": pts}
    ),
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(shape=_shape_st, x=st.floats(2, 38), y=st.floats(2, 28))
def test_inside_a_prior_shape_agrees_with_an_independent_geometry(
    shape: dict[str, Any], x: float, y: float
) -> None:
    expected = _oracle_inside(shape, x, y)
    assume(expected is not None)
    if shape["type"] == "polygon":  # self-intersecting polygons: even-odd is the rule here
        assume(not _self_intersecting(shape["points"]))
    data = _set(RICH, "prior.obstacles", [shape])
    data = _set(data, "world.obstacles", [])
    data = _set(data, "goals", [{"name": "G1", "position": [x, y]}])
    data = _set(data, "robots.0.position", [1.5, 1.5])
    data = _set(data, "world.clutter", None)
    msg = ""
    try:
        SimScenario.from_data(data, "s.yaml")
    except InputError as exc:
        msg = str(exc)
    assert ("goals.0 (G1) lies inside prior.obstacles.0" in msg) == expected


def _self_intersecting(pts: list[list[float]]) -> bool:
    def cross(o: list[float], a: list[float], b: list[float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    n = len(pts)
    edges = [(pts[i], pts[(i + 1) % n]) for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue
            (a, b), (c, d) = edges[i], edges[j]
            if cross(a, b, c) * cross(a, b, d) < 0 and cross(c, d, a) * cross(c, d, b) < 0:
                return True
    return False


def _map_file(tmp_path: Path, blocked: set[tuple[int, int]], rows: int = 30, cols: int = 40) -> str:
    lines = ["type octile", f"height {rows}", f"width {cols}", "map"]
    for r in range(rows):
        lines.append("".join("@" if (r, c) in blocked else "." for c in range(cols)))
    (tmp_path / "prior.map").write_text("\n".join(lines) + "\n", encoding="ascii")
    return "prior.map"


def _png_file(tmp_path: Path, blocked: set[tuple[int, int]], rows: int = 30, cols: int = 40) -> str:
    from PIL import Image

    img = np.full((rows, cols), 255, dtype=np.uint8)
    for r, c in blocked:
        img[rows - 1 - r, c] = 0  # the image's top row is the highest y
    Image.fromarray(img).save(tmp_path / "prior.png")
    return "prior.png"


@pytest.mark.parametrize("maker", [_map_file, _png_file])
@pytest.mark.parametrize("kind, index, name", [("goals", 0, "G1"), ("robots", 0, "R1")])
def test_a_robot_or_goal_on_a_prior_map_obstacle_is_refused(
    maker: Any, kind: str, index: int, name: str, tmp_path: Path
) -> None:
    x, y = RICH[kind][index]["position"]
    file = maker(tmp_path, {(y, x)})  # 1 m cells from (0, 0): cell (row y, col x)
    data = _set(RICH, "prior", {"known": "shapes", "map": {"file": file, "resolution": 1.0}})
    p = _write(tmp_path, data)
    with pytest.raises(
        InputError, match=rf"{kind}\.{index} \({name}\) \w+ inside an obstacle of prior\.map"
    ):
        SimScenario.load(p)
    free = maker(tmp_path, {(y + 2, x + 2)})
    assert free == file
    SimScenario.load(p)  # the neighbouring cell is free


def test_a_map_file_too_large_or_unreadable_is_refused(tmp_path: Path) -> None:
    (tmp_path / "big.map").write_text("type octile\nheight 1000000\nwidth 1000000\nmap\n")
    data = _set(_drop(RICH, "world.size"), "world.map", {"file": "big.map"})
    with pytest.raises(InputError, match=r"world\.map\.file: .*1000000 x 1000000 cells"):
        SimScenario.load(_write(tmp_path, data))
    data = _set(_drop(RICH, "world.size"), "world.map", {"file": "missing.map"})
    with pytest.raises(InputError, match=r"world\.map\.file: cannot read"):
        SimScenario.load(_write(tmp_path, data))
    (tmp_path / "junk.png").write_bytes(b"not a png")
    data = _set(_drop(RICH, "world.size"), "world.map", {"file": "junk.png"})
    with pytest.raises(InputError, match=r"world\.map\.file: cannot read the image"):
        SimScenario.load(_write(tmp_path, data))
    data = _set(RICH, "world.map", {"file": "maze.txt"})
    with pytest.raises(InputError, match=r"world\.map\.file: .*\.map or an image"):
        SimScenario.load(_write(tmp_path, data))


def test_a_world_sized_by_its_map_file_is_bounded_by_the_raster(tmp_path: Path) -> None:
    # 400 x 400 map cells of 10 m at 0.25 m raster cells: 256 million raster cells
    rows = cols = 400
    lines = ["type octile", f"height {rows}", f"width {cols}", "map", *["." * cols] * rows]
    (tmp_path / "w.map").write_text("\n".join(lines) + "\n")
    data = _set(_drop(RICH, "world.size"), "world.map", {"file": "w.map", "resolution": 10.0})
    with pytest.raises(InputError, match="256,000,000 raster cells"):
        SimScenario.load(_write(tmp_path, data))


# -- 5. the time step ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kind, speed, dt, bad",
    [
        ("car", 1.0, 5.0, True),  # 5 m a step; half the car's width is 1 m
        ("car", 2.5, 0.5, True),
        ("car", 2.5, 0.4, False),
        ("car", 1.0, 1.0, False),
        ("omni", 1.5, 0.3, True),  # 0.45 m a step; half the omni's side is 0.4 m
        ("omni", 1.5, 0.25, False),
        ("omni", 3.0, 0.2, True),
    ],
)
def test_a_time_step_too_long_for_a_robot_is_refused(
    kind: str,
    speed: float,
    dt: float,
    bad: bool,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    data = _set(RICH, "robots.0", {"name": "R1", "position": [3, 3], "kind": kind, "speed": speed})
    data = _set(_set(_set(data, "sim.dt", dt), "sim.path_period", 5), "sim.mission_period", 5)
    if not bad:
        sc = SimScenario.from_data(data, "s.yaml")
        assert sc.robots[0].speed * sc.sim.dt <= sc.robots[0].max_step + 1e-12
        return
    msg = _refused(data)
    assert f"sim.dt: {dt:g} s is too long for robots.0 (R1)" in msg
    assert "use sim.dt <= " in msg
    assert "too long for robots.0 (R1)" in _exit_2(
        ["run", str(_write(tmp_path, data)), "--no-files"], capsys
    )


@pytest.mark.parametrize("name", sorted(shipped_scenarios()))
def test_shipped_scenarios_validate_with_the_fast_time_step(name: str) -> None:
    sc = SimScenario.load(shipped_scenarios()[name])
    fast = sc.with_sim(dt=max(sc.sim.dt, 0.25), plan_time_limit=min(sc.sim.plan_time_limit, 0.1))
    assert fast.sim.dt == max(sc.sim.dt, 0.25)
    assert fast.raster_shape == sc.raster_shape


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"dt": 5.0, "path_period": 5.0, "mission_period": 5.0}, "sim.dt: 5 s is too long"),
        ({"dt": math.nan}, "sim.dt: must be a finite number"),
        ({"dt": 1.0}, "rates must be ordered"),
        ({"max_time": 1e6, "dt": 0.1}, "steps"),
        ({"map_resolution": 0.3}, "whole multiple"),
        ({"bogus": 1}, "sim.bogus: unknown field"),
    ],
)
def test_with_sim_validates_as_a_file_would(changes: dict[str, float], message: str) -> None:
    sc = SimScenario.load(shipped_scenarios()["one-car"])
    with pytest.raises(InputError, match=message.replace(".", r"\.")):
        sc.with_sim(**changes)


# -- 6. seeds --------------------------------------------------------------------------------

BAD_SEEDS = [-1, -(2**63), 2**63, 2**64, 10**30]


@pytest.mark.parametrize("seed", BAD_SEEDS)
def test_run_seed_out_of_range_exits_2(seed: int, capsys: pytest.CaptureFixture[str]) -> None:
    err = _exit_2(["run", "one-car", "--no-files", "--seed", str(seed)], capsys)
    assert "seed" in err


@pytest.mark.parametrize("seed", [*BAD_SEEDS, True, 1.5, "3", None])
def test_with_seed_refuses_bad_seeds(seed: Any) -> None:
    sc = SimScenario.load(shipped_scenarios()["one-car"])
    with pytest.raises(InputError, match="seed"):
        sc.with_seed(seed)


@pytest.mark.parametrize("seed", [0, 1, 2**32, 2**63 - 1])
def test_seeds_in_range_build_the_clutter(seed: int) -> None:
    from grammps.sim.world import build_world

    sc = SimScenario.from_data(RICH, "s.yaml").with_seed(seed)
    assert sc.seed == seed
    build_world(sc)
    clutter_seed = _set(RICH, "world.clutter.seed", seed)
    build_world(SimScenario.from_data(clutter_seed, "s.yaml"))


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(min_value=-(2**70), max_value=2**70))
def test_any_integer_seed_is_either_usable_or_refused(seed: int) -> None:
    sc = SimScenario.from_data(_set(RICH, "world.clutter.count", 0), "s.yaml")
    if 0 <= seed < 2**63:
        np.random.default_rng(sc.with_seed(seed).seed)
    else:
        with pytest.raises(InputError, match="seed"):
            sc.with_seed(seed)
        assert "  seed: " in _refused(_set(RICH, "seed", seed))
        assert "  world.clutter.seed: " in _refused(_set(RICH, "world.clutter.seed", seed))


# -- 7. sensor ranges ------------------------------------------------------------------------


@pytest.mark.parametrize("rng", [1e6, 1e7, 100.0, 36.1])
def test_a_sensor_range_beyond_the_world_is_clipped_to_its_diagonal(rng: float) -> None:
    data = _set(_set(RICH, "world.size", [30, 20]), "robots.0.sensor.range", rng)
    data = _set(data, "goals.0.position", [25, 15])
    data = _set(data, "world.obstacles", [])
    data = _set(data, "prior", "none")
    sc = SimScenario.from_data(data, "s.yaml")
    assert sc.robots[0].sensor_range == pytest.approx(math.hypot(30, 20))
    assert sc.with_sim(dt=0.25).robots[0].sensor_range == pytest.approx(math.hypot(30, 20))


def test_a_default_sensor_range_is_clipped_too() -> None:
    data = {
        "world": {"size": [5, 5]},
        "robots": [{"name": "R1", "position": [2.5, 2.5], "length": 4, "width": 1}],
        "mission": "R1(G1)",
        "goals": [{"name": "G1", "position": [4, 4]}],
    }
    sc = SimScenario.from_data(data, "s.yaml")
    assert sc.robots[0].sensor_range == pytest.approx(math.hypot(5, 5))  # 8 m by default


def test_a_sensor_range_within_the_world_is_kept() -> None:
    assert SimScenario.from_data(RICH, "s.yaml").robots[0].sensor_range == 8.0


# -- 8. files that are not scenarios ---------------------------------------------------------


def _deep(n: int, style: str) -> str:
    if style == "flow-list":
        return "a: " + "[" * n + "]" * n + "\n"
    if style == "flow-map":
        return "a: " + "{a: " * n + "1" + "}" * n + "\n"
    if style == "block-list":
        return "a:\n" + "".join(" " * i + "-\n" for i in range(1, n)) + " " * n + "- 1\n"
    if style == "top-list":
        return "[" * n + "]" * n + "\n"
    raise AssertionError(style)


@pytest.mark.parametrize("style", ["flow-list", "flow-map", "top-list"])
@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 1000, 20_000])
def test_deeply_nested_yaml_is_refused(
    style: str, depth: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "deep.yaml"
    p.write_text(_deep(depth, style))
    with pytest.raises(InputError, match="nested too deeply"):
        load_yaml(p)
    for argv in (["run", str(p)], ["compile", "--scenario", str(p)]):
        assert "nested too deeply" in _exit_2(argv, capsys)


@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 2000])
def test_deeply_nested_block_yaml_is_refused(depth: int, tmp_path: Path) -> None:
    p = tmp_path / "deep.yaml"
    p.write_text(_deep(depth, "block-list"))
    with pytest.raises(InputError, match="nested too deeply"):
        load_yaml(p)


def test_nesting_within_the_limit_is_read(tmp_path: Path) -> None:
    p = tmp_path / "ok.yaml"
    p.write_text(_deep(MAX_DEPTH - 2, "flow-list"))
    assert "a" in load_yaml(p)


_BILLION_LAUGHS = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 10)}]\n"
    for a, b in zip("abcdefgh", "bcdefghi", strict=True)
)

NOT_SCENARIOS: list[tuple[bytes, str]] = [
    (b"", "empty"),
    (b"   \n\n# only a comment\n", "empty"),
    (b"- 1\n- 2\n", "mapping"),
    (b"just a string\n", "mapping"),
    (b"42\n", "mapping"),
    (b"name: \xff\xfe broken\n", "not UTF-8"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "NUL"),
    (b"\x00\x01\x02\x03garbage", "NUL"),
    (b"a: 1\n---\nb: 2\n", "not valid YAML"),
    (b"a: [1, 2\n", "not valid YAML"),
    (b"a: !!python/object:os.system x\n", "not valid YAML"),
    (b"? [1, 2]\n: 3\n", "not valid YAML"),
    (b"\ta: 1\n", "not valid YAML"),
    (b"a: *nowhere\n", "not valid YAML"),
    (_BILLION_LAUGHS.encode(), "too many values"),
]


@pytest.mark.parametrize("content, message", NOT_SCENARIOS)
def test_files_that_are_not_scenarios_are_refused(
    content: bytes, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "bad.yaml"
    p.write_bytes(content)
    with pytest.raises(InputError, match=message):
        load_yaml(p)
    for argv in (
        ["run", str(p)],
        ["compile", "--scenario", str(p)],
        ["plan", "--scenario", str(p)],
    ):
        err = _exit_2(argv, capsys)
        assert "bad.yaml" in err and message in err


def test_a_huge_file_is_refused_without_reading_it_all(tmp_path: Path) -> None:
    p = tmp_path / "huge.yaml"
    with p.open("wb") as fh:
        fh.write(b"name: x\ndescription: '")
        fh.seek(MAX_FILE_BYTES + 10)
        fh.write(b"'\n")
    with pytest.raises(InputError, match="too large"):
        load_yaml(p)


@pytest.mark.parametrize("path", ["/dev/null", "."])
def test_special_files_are_refused(path: str, capsys: pytest.CaptureFixture[str]) -> None:
    _exit_2(["compile", "--scenario", path], capsys)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(content=st.binary(max_size=300) | st.text(max_size=300).map(lambda t: t.encode("utf-8")))
def test_arbitrary_bytes_never_give_a_traceback(
    content: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "fuzz.yaml"
    p.write_bytes(content)
    assert main(["compile", "--scenario", str(p)]) == 2
    assert "Traceback" not in capsys.readouterr().err


_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
_tree = st.recursive(
    _leaf,
    lambda kids: (
        st.lists(kids, max_size=4)
        | st.dictionaries(
            st.sampled_from(["name", "position", "size", "radius", "type", "world", "x", "robots"]),
            kids,
            max_size=4,
        )
    ),
    max_leaves=20,
)


@settings(max_examples=150, deadline=None)
@given(
    path=st.sampled_from(
        [
            "robots",
            "robots.0",
            "robots.0.position",
            "robots.0.sensor",
            "goals",
            "world",
            "world.obstacles",
            "world.obstacles.0",
            "world.clutter",
            "prior",
            "events",
            "events.1.shape",
            "sim",
            "world.map",
            "costs",
            "metric",
            "mission",
            "seed",
            "name",
        ]
    ),
    value=_tree,
)
def test_any_value_anywhere_is_either_valid_or_refused_with_a_message(
    path: str, value: Any
) -> None:
    data = _set(RICH, path, value)
    try:
        SimScenario.from_data(data, "s.yaml")
    except InputError as exc:
        assert str(exc).startswith("s.yaml")


def test_many_small_obstacles_are_bounded_too() -> None:
    # each obstacle has a cost of its own, however small the raster (a 10 x 10 m world)
    shapes = [
        {"type": "circle", "center": [5 + (i % 7) * 0.1, 8], "radius": 0.05} for i in range(60_000)
    ]
    data = {
        "world": {"size": [10, 10], "obstacles": shapes},
        "robots": [{"name": "R1", "position": [2, 2], "kind": "omni"}],
        "mission": "R1(G1)",
        "goals": [{"name": "G1", "position": [8, 2]}],
    }
    assert "drawing the obstacles" in _refused(data)
    SimScenario.from_data({**data, "world": {"size": [10, 10], "obstacles": shapes[:500]}}, "s")


def test_a_long_bad_name_gives_a_short_message() -> None:
    msg = _refused(_set(RICH, "robots.0.name", "9" * 100_000))
    assert "robots.0.name: " in msg and len(msg) < 500


@pytest.mark.parametrize("where", ["world.map", "prior.map"])
def test_map_files_are_checked_even_when_the_world_has_a_size(where: str, tmp_path: Path) -> None:
    (tmp_path / "big.map").write_text("type octile\nheight 1000000000\nwidth 1000000000000\nmap\n")
    data = _set(RICH, where, {"file": "big.map"})
    if where == "prior.map":
        data = _set(data, "prior.known", "shapes")
    with pytest.raises(InputError, match=rf"{where}\.file: .*cells"):
        SimScenario.load(_write(tmp_path, data))
    data = _set(data, f"{where}.file", "nowhere.map")
    with pytest.raises(InputError, match=rf"{where}\.file: cannot read"):
        SimScenario.load(_write(tmp_path, data))
