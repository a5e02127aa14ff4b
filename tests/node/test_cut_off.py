"""A robot cut off from the leader (it sees no quorum) finishes its current visit, then stops
and waits; it does not lead. One node in this process, with nobody else on its network."""

from __future__ import annotations

import time
from pathlib import Path

from grammps.intercom.messages import Assignment, MissionState
from grammps.intercom.zenoh_transport import ZenohParams
from grammps.node.mission import quorum
from grammps.node.runtime import Node, NodeParams
from grammps.sim.robot import RobotState
from grammps.sim.scenario import SimScenario

SCENARIO = """\
name: three
world: {size: [30, 20]}
robots:
  - {name: R1, position: [3, 3], kind: omni, speed: 2.0}
  - {name: R2, position: [3, 10], kind: omni, speed: 2.0}
  - {name: R3, position: [3, 17], kind: omni, speed: 2.0}
goals:
  - {name: G1, position: [20, 3]}
  - {name: G2, position: [20, 10]}
  - {name: G3, position: [10, 17]}
  - {name: G4, position: [25, 17]}
mission: "(R1 | R2 | R3)(G1 & G2 & G3 & G4)"
"""


def test_quorum_of_the_robots_not_failed() -> None:
    order = ["R1", "R2", "R3", "R4", "R5"]
    assert quorum(order, {"R3", "R4", "R5"}, ())
    assert not quorum(order, {"R4", "R5"}, ())  # two of five: the others may go on
    assert quorum(order, {"R4", "R5"}, {"R1", "R2"})  # two of three left
    assert quorum(order, {"R5"}, {"R1", "R2", "R3"})  # one of two left: it goes on
    assert not quorum(order, set(), ())


def test_a_cut_off_robot_finishes_its_visit_then_stops_and_does_not_lead(tmp_path: Path) -> None:
    path = tmp_path / "three.yaml"
    path.write_text(SCENARIO)
    sc = SimScenario.load(path)
    node = Node(sc, NodeParams("R3", ZenohParams("cut-off-test"), repeat_period=0.1))
    node.setup()
    events: list[str] = []
    node.bus.subscribe("events", lambda m: events.append(m.event))  # type: ignore[attr-defined]
    try:
        # the leader's last word before the link went: R3 drives to G3, then on to G4
        start = time.time()
        state = MissionState(
            "R1",
            0.0,
            term=1,
            revision=3,
            leader="R1",
            start=start,
            scale=4.0,
            mission=sc.mission or "",
            plan={"R1": ["G1"], "R2": ["G2"], "R3": ["G3", "G4"]},
            assigned={"R1": "G1", "R2": "G2", "R3": "G3"},
            status="running",
        )
        # R1's token is seen while its state arrives (a node takes its first state from the
        # robot that leads by the tokens and the members' claims), then goes with the link
        node.transport.declare_alive("R1")
        for _ in range(200):
            node.tick()
            if "R1" in node.transport.alive():
                break
        node.transport.publish("state", state)
        for _ in range(200):
            node.tick()  # the robot starts with the first mission state
            if node.sim_time > 0:
                break
        assert node.state is not None
        node.transport.publish(
            "assign", Assignment("R1", 0.0, robot="R3", goal="G3", route=["G3", "G4"])
        )
        for _ in range(200):
            node.tick()
            if node.robot.goal == "G3":
                break
        node.transport.retract_alive("R1")
        deadline = time.monotonic() + 30
        arrived_at: float | None = None
        while time.monotonic() < deadline:
            node.tick()
            if node.robot.arrived == "G3" and arrived_at is None:
                arrived_at = time.monotonic()
            if arrived_at is not None and time.monotonic() - arrived_at > 1.5:
                break
        assert node.cut_off
        assert node.leader is None  # alone, it does not take the lead
        assert node.robot.arrived == "G3"  # the visit under way was finished
        assert node.robot.state is RobotState.AT_GOAL
        assert abs(node.robot.vehicle.speed) < 0.05  # and it stopped there, not on to G4
        assert node.pending_arrivals  # the arrival waits for a leader to acknowledge it
        assert "cut_off" in events
    finally:
        node.shutdown()
