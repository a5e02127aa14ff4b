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


def _votes_for(nav: ArcNavigator, long: np.ndarray, *cuts: np.ndarray) -> np.ndarray:
    """A vote vector over the navigator's vote arcs: the driven arcs, then the forward ones cut
    to each of ``vote_fractions`` (vetoed unless given)."""
    n_fwd = sum(not a.reverse for a in nav.arcs)
    levels = list(cuts) + [np.full(n_fwd, np.nan)] * (len(nav.params.vote_fractions) - len(cuts))
    out = np.concatenate([long, *levels])
    assert out.shape == (len(nav.vote_arcs),)
    return out


def test_vote_arcs_are_the_driven_ones_then_the_forward_ones_cut() -> None:
    nav = ArcNavigator()
    arcs = nav.setup(CAR)
    assert arcs == nav.vote_arcs and arcs[: len(nav.arcs)] == nav.arcs
    fwd = [a for a in nav.arcs if not a.reverse]
    rest = arcs[len(nav.arcs) :]
    assert len(rest) == len(fwd) * len(nav.params.vote_fractions)
    for k, frac in enumerate(nav.params.vote_fractions):
        for a, b in zip(fwd, rest[k * len(fwd) : (k + 1) * len(fwd)], strict=True):
            assert (b.curvature, b.direction, b.reverse) == (a.curvature, a.direction, False)
            assert b.length == pytest.approx(frac * a.length)


def test_follows_safe_votes() -> None:
    nav = ArcNavigator()
    nav.setup(CAR)
    want = 3  # a right turn
    long = np.full(len(nav.arcs), -1.0)
    long[want] = 1.0
    cmd = nav.tick(_view(nav, _empty(), (20.0, 20.0, 0.0), (30.0, 20.0), _votes_for(nav, long)))
    assert cmd.speed > 0 and cmd.curvature == pytest.approx(nav.arcs[want].curvature)


def test_an_arc_the_planner_vetoes_is_judged_by_its_longest_cut() -> None:
    nav = ArcNavigator()
    nav.setup(CAR)
    n = len(nav.arcs)
    long = np.full(n, np.nan)
    long[10] = -1.0  # the only long arc with a vote, and a bad one
    half = np.full(n - 3, -1.0)
    half[2] = 1.0  # the half of a right turn leads the right way
    votes = _votes_for(nav, long, half)
    cmd = nav.tick(_view(nav, _empty(), (20.0, 20.0, 0.0), (30.0, 20.0), votes))
    assert nav.chosen == 2 and cmd.curvature == pytest.approx(nav.arcs[2].curvature)
    # vetoed at full and half length, the quarter decides
    quarter = np.full(n - 3, -1.0)
    quarter[12] = 1.0
    nav = ArcNavigator()
    nav.setup(CAR)
    votes = _votes_for(nav, np.full(n, np.nan), np.full(n - 3, np.nan), quarter)
    nav.tick(_view(nav, _empty(), (20.0, 20.0, 0.0), (30.0, 20.0), votes))
    assert nav.chosen == 12


def test_every_arc_vetoed_falls_back_to_the_goal_direction() -> None:
    nav = ArcNavigator()
    nav.setup(OMNI)
    votes = np.full(len(nav.vote_arcs), np.nan)
    cmd = nav.tick(_view(nav, _empty(), (20.0, 20.0, 0.0), (20.0, 30.0), votes))
    assert cmd.speed > 0 and cmd.direction == pytest.approx(math.pi / 2, abs=0.25)


def test_never_takes_a_vetoed_arc() -> None:
    nav = ArcNavigator()
    nav.setup(CAR)
    arcs = nav.arcs
    long = np.array([1.0 if abs(a.curvature) < 1e-9 and not a.reverse else 0.0 for a in arcs])
    votes = _votes_for(nav, long)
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


def test_threading_a_gap_slows_down() -> None:
    """An arc clear all the way between obstacles that block its neighbours early: the body
    sweeps more between samples than they show, so the car goes slowly."""
    nav = ArcNavigator()
    nav.setup(CAR)
    long = np.array([1.0 if abs(a.curvature) < 1e-9 and not a.reverse else -1.0 for a in nav.arcs])
    votes = _votes_for(nav, long)
    open_cmd = nav.tick(_view(nav, _empty(), (20.0, 20.0, 0.0), (40.0, 20.0), votes, speed=2.0))
    gap = _empty()
    gap[68:73, 92:] = K.OBSTACLE  # walls 1.75 m right and left of the centre line, from 3 m on
    gap[88:93, 92:] = K.OBSTACLE
    nav = ArcNavigator()
    nav.setup(CAR)
    cmd = nav.tick(_view(nav, gap, (20.0, 20.0, 0.0), (40.0, 20.0), votes, speed=2.0))
    assert nav.arcs[nav.chosen or 0].curvature == 0.0
    assert open_cmd.speed == CAR.max_speed and 0 < cmd.speed < open_cmd.speed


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
    with pytest.raises(ValueError, match="vote_fractions"):
        ArcNavigatorParams(vote_fractions=(0.25, 0.5))
    with pytest.raises(ValueError, match="vote_weight"):
        ArcNavigatorParams(vote_weight=math.inf)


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


#: numbers the navigator's cycle may hold: none tunes it (halves and doubles of physics and of
#: the documented vote formula, signs, float tolerances)
_PLAIN_NUMBERS = {0, 1, 2, 0.5, 1e-9, 1e-12}


@pytest.mark.parametrize(
    "method", ["tick", "_margin", "_advice", "_inside_turn", "_dt", "_turning", "_goal_side"]
)
def test_the_cycle_has_no_tuning_constant_outside_its_params(method: str) -> None:
    """Every tuning number of ArcNavigator's cycle is a field of ArcNavigatorParams."""
    import ast
    import inspect
    import textwrap

    tree = ast.parse(textwrap.dedent(inspect.getsource(getattr(ArcNavigator, method))))
    body = tree.body[0]
    assert isinstance(body, ast.FunctionDef)
    doc = ast.get_docstring(body)
    numbers = {
        n.value
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant)
        and isinstance(n.value, int | float)
        and not isinstance(n.value, bool)
        and n.value != doc
    }
    assert numbers <= _PLAIN_NUMBERS, sorted(numbers - _PLAIN_NUMBERS)


def test_the_moved_constants_tune_the_navigator() -> None:
    """The approach speed, the creep speed and the squeeze margin come from the params."""
    local = _empty()
    default = ArcNavigator()
    default.setup(OMNI)
    brisk = ArcNavigator(ArcNavigatorParams(approach_time=0.25, approach_fraction=1.0))
    brisk.setup(OMNI)
    near_goal = (21.0, 20.0)  # 1 m ahead
    slow = default.tick(_view(default, local, (20.0, 20.0, 0.0), near_goal)).speed
    fast = brisk.tick(_view(brisk, local, (20.0, 20.0, 0.0), near_goal)).speed
    assert slow == pytest.approx(0.5)  # max(0.3 * 1.5, 1 m / 2 s)
    assert fast > slow
    # a vehicle that made no headway for stuck_time squeezes with squeeze_margin
    nav = ArcNavigator(ArcNavigatorParams(stuck_time=1.0, squeeze_margin=0.01, margin=0.3))
    nav.setup(OMNI)
    margins = [nav._margin(_view(nav, local, (5.0, 5.0, 0.0), (9.0, 9.0), t=t)) for t in (0, 1)]
    assert margins == [0.3, 0.01]
    with pytest.raises(ValueError, match="min_speed_fraction"):
        ArcNavigatorParams(min_speed_fraction=0.0)
    with pytest.raises(ValueError, match="approach_time"):
        ArcNavigatorParams(approach_time=0.0)


def _uturn(wall_x: float) -> SimScenario:
    """A car facing a wall across its way, its goal behind it on the left: no forward arc
    reaches it, it must turn round in several moves."""
    return SimScenario.model_validate(
        {
            "name": "uturn",
            "seed": 1,
            "world": {
                "size": [30, 16],
                "obstacles": [{"type": "rect", "center": [wall_x, 8], "size": [2, 16]}],
            },
            "robots": [
                {"name": "R1", "position": [4, 5], "heading": 0, "kind": "car", "speed": 2.0}
            ],
            "goals": [{"name": "G1", "position": [3, 10]}],
            "mission": "R1(G1)",
            "sim": {"max_time": 300},
        }
    )


@pytest.mark.parametrize("wall_x", [10.0, 14.0])
def test_a_car_in_a_tight_spot_turns_round_in_several_moves(wall_x: float) -> None:
    # before the multi-point turn (turn_commit_time) the car rocked between two poses for ever
    # (the votes, or the goal inside its turning circle, undid each backing up)
    from grammps.sim.loop import Simulation

    res = Simulation(_uturn(wall_x), record_frames=False).run()
    assert res.summary.completed, res.summary.mission_time
    off = Simulation(
        _uturn(wall_x),
        navigator_factory=lambda spec: ArcNavigator(ArcNavigatorParams(turn_commit_time=0)),
        record_frames=False,
    ).run()
    assert not off.summary.completed  # the case is a real trap without it


def test_one_car_seed_0_turns_round_between_the_wall_and_a_rock() -> None:
    # found by running the shipped one-car with other seeds: after G1 the car rocked between
    # the long wall and a rock for the rest of the 1800 s
    from grammps.cli.node_cmd import load_scenario
    from grammps.sim.loop import Simulation

    res = Simulation(load_scenario("one-car", seed=0, fast=True), record_frames=False).run()
    assert res.summary.completed
    assert len(res.summary.goals_reached) == 5
