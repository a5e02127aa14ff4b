"""The console's JSON API against a real server on 127.0.0.1 over a live in-process run."""

from __future__ import annotations

import base64
import http.client
import json
import time
from pathlib import Path

import numpy as np
import pytest
from _live import Live, cli_message, start_live, stop_live

from grammps.console import parse_address, read_goals
from grammps.errors import InputError


def test_state_and_map(live: Live) -> None:
    st = live.wait_for(lambda s: s["time"] > 1.0)
    assert set(st["robots"]) == {"R1", "R2", "R3", "R4", "R5"}
    r1 = st["robots"]["R1"]
    for key in ("pose", "heading", "state", "goal", "route", "path", "eta", "sensor_range"):
        assert key in r1
    assert len(st["goals"]) == 18
    assert {g["state"] for g in st["goals"].values()} <= {"pending", "reached"}
    assert st["plan"]["cost"] > 0
    assert st["mission"].startswith("(R1 | R2 | R3 | R4 | R5)(")
    working = [r for r in st["robots"].values() if r["goal"]]
    assert working and all(r["path"] for r in working)
    assert all(r["eta"] is None or r["eta"] >= st["time"] - 1 for r in working)
    st = live.wait_for(lambda s: s["map_version"] > 0)
    m = live.get("/api/map")
    assert m["version"] >= st["map_version"] > 0
    bits = np.unpackbits(np.frombuffer(base64.b64decode(m["obstacles"]), dtype=np.uint8))
    cells = bits[: m["rows"] * m["cols"]].reshape(m["rows"], m["cols"])
    assert m["rows"] == m["cols"] == 100 and cells.sum() > 0  # rocks found (or known)


def test_event_stream_rate_and_events(live: Live) -> None:
    conn = http.client.HTTPConnection("127.0.0.1", live.server.address[1], timeout=10)
    conn.request("GET", "/api/events")
    resp = conn.getresponse()
    assert resp.status == 200 and resp.getheader("Content-Type") == "text/event-stream"
    states, logs, t0 = 0, [], time.monotonic()
    kind = None
    while time.monotonic() - t0 < 2.0:
        line = resp.fp.readline().decode().rstrip("\n")
        if line.startswith("event: "):
            kind = line[7:]
        elif line.startswith("data: "):
            if kind == "state" and time.monotonic() - t0 > 0.5:
                states += 1
            elif kind == "log":
                logs.append(json.loads(line[6:]))
    conn.close()
    assert states / 1.5 >= 3  # updates keep coming (their rate: benchmarks/bench_console.py)
    assert logs[0]["event"] == "plan" and logs[0]["reason"] == "start"


def test_amend_with_a_typo_is_refused_with_the_cli_message(paused_live: Live) -> None:
    live = paused_live
    before = live.get("/api/state")
    text = before["mission"].replace("G18", "G18 &")
    status, body = live.post("/api/amend", {"mission": text})
    assert status == 400
    assert body["error"] == cli_message(text)
    assert "^" in body["error"]
    after = live.get("/api/state")
    for key in ("mission", "plan", "goals"):
        assert after[key] == before[key]
    assert {r: v["route"] for r, v in after["robots"].items()} == {
        r: v["route"] for r, v in before["robots"].items()
    }
    status, body = live.post("/api/amend", {"mission": "R1(G1 & G99)"})
    assert status == 400 and body["error"] == cli_message("R1(G1 & G99)")


def test_a_valid_amendment_changes_the_plan(paused_live: Live) -> None:
    live = paused_live
    before = live.get("/api/state")
    status, body = live.post("/api/amend", {"mission": "R1(G4 -> G3) & R5(G18)"})
    assert status == 200, body
    assert body["routes"]["R1"] == ["G4", "G3"] and body["routes"]["R5"] == ["G18"]
    assert all(body["routes"][r] == [] for r in ("R2", "R3", "R4"))
    assert body["mission"] == "R1(G4 -> G3) & R5(G18)"
    after = live.get("/api/state")
    assert after["mission"] == body["mission"] and after["amendments"] == 1
    assert after["plan"]["cost"] != before["plan"]["cost"]
    assert after["robots"]["R1"]["goal"] == "G4"
    assert after["goals"]["G1"]["state"] == "dropped"
    assert after["goals"]["G4"]["state"] == "pending"


def test_an_amendment_with_a_new_goal(paused_live: Live) -> None:
    live = paused_live
    goals = [{"name": "N1", "position": [10.5, 6.0]}]  # by G1: clear of the rocks
    status, body = live.post("/api/amend", {"mission": "R1(N1) & R2(G5)", "goals": goals})
    assert status == 200, body
    assert body["routes"]["R1"] == ["N1"]
    st = live.get("/api/state")
    assert st["goals"]["N1"] == {"position": [10.5, 6.0], "state": "pending"}
    live.post("/api/resume")
    st = live.wait_for(lambda s: s["goals"]["N1"]["state"] == "reached", timeout=20)
    assert st["goals"]["N1"]["reached_by"] == "R1"


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ({"mission": "R1(N1)", "goals": [{"name": "N1", "position": "5,9"}]}, "goals.0.position"),
        ({"mission": "R1(N1)", "goals": [{"name": "N1", "position": [5, True]}]}, "position"),
        ({"mission": "R1(N1)", "goals": [{"name": "N1", "position": [500.0, 9.0]}]}, "off the map"),
        ({"mission": "R1(N1)", "goals": {"N1": [5, 9]}}, "goals: must be a list"),
        ({"mission": "R1(G1)", "goals": [{"name": "G1", "position": [5.0, 9.0]}]}, "G1"),
        ({"mission": 3}, "mission"),
        ({"mission": "R1(G1)", "extra": 1}, "unknown fields: extra"),
        ({}, "mission"),
    ],
)
def test_bad_amendments_are_400_and_change_nothing(
    paused_live: Live, body: dict[str, object], needle: str
) -> None:
    live = paused_live
    before = live.get("/api/state")
    status, reply = live.post("/api/amend", body)
    assert status == 400 and needle in reply["error"]
    after = live.get("/api/state")
    assert after["mission"] == before["mission"] and after["goals"] == before["goals"]


def test_bad_requests_are_json_errors_and_the_run_goes_on(live: Live) -> None:
    assert live.post("/api/amend", raw=b"{not json")[0] == 400
    assert live.post("/api/amend", raw=b"[1, 2]")[0] == 400
    assert live.post("/api/amend", raw="\udcff".encode("utf-8", "surrogatepass"))[0] == 400
    assert live.post("/api/nothing", {})[0] == 404
    status, body = live.post("/api/fail", {"robot": ["R1"]})
    assert status == 400 and "robot" in body["error"]
    conn = http.client.HTTPConnection("127.0.0.1", live.server.address[1], timeout=10)
    conn.request("GET", "/api/amend")
    r = conn.getresponse()
    assert r.status == 405 and "error" in json.loads(r.read())
    conn.request("GET", "/nowhere")
    r = conn.getresponse()
    assert r.status == 404 and "error" in json.loads(r.read())
    conn.putrequest("POST", "/api/amend")
    conn.putheader("Content-Length", str(10**9))
    conn.endheaders()
    r = conn.getresponse()
    assert r.status == 413 and "error" in json.loads(r.read())
    conn.close()
    t = live.get("/api/state")["time"]
    live.wait_for(lambda s: s["time"] > t)


def test_pause_stops_time_and_resume_starts_it(live: Live) -> None:
    assert live.post("/api/pause") == (200, {"paused": True})
    t1 = live.get("/api/state")
    time.sleep(0.4)
    t2 = live.get("/api/state")
    assert t2["paused"] and t2["time"] == t1["time"]
    assert t2["robots"] == t1["robots"]
    assert live.post("/api/resume") == (200, {"paused": False})
    live.wait_for(lambda s: s["time"] > t2["time"] and not s["paused"])


def test_fail_this_robot(live: Live) -> None:
    status, body = live.post("/api/fail", {"robot": "R2"})
    assert (status, body) == (200, {"robot": "R2", "state": "failed"})
    st = live.get("/api/state")
    assert st["robots"]["R2"]["state"] == "failed" and st["robots"]["R2"]["route"] == []
    assert "R2" in st["failed"]
    assert "R2" not in st["mission"]
    status, body = live.post("/api/fail", {"robot": "R9"})
    assert status == 404 and "R9" in body["error"]
    status, body = live.post("/api/amend", {"mission": "R2(G1)"})
    assert status == 400 and "robot 'R2' has failed" in body["error"]


def test_the_run_ends_and_commands_are_then_409() -> None:
    live = start_live(200.0)
    try:
        live.thread.join(timeout=30)
        assert live.result and live.result[0].completed
        st = live.get("/api/state")
        assert st["finished"] and st["status"] == "success"
        assert all(g["state"] == "reached" for g in st["goals"].values())
        status, body = live.post("/api/pause")
        assert status == 409 and body == {"error": "the run is over"}
    finally:
        stop_live(live)


def test_parse_address() -> None:
    assert parse_address("8000") == ("127.0.0.1", 8000)
    assert parse_address("localhost:0") == ("localhost", 0)
    assert parse_address("[::1]:8080") == ("::1", 8080)
    for bad in ("", "x", "80000", "host:", ":80", "::1:80", "a b:80", "-1", "1e3", "٣"):
        with pytest.raises(InputError, match="--serve"):
            parse_address(bad)


def test_read_goals() -> None:
    assert read_goals([{"name": "A", "position": [1, 2.5]}]) == {"A": (1.0, 2.5)}
    assert read_goals(None) == {}
    for bad in (
        [{"name": "A", "position": [1, float("nan")]}],
        [{"name": "A", "position": [1, 2, 3]}],
        [{"name": "A", "position": [1, 2]}, {"name": "A", "position": [1, 2]}],
        [{"name": 1, "position": [1, 2]}],
        ["A"],
    ):
        with pytest.raises(InputError):
            read_goals(bad)


def test_page_is_served_and_self_contained(live: Live) -> None:
    import urllib.request

    with urllib.request.urlopen(live.url, timeout=10) as r:
        html = r.read().decode()
        assert r.headers["Content-Type"].startswith("text/html")
    assert "<canvas" in html and "/api/events" in html
    assert "http://" not in html and "https://" not in html and "src=" not in html
    assert Path(__file__).exists()


def test_the_run_is_paced_at_the_time_scale() -> None:
    live = start_live(5.0)
    try:
        t0, w0 = live.get("/api/state")["time"], time.monotonic()
        time.sleep(1.5)
        t1, w1 = live.get("/api/state")["time"], time.monotonic()
        rate = (t1 - t0) / (w1 - w0)
        assert 1.0 <= rate <= 5.5  # mission seconds per wall second (unpaced: about 80)
    finally:
        stop_live(live)
