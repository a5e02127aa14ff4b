"""The operator's console under load: five-omni (5 robots, 18 goals) at 10 x real time, served,
with a headless Chromium on the page and an SSE client on the event stream.

Run: ``python benchmarks/bench_console.py [--scale X] [--no-browser] [--amend-at T ...]``

Two runs of the same paced simulation (``InProcessSource``, the in-process ``--serve`` loop):

* the peer: paced, not served, nobody watching; the amendments applied straight through
  ``InProcessSource.amend`` at the same mission times;
* served: ``ConsoleServer`` on 127.0.0.1 with the page open in Chromium (``/usr/bin/chromium``,
  when there; ``--no-browser`` leaves it out) and an SSE client in a subprocess reading
  ``/api/events``; the amendments POSTed to ``/api/amend``.

It prints, for the served run: the state updates per second the page received (the page's own
counter, ``window.grammps.updates()``) and the SSE client received (goal >= 10); the CPU seconds
of serving — the request threads (``time.thread_time`` in each) plus the snapshots the sim thread
takes (``InProcessSource.snapshot_cpu``) — over the run's process CPU (goal <= 10 %); the
process CPU served over the peer's (the overhead measured the other way); and the latency from
``POST /api/amend`` to its answer, which comes once the new plan's assignments are sent
(goal <= 0.5 s). Each amendment is the remaining mission with its last goal dropped.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

from grammps.console import ConsoleServer, InProcessSource
from grammps.sim.loop import Simulation
from grammps.sim.scenario import SimScenario, shipped_scenarios

CHROMIUM, DRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")

#: the SSE client (a subprocess: its CPU is not the server's): counts ``state`` events
_SSE_CLIENT = r"""
import sys, time, urllib.request
n, first = 0, None
with urllib.request.urlopen(sys.argv[1] + "api/events", timeout=30) as r:
    for raw in r:
        line = raw.decode()
        if line.startswith("event: state"):
            n += 1
            first = first or time.monotonic()
        elif line.startswith("event: end"):
            break
print(n, time.monotonic() - (first or time.monotonic()))
"""


def _drop_last_goal(text: str) -> str:
    """The mission with its last-named goal left out (``& G18`` or ``G18 &`` removed)."""
    names = re.findall(r"\bG\d+\b", text)
    if len(names) < 2:
        return text
    last = names[-1]
    out = re.sub(rf"\s*&\s*{last}\b", "", text, count=1)
    return out if out != text else re.sub(rf"\b{last}\s*&\s*", "", text, count=1)


def _amender(
    source: InProcessSource,
    at: list[float],
    post: str | None,
    latencies: list[float],
) -> None:
    """At each mission time of ``at``, amend (POST to ``post``, else straight in)."""
    for t in at:
        while not source.finished and source.snapshot().get("time", 0.0) < t:
            time.sleep(0.01)
        if source.finished:
            return
        text = _drop_last_goal(str(source.snapshot().get("mission") or ""))
        t0 = time.perf_counter()
        if post is None:
            source.amend(text, {})
        else:
            req = urllib.request.Request(
                post + "api/amend",
                data=json.dumps({"mission": text, "goals": []}).encode(),
                method="POST",
                headers={"Content-Type": "application/json"},
            )
            with urllib.request.urlopen(req, timeout=30) as r:
                body = json.loads(r.read())
            assert "routes" in body, body
        latencies.append(time.perf_counter() - t0)


def _browser(url: str, profile: str) -> Any:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for f in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1400,1000",
        f"--user-data-dir={profile}",
    ):
        opts.add_argument(f)
    drv = webdriver.Chrome(service=Service(str(DRIVER)), options=opts)
    drv.get(url)
    return drv


def one_run(scale: float, served: bool, browser: bool, amend_at: list[float]) -> dict[str, Any]:
    """One paced run of five-omni; what it measured."""
    sc = SimScenario.load(shipped_scenarios()["five-omni"])
    sim = Simulation(sc, record_frames=False)
    source = InProcessSource(sim, time_scale=scale)
    source.prepare()
    server = drv = sse = None
    url = None
    profile = tempfile.mkdtemp(prefix="grammps-bench-chromium-")
    if served:
        server = ConsoleServer(source, "127.0.0.1", 0)
        server.start()
        url = server.url
        sse = subprocess.Popen(
            [sys.executable, "-c", _SSE_CLIENT, url], stdout=subprocess.PIPE, text=True
        )
        if browser:
            drv = _browser(url, profile)
    latencies: list[float] = []
    amender = threading.Thread(
        target=_amender, args=(source, amend_at, url, latencies), daemon=True
    )
    amender.start()
    page: list[tuple[float, int]] = []
    if drv is not None:

        def sample() -> None:  # the page's own update counter, twice a second
            while not source.finished:
                try:
                    n = drv.execute_script("return window.grammps.updates();")
                except Exception:  # the browser went away: stop sampling
                    return
                page.append((time.monotonic(), int(n)))
                time.sleep(0.5)

        threading.Thread(target=sample, daemon=True).start()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    result = source.run()
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    amender.join(timeout=10)
    out: dict[str, Any] = {
        "completed": result.completed,
        "mission_time": result.summary["mission_time"],
        "wall": wall,
        "cpu": cpu,
        "snapshots": source.snapshots,
        "snapshot_cpu": source.snapshot_cpu,
        "latencies": latencies,
    }
    if sse is not None:
        text, _ = sse.communicate(timeout=30)
        n, seconds = text.split()
        out["sse_rate"] = int(n) / max(float(seconds), 1e-9)
    if len(page) >= 2:
        (t0, n0), (t1, n1) = page[1], page[-1]  # from the first sample after the page loaded
        out["page_rate"] = (n1 - n0) / max(t1 - t0, 1e-9)
    if drv is not None:
        drv.quit()
    shutil.rmtree(profile, ignore_errors=True)
    if server is not None:
        server.stop()
        out["server_cpu"] = server.cpu_seconds
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scale", type=float, default=10.0, help="time scale (default 10)")
    ap.add_argument("--no-browser", action="store_true", help="only the SSE client")
    ap.add_argument(
        "--amend-at",
        type=float,
        nargs="*",
        default=[15.0, 35.0, 55.0],
        help="mission times of the amendments (default 15 35 55)",
    )
    args = ap.parse_args()
    browser = not args.no_browser and CHROMIUM.exists() and DRIVER.exists()
    if not browser and not args.no_browser:
        print("no /usr/bin/chromium: the SSE client only", file=sys.stderr)
    # warm up: numba's cached kernels, the first plan
    Simulation(SimScenario.load(shipped_scenarios()["five-omni"]), record_frames=False).setup()
    peer = one_run(args.scale, served=False, browser=False, amend_at=args.amend_at)
    served = one_run(args.scale, served=True, browser=browser, amend_at=args.amend_at)
    serving = served["server_cpu"] + served["snapshot_cpu"]
    print(f"five-omni at {args.scale:g} x real time (5 robots, 18 goals), served on 127.0.0.1")
    print(f"{'':34s}{'peer (not served)':>20s}{'served':>12s}")
    for key, label in (
        ("completed", "completed"),
        ("mission_time", "mission time (s)"),
        ("wall", "wall (s)"),
        ("cpu", "process CPU (s)"),
    ):
        a, b = peer[key], served[key]
        fa = f"{a:.2f}" if isinstance(a, float) else str(a)
        fb = f"{b:.2f}" if isinstance(b, float) else str(b)
        print(f"{label:34s}{fa:>20s}{fb:>12s}")
    rate_page = served.get("page_rate")
    print(
        f"updates / s in the page (goal >= 10): "
        f"{'n/a (no browser)' if rate_page is None else f'{rate_page:.1f}'}"
    )
    print(f"updates / s on the SSE client (goal >= 10): {served['sse_rate']:.1f}")
    print(
        f"serving CPU: request threads {served['server_cpu']:.3f} s + snapshots "
        f"{served['snapshot_cpu']:.3f} s ({served['snapshots']} taken) = {serving:.3f} s; "
        f"/ process CPU {served['cpu']:.2f} s = {100 * serving / served['cpu']:.1f} % "
        "(goal <= 10 %)"
    )
    print(
        f"process CPU served / peer: {served['cpu'] / peer['cpu']:.3f} "
        f"({100 * (served['cpu'] - peer['cpu']) / peer['cpu']:+.1f} %)"
    )
    lat = served["latencies"]
    if lat:
        print(
            "POST /api/amend -> new assignments (goal <= 0.5 s): "
            + ", ".join(f"{x:.3f}" for x in lat)
            + f" s (max {max(lat):.3f}; the peer's straight amend: "
            + ", ".join(f"{x:.3f}" for x in peer["latencies"])
            + " s)"
        )


if __name__ == "__main__":
    main()
