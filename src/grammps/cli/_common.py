"""Helpers shared by the sub-commands: reading missions and scenarios, the built-in example."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path

from grammps.errors import InputError
from grammps.mission.ast import Mission
from grammps.mission.parser import parse_mission, read_mission_arg
from grammps.scenario import Scenario, load_yaml
from grammps.sim.scenario import SimScenario, is_simulation_data

__all__ = [
    "COMPILING",
    "EXAMPLE_MISSION",
    "example_scenario_path",
    "load_mission",
    "load_scenario",
    "warm_kernels",
]

#: What a command says while numba compiles its kernels (a cold cache: the first run).
COMPILING = "compiling the numba kernels (first run only; about a minute)"

#: The paper's slide example, the default of ``grammps compile``.
EXAMPLE_MISSION = "(R1 | R2)(G1 & G2 & G3 & G4) -> (R1 & R2)(G5)"


def example_scenario_path() -> Path:
    """The built-in example scenario (the slide example with positions and speeds)."""
    return Path(str(resources.files("grammps") / "data" / "slide.yaml"))


def load_scenario(path: str | None) -> Scenario:
    """The scenario at ``path``, or the built-in example when ``path`` is None.

    A simulation scenario (a file with a ``world``, ``prior``, ``events``, ``sim`` or ``seed``
    field) is read and validated as one (a :class:`~grammps.sim.scenario.SimScenario`), any
    other file as a base :class:`~grammps.scenario.Scenario`; both refuse unknown fields.
    """
    p = Path(path) if path is not None else example_scenario_path()
    data = load_yaml(p)
    if is_simulation_data(data):
        return SimScenario.from_data(data, str(p), str(p.resolve().parent))
    return Scenario.from_data(data, str(p))


def load_mission(arg: str | None, scenario: Scenario | None) -> tuple[Mission, str]:
    """Parse the mission argument (text or ``@file``), or the scenario's mission.

    Names are checked against the scenario when there is one. Returns the mission and its text.
    """
    if arg is None:
        if scenario is None or scenario.mission is None:
            raise InputError("no mission given, and the scenario has no 'mission' field")
        text, source = scenario.mission, "scenario mission"
    else:
        text, source = read_mission_arg(arg)
    if scenario is None:
        return parse_mission(text, source=source), text
    return (
        parse_mission(text, robots=scenario.robot_names, goals=scenario.goal_names, source=source),
        text,
    )


def warm_kernels(on_slow: Callable[[], None], *, delay: float = 1.0) -> float:
    """Compile (or load from numba's cache) the path and planner kernels; return the seconds.

    ``on_slow`` is called, once and from a timer thread, if this is still busy after ``delay``
    seconds — a cold cache, where numba compiles for about a minute — so that the command can
    say so instead of showing a progress bar stuck at zero. With a warm cache loading takes a
    fraction of a second and nothing is said.
    """
    from grammps.paths import warmup as warm_paths
    from grammps.planner.whole import warmup as warm_planner

    timer = threading.Timer(delay, on_slow)
    timer.daemon = True
    t0 = time.perf_counter()
    timer.start()
    try:
        warm_paths()
        warm_planner()
    finally:
        timer.cancel()
    return time.perf_counter() - t0
