"""The Vehicle contract, run against every shipped vehicle (car and omni)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from grammps.sim.vehicle import (
    STOP,
    VEHICLE_KINDS,
    Car,
    Command,
    Omni,
    Vehicle,
    VehicleParams,
    make_vehicle,
)

#: every shipped vehicle, with parameters of its kind
VEHICLES = {
    "car": (Car, VehicleParams("car", 2.0, 4.0, 2.0, turn_radius=5.0, accel=1.0)),
    "omni": (Omni, VehicleParams("omni", 0.8, 0.8, 1.5, accel=1.5)),
}


@pytest.fixture(params=sorted(VEHICLES))
def kind(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def make(kind: str, x: float = 1.0, y: float = 2.0, heading: float = 0.4) -> Vehicle:
    cls, params = VEHICLES[kind]
    v: Vehicle = cls(params, x, y, heading)
    return v


def test_every_shipped_vehicle_is_checked() -> None:
    assert set(VEHICLE_KINDS) == set(VEHICLES)
    for kind, (cls, params) in VEHICLES.items():
        assert VEHICLE_KINDS[kind] is cls
        assert type(make_vehicle(params, 0.0, 0.0, 0.0)) is cls


def test_is_a_vehicle(kind: str) -> None:
    v = make(kind)
    assert isinstance(v, Vehicle)
    assert v.pose == (1.0, 2.0, 0.4)
    assert v.display_pose[:2] == (1.0, 2.0)
    assert v.speed == 0.0 and v.odometer == 0.0


@pytest.mark.parametrize("seed", range(5))
def test_random_commands_keep_the_limits(kind: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = make(kind)
    p = v.params
    for _ in range(300):
        dt = float(rng.choice([0.05, 0.2, 0.5]))
        cmd = Command(
            float(rng.uniform(-2.5, 2.5) * p.max_speed),
            float(rng.uniform(-1.0, 1.0)),
            float(rng.uniform(-math.pi, math.pi)),
        )
        x0, y0, s0, odo0 = v.x, v.y, v.speed, v.odometer
        v.step(cmd, dt)
        assert abs(v.speed) <= p.max_speed + 1e-12
        assert abs(v.speed) <= abs(s0) + p.accel * dt + 1e-9  # it may lose speed faster
        driven = v.odometer - odo0
        assert driven >= 0.0
        assert math.hypot(v.x - x0, v.y - y0) <= driven + 1e-9
        assert driven <= max(abs(s0), abs(v.speed)) * dt + 1e-9


def test_stop_from_rest_stays_and_halt_stops_at_once(kind: str) -> None:
    v = make(kind)
    v.step(STOP, 0.5)
    assert v.pose == (1.0, 2.0, 0.4) and v.odometer == 0.0
    for _ in range(20):
        v.step(Command(v.params.max_speed), 0.2)
    assert abs(v.speed) > 0
    pose = v.pose
    v.halt()
    assert v.speed == 0.0 and v.pose == pose


def test_footprint_is_the_body_rectangle(kind: str) -> None:
    v = make(kind, 3.0, -1.0, 1.1)
    pts = np.array(v.footprint())
    assert pts.shape == (4, 2)
    assert np.allclose(pts.mean(axis=0), (3.0, -1.0))
    sides = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
    assert sorted(sides.round(9)) == sorted(
        np.round([v.params.length, v.params.width, v.params.length, v.params.width], 9)
    )
    along = pts[1] - pts[0]  # the first side runs along the heading
    assert math.atan2(along[1], along[0]) == pytest.approx(v.heading)
    # counter-clockwise: positive area
    x, y = pts[:, 0], pts[:, 1]
    assert 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0


def test_speed_changes_at_most_by_accel_along_one_course(kind: str) -> None:
    v = make(kind)
    p = v.params
    speeds = [v.speed]
    for target in (p.max_speed, p.max_speed, 0.0, 0.3 * p.max_speed, p.max_speed):
        for _ in range(8):
            v.step(Command(target), 0.2)
            speeds.append(v.speed)
    assert max(abs(b - a) for a, b in itertools.pairwise(speeds)) <= p.accel * 0.2 + 1e-9


def test_kind_specific_motion() -> None:
    car = make("car", 0.0, 0.0, 0.0)
    car.step(Command(2.0, 10.0), 0.2)  # asks for far too sharp a turn: clipped to 1/R
    for _ in range(100):
        car.step(Command(2.0, 10.0), 0.2)
    assert math.hypot(car.x, car.y - 5.0) == pytest.approx(5.0, abs=1e-9)
    omni = make("omni", 0.0, 0.0, 0.3)
    for _ in range(10):
        omni.step(Command(1.5, 0.0, math.pi / 2), 0.2)
    assert omni.heading == pytest.approx(0.3) and omni.course == pytest.approx(0.3 + math.pi / 2)
    omni.step(Command(-1.0), 0.2)  # never backward
    assert omni.speed >= 0.0
