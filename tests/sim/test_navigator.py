"""Local navigators: the protocol, and the arc navigator's safety and obedience."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grammps.sim import _kernels as K
from grammps.sim.navigator import ArcNavigator, ArcNavigatorParams, LocalNavigator, NavigatorView
from grammps.sim.scenario import SimScenario
from grammps.sim.vehicle import Arc, Command, VehicleParams

CAR = VehicleParams("car", 2.0, 4.0, 2.0, turn_radius=5.0)
OMNI = VehicleParams("omni", 0.8, 0.8, 1.5, accel=1.5)


def _view(
    nav: ArcNavigator,
    local: np.ndarray,
    pose: tuple[float, float, float],
    goal: tuple[float, float] | None,
    votes: np.ndarray | None = None,
    speed: float = 0.0,
    t: float = 0.0,
) -> NavigatorView:
    return NavigatorView(t, pose, speed, local, (0.0, 0.0), 0.25, goal, votes)


def _empty() -> np.ndarray:
    return np.full((160, 160), K.FREE, dtype=np.int8)


@pytest.mark.parametrize("vehicle", [CAR, OMNI], ids=["car", "omni"])
def test_is_a_navigator(vehicle: VehicleParams) -> None:
    nav = ArcNavigator()
    assert isinstance(nav, LocalNavigator)
    arcs = nav.setup(vehicle)
    assert arcs and all(isinstance(a, Arc) for a in arcs)


def test_stops_without_a_goal() -> None:
    nav = ArcNavigator()
    nav.setup(CAR)
    assert nav.tick(_view(nav, _empty(), (20.0, 20.0, 0.0), None)).speed == 0.0


def test_follows_safe_votes() -> None:
    nav = ArcNavigator()
    arcs = nav.setup(CAR)
    votes = np.full(len(arcs), 10.0)
    want = 3  # a right turn
    votes[want] = 0.0
    cmd = nav.tick(_view(nav, _empty(), (20.0, 20.0, 0.0), (30.0, 20.0), votes))
    assert cmd.speed > 0 and cmd.curvature == pytest.approx(arcs[want].curvature)


def test_never_takes_a_vetoed_arc() -> None:
    nav = ArcNavigator()
    arcs = nav.setup(CAR)
    votes = np.array([0.0 if abs(a.curvature) < 1e-9 and not a.reverse else 5.0 for a in arcs])
    far = _empty()
    far[76:84, 116:120] = K.OBSTACLE  # a post 9 m ahead: the straight arc is safe for now
    cmd = nav.tick(_view(nav, far, (20.0, 20.0, 0.0), (40.0, 20.0), votes))
    assert cmd.speed > 0 and cmd.curvature == 0.0
    near = _empty()
    near[76:84, 90:94] = K.OBSTACLE  # a post 2.5 m ahead: the straight arc is vetoed
    nav = ArcNavigator()
    nav.setup(CAR)
    cmd = nav.tick(_view(nav, near, (20.0, 20.0, 0.0), (40.0, 20.0), votes))
    assert nav.vetoed > 0
    straight = next(i for i, a in enumerate(arcs) if a.curvature == 0.0 and not a.reverse)
    assert nav.chosen != straight
    assert cmd.speed <= 0.0 or cmd.curvature != 0.0


def test_stops_or_backs_up_when_boxed_in() -> None:
    nav = ArcNavigator()
    nav.setup(CAR)
    local = np.full((160, 160), K.OBSTACLE, dtype=np.int8)
    local[75:85, 70:90] = K.FREE  # a box just around the car, 5 x 2.5 m
    cmd = nav.tick(_view(nav, local, (20.0, 20.0, 0.0), (40.0, 20.0)))
    assert cmd.speed == 0.0


def test_cars_back_up_only_into_space_seen_free() -> None:
    nav = ArcNavigator()
    nav.setup(CAR)
    local = np.zeros((160, 160), dtype=np.int8)  # unknown everywhere
    local[:, 92:] = K.OBSTACLE  # a wall right ahead
    assert nav.tick(_view(nav, local, (20.0, 20.0, 0.0), (40.0, 20.0))).speed == 0.0
    local[70:90, 40:92] = K.FREE  # now seen free behind
    assert nav.tick(_view(nav, local, (20.0, 20.0, 0.0), (40.0, 20.0), t=0.2)).speed < 0


def test_omni_heads_for_the_goal_without_votes() -> None:
    nav = ArcNavigator()
    nav.setup(OMNI)
    cmd = nav.tick(_view(nav, _empty(), (20.0, 20.0, 0.0), (20.0, 30.0)))
    assert cmd.speed > 0 and cmd.direction == pytest.approx(math.pi / 2, abs=0.25)


def test_params_validate() -> None:
    with pytest.raises(ValueError):
        ArcNavigatorParams(margin=-1.0)


class StraightToGoal:
    """A user's navigator: straight for the goal, ignoring the votes, stopping before obstacles."""

    def __init__(self) -> None:
        self.ticks = 0
        self.shut = False

    def setup(self, vehicle: VehicleParams) -> list[Arc]:
        self.vehicle = vehicle
        s = np.linspace(0.5, 3.0, 6)
        return [Arc(0.0, 0.0, False, np.stack([s, s, 0 * s, 0 * s], axis=1))]

    def tick(self, view: NavigatorView) -> Command:
        self.ticks += 1
        if view.goal is None:
            return Command()
        x, y, h = view.pose
        a = math.atan2(view.goal[1] - y, view.goal[0] - x) - h
        ahead = (x + 1.0 * math.cos(h + a), y + 1.0 * math.sin(h + a))
        r, c = int(ahead[1] / view.resolution), int(ahead[0] / view.resolution)
        if view.local_map[r, c] == K.OBSTACLE:
            return Command()
        return Command(self.vehicle.max_speed, 0.0, a)

    def shutdown(self) -> None:
        self.shut = True


def test_a_users_navigator_runs_a_mission(tmp_path: object) -> None:
    from grammps.sim.loop import Simulation

    sc = SimScenario.model_validate(
        {
            "name": "mine",
            "world": {"size": [30, 20]},
            "robots": [{"name": "R1", "position": [3, 3], "kind": "omni", "speed": 1.5}],
            "goals": [{"name": "G1", "position": [25, 15]}, {"name": "G2", "position": [25, 4]}],
            "mission": "R1(G1 & G2)",
        }
    )
    navs: list[StraightToGoal] = []

    def factory(spec: object) -> LocalNavigator:
        navs.append(StraightToGoal())
        return navs[-1]

    res = Simulation(sc, navigator_factory=factory, record_frames=False).run()
    assert res.completed
    assert navs[0].ticks > 10 and navs[0].shut
