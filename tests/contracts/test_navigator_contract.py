"""The LocalNavigator contract, run against every shipped navigator and the docs' example.

``ArcNavigator`` (cars and omni robots) and ``GreedyNavigator``, the user's navigator of
``docs/simulation.md`` (omni robots), taken from the page as written.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from contracts.doc_examples import doc_class
from grammps.sim import _kernels as K
from grammps.sim import parts
from grammps.sim.navigator import ArcNavigator, LocalNavigator, NavigatorView
from grammps.sim.vehicle import Arc, Command, VehicleParams, make_vehicle

CAR = VehicleParams("car", 2.0, 4.0, 2.0, turn_radius=5.0, accel=1.0)
OMNI = VehicleParams("omni", 0.8, 0.8, 1.5, accel=1.5)

#: every navigator (name -> (factory, the vehicles it drives))
NAVIGATORS: dict[str, tuple[Callable[[], LocalNavigator], tuple[VehicleParams, ...]]] = {
    "arc": (ArcNavigator, (CAR, OMNI)),
    "docs-greedy": (lambda: doc_class("simulation.md", "GreedyNavigator")(), (OMNI,)),
}
CASES = [(name, v) for name, (_, vs) in NAVIGATORS.items() for v in vs]


@pytest.fixture(params=CASES, ids=[f"{n}-{v.kind}" for n, v in CASES])
def case(request: pytest.FixtureRequest) -> tuple[LocalNavigator, VehicleParams]:
    name, vehicle = request.param
    return NAVIGATORS[name][0](), vehicle


def test_every_shipped_navigator_is_checked() -> None:
    assert set(parts.NAVIGATORS) <= set(NAVIGATORS)


def _view(
    pose: tuple[float, float, float],
    goal: tuple[float, float] | None,
    local: np.ndarray,
    votes: np.ndarray | None = None,
    speed: float = 0.0,
) -> NavigatorView:
    return NavigatorView(0.0, pose, speed, local, (0.0, 0.0), 0.25, goal, votes, 1.0)


def _open_map() -> np.ndarray:
    local = np.full((160, 160), K.FREE, dtype=np.int8)
    local[0, :] = local[-1, :] = local[:, 0] = local[:, -1] = K.OBSTACLE
    return local


def test_is_a_navigator_and_sets_up_its_arcs(case: tuple[LocalNavigator, VehicleParams]) -> None:
    nav, vehicle = case
    assert isinstance(nav, LocalNavigator)
    arcs = nav.setup(vehicle)
    assert arcs and all(isinstance(a, Arc) for a in arcs)
    for a in arcs:
        s = a.samples[:, 0]
        assert a.samples.shape[1] == 4 and (np.diff(s) > 0).all() and s[0] > 0
        # samples in the robot's frame: no farther from it than the distance along the arc
        assert (np.hypot(a.samples[:, 1], a.samples[:, 2]) <= s + 1e-9).all()
    nav.shutdown()


def test_no_goal_means_speed_zero(case: tuple[LocalNavigator, VehicleParams]) -> None:
    nav, vehicle = case
    nav.setup(vehicle)
    cmd = nav.tick(_view((20.0, 20.0, 0.0), None, _open_map()))
    assert isinstance(cmd, Command) and cmd.speed == 0.0


def test_tick_leaves_the_view_as_it_was(case: tuple[LocalNavigator, VehicleParams]) -> None:
    nav, vehicle = case
    arcs = nav.setup(vehicle)
    local = _open_map()
    local[80:90, 100:104] = K.OBSTACLE
    votes = np.linspace(-1, 1, len(arcs))
    votes[::4] = np.nan
    others = np.array([[24.0, 20.0, 0.0, 0.4, 0.4]])
    view = NavigatorView(1.0, (20.0, 20.0, 0.0), 0.5, local, (0.0, 0.0), 0.25, (35.0, 20.0),
                         votes, 1.0, others)  # fmt: skip
    before = (local.copy(), votes.copy(), others.copy())
    nav.tick(view)
    assert np.array_equal(view.local_map, before[0])
    assert np.array_equal(view.votes, before[1], equal_nan=True)
    assert np.array_equal(view.others, before[2])


@pytest.mark.parametrize("advice", ["none", "toward-goal"])
def test_reaches_a_goal_in_open_space_without_hitting_anything(
    case: tuple[LocalNavigator, VehicleParams], advice: str
) -> None:
    nav, params = case
    arcs = nav.setup(params)
    veh = make_vehicle(params, 8.0, 8.0, 0.0)
    local = _open_map()
    local[50:70, 60:64] = K.OBSTACLE  # a wall between start and goal
    goal = (30.0, 30.0)
    dt = 0.2
    for step in range(600):
        votes = None
        if advice == "toward-goal":  # vote each arc by how much closer its end gets
            x, y, h = veh.pose
            ends = np.array(
                [
                    math.dist(
                        (
                            x + a.samples[-1, 1] * math.cos(h) - a.samples[-1, 2] * math.sin(h),
                            y + a.samples[-1, 1] * math.sin(h) + a.samples[-1, 2] * math.cos(h),
                        ),
                        goal,
                    )
                    for a in arcs
                ]
            )
            votes = 1 - 2 * (ends - ends.min()) / max(float(np.ptp(ends)), 1e-9)
        view = NavigatorView(step * dt, veh.pose, veh.speed, local, (0.0, 0.0), 0.25, goal,
                             votes, 1.0)  # fmt: skip
        veh.step(nav.tick(view), dt)
        assert not K.footprint_blocked(
            local, K.OBSTACLE, 0.0, 0.0, 0.25, veh.x, veh.y, veh.heading,
            params.half_length - 0.125, params.half_width - 0.125,
        ), (step, veh.pose)  # fmt: skip
        if math.dist(veh.pose[:2], goal) <= 1.0:
            break
    assert math.dist(veh.pose[:2], goal) <= 1.0
    nav.shutdown()
