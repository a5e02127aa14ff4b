"""Fixed-priority stop-and-wait between robots.

A robot stops when a *moving* robot of higher priority (a smaller number) comes within
``stop_distance``; while stopped it ignores its own perception (so the other robot is not mapped
as an obstacle); it goes on when no moving higher-priority robot is within ``resume_distance``
(a little more than ``stop_distance``, so that it does not flicker), and then clears the cells
under itself, which the other robot may have mapped while passing. Robots that stand still
(idle, waiting at a goal, failed) do not make others stop: they are obstacles to drive around.
A robot moving out of the others' way (``yielding``) stops for them only when they are about
to meet (bodies within ``yield_gap``): stopping any earlier would keep it in their way. A robot
stopped for ``patience`` seconds goes on for as long, whoever is near (the other robot is most
likely stuck, maybe because this one is in its way; both navigators drive around the other's
body).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum

from grammps.intercom.messages import Pose

__all__ = ["StopAndWait", "StopDecision", "StopState"]


class StopState(StrEnum):
    """Whether the robot may drive."""

    GO = "go"
    STOPPED = "stopped"


@dataclass(frozen=True)
class StopDecision:
    """The outcome of one :meth:`StopAndWait.update`.

    ``state``: go or stopped; ``because``: the robot it stops for; ``changed``: the state
    changed in this update (``state`` GO and ``changed``: the robot resumes and must clear the
    cells under itself).
    """

    state: StopState
    because: str | None = None
    changed: bool = False


class StopAndWait:
    """The stop-and-wait rule for one robot.

    Parameters
    ----------
    robot
        This robot's name.
    priority
        This robot's priority (smaller = higher).
    stop_distance
        Centre distance at which it stops for a moving higher-priority robot.
    resume_distance
        Centre distance beyond which it may go on (default ``1.2 * stop_distance``).
    yield_gap
        While yielding: the gap between the bodies' circles at which it stops.
    patience
        Seconds it stays stopped before it goes on (for as long) regardless.

    Examples
    --------
    >>> sw = StopAndWait("R2", 1, stop_distance=10.0)
    >>> me = Pose("R2", 0.0, x=0.0, y=0.0, moving=True, priority=1)
    >>> other = Pose("R1", 0.0, x=8.0, y=0.0, moving=True, priority=0)
    >>> sw.update(me, {"R1": other}).state
    <StopState.STOPPED: 'stopped'>
    """

    def __init__(
        self,
        robot: str,
        priority: int,
        stop_distance: float,
        resume_distance: float | None = None,
        yield_gap: float = 1.5,
        patience: float = 8.0,
    ) -> None:
        if not (stop_distance > 0 and math.isfinite(stop_distance)):
            raise ValueError("stop_distance must be a positive distance")
        self.robot = robot
        self.priority = priority
        self.stop_distance = stop_distance
        self.resume_distance = 1.2 * stop_distance if resume_distance is None else resume_distance
        if self.resume_distance < stop_distance:
            raise ValueError("resume_distance must be >= stop_distance")
        if not (yield_gap >= 0 and math.isfinite(yield_gap)):
            raise ValueError("yield_gap must be a distance >= 0")
        if not (patience > 0 and math.isfinite(patience)):
            raise ValueError("patience must be a positive number of seconds")
        self.yield_gap = yield_gap
        self.patience = patience
        self._since = 0.0  # when it stopped
        self._bold_until = -math.inf  # it goes on regardless until then
        self.state = StopState.GO
        self.because: str | None = None

    def _nearest_threat(
        self, me: Pose, others: Mapping[str, Pose], resume: bool, yielding: bool
    ) -> str | None:
        best, who = math.inf, None
        for name, p in others.items():
            if name == self.robot or not p.moving or p.priority >= self.priority:
                continue
            d = math.hypot(p.x - me.x, p.y - me.y)
            if yielding:
                reach = me.radius + p.radius + self.yield_gap
                reach *= self.resume_distance / self.stop_distance if resume else 1.0
            else:
                reach = self.resume_distance if resume else self.stop_distance
            if d < reach and d < best:
                best, who = d, name
        return who

    def update(
        self, me: Pose, others: Mapping[str, Pose], *, yielding: bool = False
    ) -> StopDecision:
        """Decide from the latest shared positions (``yielding``: this robot is moving out of
        the others' way, and stops only for a robot about to meet it)."""
        if me.time < self._bold_until:
            who = None
        elif self.state is StopState.GO:
            who = self._nearest_threat(me, others, False, yielding)
            if who is None:
                return StopDecision(StopState.GO)
            self.state, self.because, self._since = StopState.STOPPED, who, me.time
            return StopDecision(StopState.STOPPED, who, changed=True)
        else:
            who = self._nearest_threat(me, others, True, yielding)
            if who is not None and me.time - self._since >= self.patience:
                self._bold_until = me.time + self.patience
                who = None
        if who is None and self.state is StopState.GO:
            return StopDecision(StopState.GO)
        if who is not None:
            self.because = who
            return StopDecision(StopState.STOPPED, who)
        self.state, self.because = StopState.GO, None
        return StopDecision(StopState.GO, None, changed=True)
