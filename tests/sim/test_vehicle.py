"""Vehicle kinematics and arc sets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grammps.sim.vehicle import Command, VehicleParams, make_arcs, make_vehicle

CAR = VehicleParams("car", 2.0, 4.0, 2.0, turn_radius=5.0, accel=1.0)
OMNI = VehicleParams("omni", 0.8, 0.8, 1.5, accel=1.5)


def test_car_drives_circles_no_tighter_than_its_radius() -> None:
    v = make_vehicle(CAR, 0.0, 0.0, 0.0)
    v.speed = 2.0
    for _ in range(200):
        v.step(Command(2.0, 10.0), 0.05)  # asks for far too sharp a turn
    # on a circle of radius 5 centred at (0, 5)
    assert math.hypot(v.x, v.y - 5.0) == pytest.approx(5.0, abs=1e-9)
    assert v.odometer == pytest.approx(20.0)


def test_speed_ramps_and_cars_back_up() -> None:
    v = make_vehicle(CAR, 0.0, 0.0, 0.0)
    v.step(Command(2.0), 1.0)
    assert v.speed == pytest.approx(1.0) and v.x == pytest.approx(0.5)
    for _ in range(4):
        v.step(Command(-1.0), 1.0)
    assert v.speed == pytest.approx(-1.0) and v.x < 0.5


def test_omni_drives_any_way_without_turning() -> None:
    v = make_vehicle(OMNI, 0.0, 0.0, 0.3)
    v.speed = 1.5
    v.step(Command(1.5, 0.0, math.pi / 2), 1.0)
    assert v.heading == pytest.approx(0.3)
    assert v.course == pytest.approx(0.3 + math.pi / 2)
    assert v.speed == pytest.approx(1.5)  # it lost the speed at the sharp turn and regained it
    assert v.display_pose[2] == pytest.approx(v.course)


def test_arc_sets() -> None:
    arcs = make_arcs(CAR, 8.0)
    fwd = [a for a in arcs if not a.reverse]
    assert len(fwd) == 15 and len(arcs) == 18
    assert max(abs(a.curvature) for a in arcs) == pytest.approx(0.2)
    for a in arcs:
        assert a.length == pytest.approx(8.0 if not a.reverse else 4.0)
        # samples lie on the arc: distance from the start never exceeds the arc length
        assert (np.hypot(a.samples[:, 1], a.samples[:, 2]) <= a.samples[:, 0] + 1e-9).all()
    omni = make_arcs(OMNI, 4.0)
    assert len(omni) == 30 and all(a.curvature == 0 for a in omni)


def test_bad_params() -> None:
    with pytest.raises(ValueError):
        VehicleParams("car", 2.0, 4.0, 2.0)
    with pytest.raises(ValueError):
        VehicleParams("boat", 2.0, 4.0, 2.0, 1.0)


@pytest.mark.parametrize("params", [CAR, OMNI, VehicleParams("omni", 1, 1, 1.0, accel=10.0)])
@pytest.mark.parametrize("v0, target", [(0.0, 1.0), (0.9, 1.0), (1.0, 0.2), (0.0, 0.05)])
def test_a_step_ramps_the_speed_linearly(params: VehicleParams, v0: float, target: float) -> None:
    """The model the module states: the speed changes by at most ``accel * dt`` and moves
    linearly over the step, so the distance is the mean speed times ``dt``."""
    v = make_vehicle(params, 0.0, 0.0, 0.0)
    v.speed = v0
    v.step(Command(target), 0.5)
    assert abs(v.speed - v0) <= params.accel * 0.5 + 1e-12
    want = min(target, params.max_speed)
    step = params.accel * 0.5
    assert v.speed == pytest.approx(min(want, v0 + step) if want > v0 else max(want, v0 - step))
    assert v.odometer == pytest.approx(0.5 * (v0 + v.speed) * 0.5)
