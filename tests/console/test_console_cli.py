"""``grammps run --serve``: the URL on stderr, the API while it runs, the usual results and
exit status at the end; bad addresses and option mixes are exit 2 with one clear line."""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

GRAMMPS = [sys.executable, "-m", "grammps"]


def test_serve_runs_live_and_writes_the_usual_results(tmp_path: Path) -> None:
    out = tmp_path / "out"
    cmd = [*GRAMMPS, "run", "five-omni", "--fast", "--no-gif", "--json", "--out", str(out)]
    p = subprocess.Popen(
        [*cmd, "--serve", "127.0.0.1:0", "--time-scale", "30"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stderr is not None
    url, seen = None, ""
    end = time.monotonic() + 60
    while url is None and time.monotonic() < end:
        line = p.stderr.readline()
        seen += line
        m = re.search(r"the console is at (http://127\.0\.0\.1:\d+/)", line)
        url = m.group(1) if m else None
    assert url, seen
    with urllib.request.urlopen(url + "api/state", timeout=10) as r:
        st = json.loads(r.read())
    assert st["scenario"] == "five-omni" and st["time_scale"] == 30.0
    stdout, stderr = p.communicate(timeout=90)
    assert p.returncode == 0, stderr
    summary = json.loads(stdout)
    assert summary["completed"] and len(summary["goals_reached"]) == 18
    assert {f.name for f in out.iterdir()} >= {"summary.json", "events.jsonl", "final.png"}
    assert "Traceback" not in stderr


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*GRAMMPS, "run", "five-omni", "--no-files", *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--serve", "nonsense"], "--serve 'nonsense': the port must be a number"),
        (["--serve", "127.0.0.1:99999"], "0..65535"),
        (["--serve", "no.such.host.invalid:0"], "cannot listen there"),
        (["--serve", "a" * 300 + ":0"], "not a host name or address"),
        (["--serve", "a." * 100 + "a:0"], "cannot listen there"),
        (["--serve", "ä:0"], "cannot listen there"),
        (["--serve", "0", "--time-scale", "0"], "--time-scale 0: must be a positive number"),
        (["--serve", "0", "--time-scale", "nan"], "must be a positive number"),
        (["--serve", "0", "--distributed"], "does not go with --distributed"),
        (["--time-scale", "3"], "--time-scale with --distributed or --serve"),
    ],
)
def test_bad_serve_options_are_exit_2(args: list[str], needle: str) -> None:
    p = _run(*args)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and len(p.stderr) < 300


def test_a_port_in_use_is_exit_2() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        p = _run("--serve", f"127.0.0.1:{port}")
    assert p.returncode == 2
    assert f"--serve 127.0.0.1:{port}: cannot listen there: the port is in use" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
