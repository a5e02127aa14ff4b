"""`grammps node` and `grammps run --distributed` refuse bad input: exit 2, a message, no
traceback."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest

from grammps.cli import main
from grammps.node.launch import links


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_unknown_robot(capsys: pytest.CaptureFixture[str]) -> None:
    err = _refused(["node", "two-cars", "--robot", "R9"], capsys)
    assert "R9" in err and "R1" in err


def test_bad_scenario(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: [1, 2\n")
    err = _refused(["node", str(bad), "--robot", "R1"], capsys)
    assert "bad.yaml" in err


@pytest.mark.parametrize("ep", ["localhost:7447", "tcp/", "tcp/127.0.0.1:7447 x", ""])
def test_bad_endpoint(ep: str, capsys: pytest.CaptureFixture[str]) -> None:
    err = _refused(["node", "two-cars", "--robot", "R1", "--listen", ep], capsys)
    assert "endpoint" in err


def test_bad_mission_id(capsys: pytest.CaptureFixture[str]) -> None:
    err = _refused(["node", "two-cars", "--robot", "R1", "--mission", "a/*"], capsys)
    assert "mission" in err


def test_endpoint_in_use(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        err = _refused(
            ["node", "one-car", "--robot", "R1", "--listen", f"tcp/127.0.0.1:{port}"], capsys
        )
    assert "cannot open" in err


def test_bad_config(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    cfg = tmp_path / "node.yaml"
    cfg.write_text("listen: tcp/127.0.0.1:0\nbogus: 1\n")
    err = _refused(["node", "one-car", "--robot", "R1", "--config", str(cfg)], capsys)
    assert "bogus" in err


def test_a_bad_low_latency_setting(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    cfg = tmp_path / "node.yaml"
    cfg.write_text("low_latency: sometimes\n")
    err = _refused(["node", "one-car", "--robot", "R1", "--config", str(cfg)], capsys)
    assert "low_latency" in err


def test_time_scale_out_of_range(capsys: pytest.CaptureFixture[str]) -> None:
    _refused(["node", "one-car", "--robot", "R1", "--time-scale", "0"], capsys)
    _refused(["run", "one-car", "--distributed", "--time-scale", "-1", "--no-files"], capsys)


def test_topology_without_distributed(capsys: pytest.CaptureFixture[str]) -> None:
    err = _refused(["run", "one-car", "--topology", "ring", "--no-files"], capsys)
    assert "--distributed" in err


def test_node_bad_input_in_a_real_process() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "grammps", "node", "one-car", "--robot", "nobody"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "nobody" in proc.stderr and "Traceback" not in proc.stderr


def test_links() -> None:
    assert links(5, "full") == [[], [0], [0, 1], [0, 1, 2], [0, 1, 2, 3]]
    assert links(5, "ring") == [[1], [2], [3], [4], [0]]
    assert links(1, "ring") == [[]]
