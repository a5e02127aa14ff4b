"""Hostile requests: each gets a 4xx JSON answer (never a traceback, never an HTML page), and
the run goes on."""

from __future__ import annotations

import http.client
import json
import socket
import time

import pytest
from _live import Live


def _raw(live: Live, payload: bytes) -> tuple[int, dict[str, object], str]:
    """Send ``payload`` as is; the status, the JSON body and the content type."""
    with socket.create_connection(("127.0.0.1", live.server.address[1]), timeout=10) as s:
        s.sendall(payload)
        data = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    ctype = next(
        (ln.split(":", 1)[1].strip() for ln in lines if ln.lower().startswith("content-type:")), ""
    )
    return status, json.loads(body), ctype


def test_deeply_nested_json_is_400(live: Live, capsys: pytest.CaptureFixture[str]) -> None:
    status, body = live.post("/api/amend", raw=b"[" * 200_000 + b"]" * 200_000)
    assert status == 400 and "error" in body
    status, body = live.post("/api/amend", raw=b'{"mission": ' + b"[" * 200_000)
    assert status == 400 and "error" in body
    assert "Traceback" not in capsys.readouterr().err


def test_non_finite_json_numbers_are_refused(paused_live: Live) -> None:
    body = b'{"mission": "R1(N1)", "goals": [{"name": "N1", "position": [NaN, 1]}]}'
    status, reply = paused_live.post("/api/amend", raw=body)
    assert status == 400 and "position" in str(reply["error"])
    body = b'{"mission": "R1(N1)", "goals": [{"name": "N1", "position": [1e999, 1]}]}'
    status, reply = paused_live.post("/api/amend", raw=body)
    assert status == 400


def test_a_deeply_nested_mission_is_the_cli_message(paused_live: Live) -> None:
    text = "R1" + "(" * 5000 + "G1" + ")" * 5000
    status, body = paused_live.post("/api/amend", {"mission": text})
    assert status == 400 and "nested too deeply" in str(body["error"])


def test_too_many_new_goals_is_400(paused_live: Live) -> None:
    goals = [{"name": f"N{i}", "position": [10.0, 10.0]} for i in range(5000)]
    t0 = time.monotonic()
    status, body = paused_live.post("/api/amend", {"mission": "R1(N1)", "goals": goals})
    assert status == 400 and "at most" in str(body["error"])
    assert time.monotonic() - t0 < 5


@pytest.mark.parametrize(
    "payload",
    [
        b"OPTIONS / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n",
        b"GARBAGE\r\n\r\n",
        b"GET /" + b"a" * 70_000 + b" HTTP/1.1\r\n\r\n",
        b"GET / HTTP/9.9\r\nConnection: close\r\n\r\n",
        b"POST /api/amend HTTP/1.1\r\nContent-Length: -5\r\nConnection: close\r\n\r\n",
        b"POST /api/amend HTTP/1.1\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n\r\n",
    ],
)
def test_malformed_requests_get_json_errors(
    live: Live, payload: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    status, body, ctype = _raw(live, payload)
    assert 400 <= status < 600 and status != 500 and "error" in body
    assert ctype == "application/json"
    assert "Traceback" not in capsys.readouterr().err


def test_head_of_the_event_stream_returns(live: Live) -> None:
    conn = http.client.HTTPConnection("127.0.0.1", live.server.address[1], timeout=5)
    conn.request("HEAD", "/api/events")
    r = conn.getresponse()
    assert r.status == 200 and r.getheader("Content-Type") == "text/event-stream"
    conn.close()
    conn = http.client.HTTPConnection("127.0.0.1", live.server.address[1], timeout=5)
    conn.request("HEAD", "/api/state")
    r = conn.getresponse()
    assert r.status == 200 and r.read() == b""
    conn.close()


def test_many_clients_at_once(live: Live) -> None:
    conns = []
    for _ in range(20):
        c = http.client.HTTPConnection("127.0.0.1", live.server.address[1], timeout=10)
        c.request("GET", "/api/events")
        conns.append(c.getresponse())
    for r in conns:
        assert r.fp.readline().startswith(b"event: ")
    for r in conns:
        r.close()
    t = live.get("/api/state")["time"]
    live.wait_for(lambda s: s["time"] > t)


def test_a_mission_too_long_is_400_at_once(paused_live: Live) -> None:
    text = " & ".join(f"R{1 + i % 5}(G{1 + i % 18})" for i in range(20_000))
    t0 = time.monotonic()
    status, body = paused_live.post("/api/amend", {"mission": text})
    assert status == 400 and "at most 100,000" in str(body["error"])
    assert time.monotonic() - t0 < 2


def test_a_fault_in_the_snapshots_does_not_stop_the_run() -> None:
    from _live import start_live, stop_live

    live = start_live(100.0, paused=True)
    try:

        def broken() -> str:
            raise RuntimeError("boom")

        live.source._remaining = broken  # type: ignore[method-assign]
        live.post("/api/resume")  # its own snapshot fails: a 500 answer, the run goes on
        live.thread.join(timeout=30)
        assert live.result and live.result[0].completed
        st = live.get("/api/state")
        assert "RuntimeError: boom" in st["error"] and st["time"] > 10
    finally:
        stop_live(live)
