"""Fixed-priority stop-and-wait."""

from __future__ import annotations

import pytest

from grammps.intercom.messages import Pose
from grammps.intercom.stop_wait import StopAndWait, StopState


def _pose(name: str, x: float, prio: int, moving: bool = True) -> Pose:
    return Pose(name, 0.0, x=x, y=0.0, moving=moving, priority=prio)


def test_lower_priority_stops_and_resumes_with_hysteresis() -> None:
    sw = StopAndWait("R2", 1, stop_distance=10.0, resume_distance=12.0)
    me = _pose("R2", 0.0, 1)
    assert sw.update(me, {"R1": _pose("R1", 15.0, 0)}).state is StopState.GO
    d = sw.update(me, {"R1": _pose("R1", 9.0, 0)})
    assert d.state is StopState.STOPPED and d.changed and d.because == "R1"
    d = sw.update(me, {"R1": _pose("R1", 11.0, 0)})
    assert d.state is StopState.STOPPED and not d.changed
    d = sw.update(me, {"R1": _pose("R1", 13.0, 0)})
    assert d.state is StopState.GO and d.changed


def test_higher_priority_never_stops_for_lower() -> None:
    sw = StopAndWait("R1", 0, stop_distance=10.0)
    assert sw.update(_pose("R1", 0.0, 0), {"R2": _pose("R2", 1.0, 1)}).state is StopState.GO


def test_robots_standing_still_are_obstacles_not_reasons_to_stop() -> None:
    sw = StopAndWait("R2", 1, stop_distance=10.0)
    d = sw.update(_pose("R2", 0.0, 1), {"R1": _pose("R1", 3.0, 0, moving=False)})
    assert d.state is StopState.GO


def test_bad_distances() -> None:
    with pytest.raises(ValueError):
        StopAndWait("R1", 0, stop_distance=0.0)
    with pytest.raises(ValueError):
        StopAndWait("R1", 0, stop_distance=5.0, resume_distance=4.0)
