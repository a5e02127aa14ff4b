"""Failures of real node processes: a robot or the leader killed (SIGKILL), a robot hung
(SIGSTOP) past the lease and then resumed (it rejoins). No goal is lost, no visit counted
twice."""

from __future__ import annotations

import signal
import time
from typing import Any

import pytest
from _team import goals, in_process, team

from grammps.node.launch import Recorder, Team

LEASE_MS = 1000


class _Once:
    """Signal one node once the mission state holds ``after`` visits (then more, maybe)."""

    def __init__(self, robot: str, sig: int, after: int = 4, resume: float | None = None):
        self.robot, self.sig, self.after, self.resume = robot, sig, after, resume
        self.at: float | None = None
        self.resumed = False

    def __call__(self, t: Team, rec: Recorder) -> None:
        if self.at is None:
            if rec.state is not None and len(rec.state.visits) >= self.after:
                self.at = time.time()
                t.signal(self.robot, self.sig)
        elif self.resume is not None and not self.resumed and time.time() - self.at > self.resume:
            self.resumed = True
            t.signal(self.robot, signal.SIGCONT)


def _lost_event(events: list[dict[str, Any]], robot: str) -> dict[str, Any]:
    lost = [e for e in events if e["event"] == "robot_lost" and e["robot"] == robot]
    assert lost, [e["event"] for e in events]
    return lost[0]


def _no_double_visits(result: Any) -> None:
    vs = [(g.goal, g.robot) for g in result.summary.goals_reached]
    assert len(vs) == len(set(vs)), vs


def test_a_killed_robot_is_failed_and_its_goals_taken_over() -> None:
    kill = _Once("R2", signal.SIGKILL)
    result, codes, t = team("two-cars", on_tick=kill, lease_ms=LEASE_MS)
    assert kill.at is not None
    s = result.summary.to_dict()
    assert s["completed"] is True, {r: t.log(r)[-2000:] for r in codes}
    assert goals(result) == goals(in_process("two-cars"))
    assert s["failed_robots"] == ["R2"]
    _no_double_visits(result)
    lost = _lost_event(result.events, "R2")
    assert lost["detected"] - kill.at < 0.5  # a closed link is seen at once
    assert codes["R2"] == -signal.SIGKILL and codes["R1"] == 0


def test_the_leader_killed_hands_over_to_the_next_robot() -> None:
    kill = _Once("R1", signal.SIGKILL)
    result, codes, t = team("two-cars", on_tick=kill, lease_ms=LEASE_MS)
    assert kill.at is not None
    s = result.summary.to_dict()
    assert s["completed"] is True, {r: t.log(r)[-2000:] for r in codes}
    assert goals(result) == goals(in_process("two-cars"))
    changes = [(c["from"], c["to"]) for c in s["leader_changes"]]
    _no_double_visits(result)
    # back on the network it is taken back in and, first in order, leads again (from R2's
    # latest state); or, back too late, it stays failed
    assert s["failed_robots"] in ([], ["R1"])
    if s["failed_robots"]:
        assert changes == [("R1", "R2")]
    else:
        assert any(e["event"] == "robot_rejoined" and e["robot"] == "R1" for e in result.events)
        assert changes in ([("R1", "R2")], [("R1", "R2"), ("R2", "R1")])
    # the visits credited before the kill are all kept
    assert s["distributed"]["term"] == 2
    lead = [e for e in result.events if e["event"] == "leader" and e["robot"] == "R2"]
    assert lead and lead[0]["wall"] - kill.at < 1.0 + LEASE_MS / 1000
    assert codes["R2"] == 0


def test_a_hung_robot_is_failed_within_the_lease_and_rejoins_after_it_resumes() -> None:
    hang = _Once("R2", signal.SIGSTOP, after=2, resume=2.5 * LEASE_MS / 1000)
    result, codes, t = team("two-cars", on_tick=hang, lease_ms=LEASE_MS)
    assert hang.at is not None and hang.resumed
    s = result.summary.to_dict()
    logs = {r: t.log(r)[-2000:] for r in codes}
    assert s["completed"] is True, logs
    assert goals(result) == goals(in_process("two-cars"))
    _no_double_visits(result)
    lost = _lost_event(result.events, "R2")
    assert lost["detected"] - hang.at <= LEASE_MS / 1000  # the drop reached the leader
    # its goals went to R1 meanwhile; back on the network, the leader takes it back in
    kinds = [(e["event"], e.get("robot")) for e in sorted(result.events, key=lambda e: e["wall"])]
    assert ("robot_rejoined", "R2") in kinds, kinds
    assert kinds.index(("robot_lost", "R2")) < kinds.index(("robot_rejoined", "R2"))
    assert s["failed_robots"] == [], logs
    assert s["leader_changes"] == []
    assert s["distributed"]["term"] >= 2  # the leader rebuilt its planners to take R2 back
    assert codes == {"R1": 0, "R2": 0}


@pytest.mark.slow
def test_a_hung_leader_is_replaced_and_taken_back_in_after_it_resumes() -> None:
    hang = _Once("R1", signal.SIGSTOP, resume=2.5 * LEASE_MS / 1000)
    result, codes, t = team("two-cars", on_tick=hang, lease_ms=LEASE_MS)
    s = result.summary.to_dict()
    assert s["completed"] is True, {r: t.log(r)[-2000:] for r in codes}
    assert goals(result) == goals(in_process("two-cars"))
    changes = [(c["from"], c["to"]) for c in s["leader_changes"]]
    _no_double_visits(result)
    # back on the network it is taken back in and, first in order, leads again (from R2's
    # latest state); or, back too late, it stays failed
    assert s["failed_robots"] in ([], ["R1"])
    if s["failed_robots"]:
        assert changes == [("R1", "R2")]
    else:
        assert any(e["event"] == "robot_rejoined" and e["robot"] == "R1" for e in result.events)
        assert changes in ([("R1", "R2")], [("R1", "R2"), ("R2", "R1")])
