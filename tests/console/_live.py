"""Helpers of the console tests: a live console over a fast in-process run, on 127.0.0.1 with
a free port, and the command line's message for a mission text."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from typing import Any

from grammps.console import ConsoleServer, InProcessSource
from grammps.sim.loop import Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario, shipped_scenarios


def fast_scenario(name: str = "five-omni") -> SimScenario:
    """A shipped scenario with ``grammps run --fast``'s settings."""
    sc = SimScenario.load(shipped_scenarios()[name])
    longest = min(r.max_step / r.speed for r in sc.robots)
    return sc.with_sim(
        dt=max(sc.sim.dt, min(0.25, longest)),
        plan_time_limit=min(sc.sim.plan_time_limit, 0.1),
    )


@dataclass
class Live:
    """A run being served: its source, server, address and (once over) its result."""

    source: InProcessSource
    server: ConsoleServer
    thread: threading.Thread
    result: list[RunResult]

    @property
    def url(self) -> str:
        return self.server.url

    def get(self, path: str) -> Any:
        with urllib.request.urlopen(self.url + path.lstrip("/"), timeout=10) as r:
            return json.loads(r.read())

    def post(self, path: str, body: object = None, raw: bytes | None = None) -> tuple[int, Any]:
        data = raw if raw is not None else json.dumps(body or {}).encode()
        req = urllib.request.Request(
            self.url + path.lstrip("/"),
            data=data,
            method="POST",
            headers={"Content-Type": "application/json"},
        )
        try:
            with urllib.request.urlopen(req, timeout=15) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as exc:
            return exc.code, json.loads(exc.read())

    def wait_for(self, check: Any, timeout: float = 20.0) -> dict[str, Any]:
        """Poll the state until ``check(state)`` holds."""
        end = time.monotonic() + timeout
        while True:
            st = self.get("/api/state")
            if st.get("robots") and check(st):
                return st
            if time.monotonic() > end:
                raise AssertionError(f"timed out; last state at t = {st.get('time')}")
            time.sleep(0.05)


def start_live(scale: float, name: str = "five-omni", paused: bool = False) -> Live:
    sim = Simulation(fast_scenario(name), record_frames=False)
    source = InProcessSource(sim, time_scale=scale, paused=paused)
    server = ConsoleServer(source, "127.0.0.1", 0)
    server.start()
    result: list[RunResult] = []
    thread = threading.Thread(target=lambda: result.append(source.run()), daemon=True)
    thread.start()
    live = Live(source, server, thread, result)
    live.wait_for(lambda s: True)
    return live


def stop_live(live: Live) -> None:
    live.source.stop()
    live.thread.join(timeout=20)
    live.server.stop()


FIVE = shipped_scenarios()["five-omni"]


def cli_message(text: str) -> str:
    """What ``grammps compile --scenario five-omni TEXT`` says about ``text`` (without its
    ``grammps compile:`` prefix)."""
    p = subprocess.run(
        [sys.executable, "-m", "grammps", "compile", "--scenario", str(FIVE), text],
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 2, p.stderr
    return p.stderr.removeprefix("grammps compile: ").rstrip("\n")
