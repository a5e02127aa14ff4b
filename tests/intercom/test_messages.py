"""Messages are plain JSON data and come back equal."""

from __future__ import annotations

import json
import math

import pytest

from grammps.intercom.messages import (
    ArcSet,
    Assignment,
    ClearFootprint,
    GoalArrival,
    MapUpdate,
    Message,
    Pose,
    RobotStatus,
    Votes,
    message_from_dict,
)

EXAMPLES: list[Message] = [
    MapUpdate("R1", 1.5, cells=[[1, 2], [3, 4]], obstacle=[True, False]),
    ClearFootprint("R2", 2.0, polygon=[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
    Pose("R1", 0.2, x=1.0, y=2.0, heading=0.5, speed=1.0, moving=True, priority=1, radius=2.2),
    ArcSet("R1", 0.0, arcs=[[0.0, 0.2, 8.0], [3.141592653589793, -0.2, 4.0]]),
    Votes("base", 3.0, robot="R1", goal="G1", pose=[1.0, 2.0, 0.0], votes=[1.0, None, -0.25]),
    Assignment("base", 4.0, robot="R1", goal="G2", route=["G2", "G3"]),
    Assignment("base", 4.0, robot="R2", goal=None, route=[]),
    GoalArrival("R1", 5.0, robot="R1", goal="G1"),
    RobotStatus("R1", 6.0, robot="R1", state="failed"),
]


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip_through_json(msg: Message) -> None:
    text = json.dumps(msg.to_dict(), allow_nan=False)
    back = message_from_dict(json.loads(text))
    assert back == msg
    assert json.loads(text)["type"] == msg.type_name


def test_non_finite_numbers_become_null() -> None:
    d = Pose("R1", 0.0, x=math.inf).to_dict()
    assert d["x"] is None
    json.dumps(d, allow_nan=False)


def test_malformed() -> None:
    with pytest.raises(ValueError, match="unknown message type"):
        message_from_dict({"type": "nope"})
    with pytest.raises(ValueError, match="malformed"):
        message_from_dict({"type": "pose", "x": 1.0})
