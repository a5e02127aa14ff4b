"""A node's robot hears the first assignment: it listens from the moment the node joins, not
from the first cycle after the first mission state (which carries that assignment). One node
in this process, leading itself, with nobody else on its network."""

from __future__ import annotations

from pathlib import Path

from grammps.intercom.zenoh_transport import ZenohParams
from grammps.node.runtime import Node, NodeParams
from grammps.sim.scenario import SimScenario

SCENARIO = """\
name: alone
world: {size: [30, 20]}
robots:
  - {name: R1, position: [3, 3], kind: omni, speed: 2.0}
goals:
  - {name: G1, position: [20, 3]}
  - {name: G2, position: [20, 15]}
mission: "R1(G1 -> G2)"
"""


def test_the_robot_drives_to_its_first_goal_from_the_first_cycles(tmp_path: Path) -> None:
    path = tmp_path / "alone.yaml"
    path.write_text(SCENARIO)
    node = Node(
        SimScenario.load(path), NodeParams("R1", ZenohParams("startup-test"), time_scale=1.0)
    )
    node.setup()
    try:
        for _ in range(400):
            node.tick()
            if node.mission_time() is not None:
                break
        assert node.leader is not None, "a node alone leads"
        goals = []
        for _ in range(5):
            node.tick()
            goals.append(node.robot.goal)
        # before the fix the robot subscribed after the first assignment had gone by, and stood
        # still until the leader sent the next one (mission seconds later)
        assert goals[-1] == "G1", goals
    finally:
        node.shutdown()
