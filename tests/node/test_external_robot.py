"""The external robot client of examples/ (Zenoh and msgpack only) completes a mission with a
grammps node."""

from __future__ import annotations

import ast
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from grammps.intercom.zenoh_transport import ZenohParams
from grammps.node.launch import Recorder, Team, TeamParams
from grammps.security.acl import OBSERVER, prepare_team, secure_transport
from grammps.sim.scenario import SimScenario

CLIENT = Path(__file__).parents[2] / "examples" / "robot_client.py"

SCENARIO = """\
name: external
world: {size: [30, 20]}
robots:
  - {name: R1, position: [3, 3], kind: omni, speed: 1.5}
  - {name: R2, position: [3, 17], kind: omni, speed: 1.5}
goals:
  - {name: G1, position: [12, 4]}
  - {name: G2, position: [25, 4]}
  - {name: G3, position: [12, 16]}
  - {name: G4, position: [25, 16]}
mission: "R1(G1 & G2) & R2(G3 & G4)"
"""


def test_the_client_imports_only_zenoh_and_msgpack() -> None:
    tree = ast.parse(CLIENT.read_text())
    names = {
        a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names
    }
    names |= {
        n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module
    }
    assert "grammps" not in names
    assert {"zenoh", "msgpack"} <= names


def _mission_with_client(
    tmp_path: Path, secure: Path | None = None
) -> tuple[dict[str, Any], Recorder]:
    """The scenario's mission with node R1 and the client as R2 (``--secure`` when a fleet
    directory is given); its summary as the recorder heard it, and the (closed) recorder.
    Asserts that the client, R1 and the mission all ended well."""
    path = tmp_path / "external.yaml"
    path.write_text(SCENARIO)
    sc = SimScenario.load(path)
    params = TeamParams(
        str(path), time_scale=4.0, skip=frozenset({"R2"}),
        secure=None if secure is None else str(secure),
    )  # fmt: skip
    team = Team(["R1", "R2"], params)
    goals = [f"--goal={g.name}={g.position[0]},{g.position[1]}" for g in sc.goals]
    client_cmd = [
        sys.executable,
        str(CLIENT),
        *("--mission", team.mission, "--robot", "R2", "--start", "3,17", "--speed", "1.5"),
        *("--listen", team.endpoints["R2"], "--connect", team.endpoints["R1"]),
        *(("--secure", str(secure)) if secure is not None else ()),
        *goals,
    ]
    sec: dict[str, Any] = {}
    if secure is not None:
        sec = secure_transport(secure, OBSERVER, "observer", team.mission, ["R1", "R2"])
    rec = Recorder(sc, ZenohParams(team.mission, connect=tuple(team.endpoints.values()), **sec))
    client = None
    try:
        rec.setup()
        team.start()
        client = subprocess.Popen(client_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (team.running() or client.poll() is None):
            rec.tick(0.05)
        for _ in range(5):
            rec.tick(0.02)
        result = rec.result()
    finally:
        team.stop()
        rec.shutdown()
        if client is not None and client.poll() is None:
            client.kill()
    out = client.stdout.read().decode() if client.stdout else ""
    s = result.summary.to_dict()
    assert client.returncode == 0, out
    assert team.exit_codes() == {"R1": 0}, team.log("R1")[-2000:]
    assert s["completed"] is True
    by = {g["goal"]: g["robot"] for g in s["goals_reached"]}
    assert by == {"G1": "R1", "G2": "R1", "G3": "R2", "G4": "R2"}
    return s, rec


def test_the_external_robot_completes_a_mission(tmp_path: Path) -> None:
    _mission_with_client(tmp_path)


def test_an_external_robot_joins_a_secure_fleet(tmp_path: Path) -> None:
    """The same mission with ``--secure``: the client links with its own robot certificate,
    signs what it puts and checks the leader's signatures; the node drops nothing as
    ``auth:*`` (every sample it took from the client was the client's own, signed)."""
    fleet = tmp_path / "fleet"
    prepare_team(fleet, ["R1", "R2"], OBSERVER)
    s, rec = _mission_with_client(tmp_path, fleet)
    node = s["distributed"]["nodes"]["R1"]
    assert not any(k.startswith("auth:") for k in node["dropped"]), node["dropped"]
    assert rec.transport.stats()["received"].get("pose", {}).get("messages", 0) > 0
