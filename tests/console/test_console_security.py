"""The console's security (issue 13), on loopback and bounded in time: beyond loopback only
over HTTPS with a login token; the token guards every request (401 without it, over HTTPS
verified with the fleet authority); a console with an operator's certificate amends a secure
team's mission under its name; one with a robot's certificate cannot."""

from __future__ import annotations

import http.client
import json
import os
import re
import shutil
import ssl
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from _live import fast_scenario
from cryptography.hazmat.primitives import serialization

from grammps.cli import main
from grammps.cli.node_cmd import load_scenario
from grammps.console import ConsoleServer, InProcessSource
from grammps.console.remote import RemoteSource
from grammps.console.server import is_loopback, serving_security
from grammps.console.source import CommandError
from grammps.errors import InputError
from grammps.intercom.zenoh_transport import ZenohParams
from grammps.node.launch import Team, TeamParams
from grammps.security.acl import access_control_json, fleet_roles, tls_files
from grammps.security.certs import init_authority, issue
from grammps.sim.loop import Simulation
from grammps.sim.scenario import resolve_scenario

GRAMMPS = [sys.executable, "-m", "grammps"]
OPERATOR = "ops"


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An authority, robots R1 and R2, the operator ``ops``."""
    d = tmp_path_factory.mktemp("fleet")
    init_authority(d)
    issue(d, "R1")
    issue(d, "R2")
    issue(d, OPERATOR, "operator")
    return d


# -- beyond loopback: HTTPS and a token, or exit 2 -------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "five-omni", "--no-files", "--serve", "0.0.0.0:0"],
        ["run", "five-omni", "--no-files", "--serve", "[::]:0"],
        [
            "console",
            "--connect",
            "tcp/127.0.0.1:9",
            "--scenario",
            "two-cars",
            "--serve",
            "0.0.0.0:0",
        ],
    ],
)
def test_serving_beyond_loopback_without_tls_is_exit_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "beyond loopback" in err and "HTTPS" in err and "--tls-cert" in err, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_page_options_are_checked(
    fleet: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cert, key = tls_files(fleet, OPERATOR, "operator").certificate, str(fleet / "ca.key")
    own = serialization.load_pem_private_key(
        Path(tls_files(fleet, OPERATOR, "operator").key).read_bytes(), None
    )
    locked = tmp_path / "locked.key"  # the operator's key, encrypted: never a prompt
    locked.write_bytes(
        own.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.BestAvailableEncryption(b"secret"),
        )
    )
    cases = [
        (["--serve", "0", "--tls-cert", cert, "--tls-key", str(locked)], "is encrypted"),
        (["--serve", "0", "--tls-cert", str(tmp_path), "--tls-key", key], "cannot read"),
        (["--serve", "0.0.0.0:0", "--token"], "beyond loopback"),
        (["--tls-cert", cert], "--tls-cert goes with --serve"),
        (["--serve", "0", "--tls-cert", cert], "--tls-cert and --tls-key go together"),
        (["--serve", "0", "--tls-cert", cert, "--tls-key", key], "not a PEM certificate"),
        (["--serve", "0", "--tls-cert", "/no/such.pem", "--tls-key", key], "cannot read"),
    ]
    for extra, needle in cases:
        assert main(["run", "five-omni", "--no-files", *extra]) == 2
        err = capsys.readouterr().err
        assert needle in err and "Traceback" not in err, (extra, err)


def test_loopback_is_only_loopback() -> None:
    assert is_loopback("127.0.0.1") and is_loopback("127.8.9.1") and is_loopback("::1")
    assert is_loopback("localhost") and is_loopback("LOCALHOST.")
    for host in ("0.0.0.0", "::", "192.168.1.20", "10.0.0.1", "example.org", "127.0.0.1.nip"):
        assert not is_loopback(host), host
    with pytest.raises(InputError, match="beyond loopback"):
        serving_security("192.168.1.20", 8000)
    assert serving_security("127.0.0.1", 8000) == (None, None)
    ctx, token = serving_security("127.0.0.1", 8000, token=True)
    assert ctx is None and token and len(token) >= 40


def test_the_server_refuses_a_wildcard_bind_without_tls_and_token() -> None:
    sim = Simulation(fast_scenario(), record_frames=False)
    with pytest.raises(InputError, match="beyond loopback"):
        ConsoleServer(InProcessSource(sim, time_scale=1.0), "0.0.0.0", 0)


# -- HTTPS and the token ------------------------------------------------------------------------


def _client_context(fleet: Path) -> ssl.SSLContext:
    """Verifies the server's certificate with the fleet authority (its name is the operator's,
    not the host's: the name check is off, the chain check on)."""
    ctx = ssl.create_default_context(cafile=str(fleet / "ca.pem"))
    ctx.check_hostname = False
    return ctx


def _request(
    port: int,
    ctx: ssl.SSLContext,
    method: str,
    path: str,
    headers: dict[str, str] | None = None,
    body: bytes | None = None,
) -> tuple[int, bytes, dict[str, str]]:
    conn = http.client.HTTPSConnection("127.0.0.1", port, context=ctx, timeout=10)
    try:
        conn.request(method, path, body=body, headers=headers or {})
        r = conn.getresponse()
        data = r.read() if not path.startswith("/api/events") or r.status != 200 else r.read(200)
        return r.status, data, {k.lower(): v for k, v in r.getheaders()}
    finally:
        conn.close()


def test_https_with_a_token_on_loopback(fleet: Path) -> None:
    tls = tls_files(fleet, OPERATOR, "operator")
    ctx, token = serving_security(
        "127.0.0.1", 0, certificate=tls.certificate, key=tls.key, token=True
    )
    assert ctx is not None and token
    sim = Simulation(fast_scenario(), record_frames=False)
    source = InProcessSource(sim, time_scale=20.0, paused=True)
    server = ConsoleServer(source, "127.0.0.1", 0, tls=ctx, token=token)
    server.start()
    run = threading.Thread(target=source.run, daemon=True)
    run.start()
    port = server.address[1]
    client = _client_context(fleet)
    try:
        assert server.url == f"https://127.0.0.1:{port}/" and token not in server.url
        assert server.login_url == f"{server.url}?token={token}"
        bearer = {"Authorization": f"Bearer {token}"}
        for path in ("/", "/api/state", "/api/map", "/api/events"):
            code, body, hdrs = _request(port, client, "GET", path)
            assert code == 401, (path, code)
            assert (
                "token" in json.loads(body)["error"]
                and "bearer" in hdrs["www-authenticate"].lower()
            )
            assert token.encode() not in body
            for bad in (
                {"Authorization": "Bearer " + token[:-1] + ("A" if token[-1] != "A" else "B")},
                {"Authorization": token},
            ):
                assert _request(port, client, "GET", path, bad)[0] == 401, (path, bad)
            assert _request(port, client, "GET", path + "?token=nope")[0] == 401
        # a command without the token is not applied: the run stays paused
        assert _request(port, client, "POST", "/api/resume", body=b"{}")[0] == 401
        assert json.loads(_request(port, client, "GET", "/api/state", bearer)[1])["paused"]
        # with it: the page (token in the address), the API (Bearer), the stream (?token=)
        code, body, _ = _request(port, client, "GET", f"/?token={token}")
        assert code == 200 and b"Bearer" in body
        code, body, _ = _request(port, client, "GET", "/api/state", bearer)
        assert code == 200 and json.loads(body)["scenario"] == "five-omni"
        assert _request(port, client, "GET", "/api/map", bearer)[0] == 200
        code, body, hdrs = _request(port, client, "GET", f"/api/events?token={token}")
        assert code == 200 and hdrs["content-type"] == "text/event-stream"
        code, body, _ = _request(port, client, "POST", "/api/resume", bearer, b"{}")
        assert code == 200 and json.loads(body) == {"paused": False}
        # plain HTTP to the HTTPS port gets nothing, and the server goes on
        with pytest.raises((http.client.HTTPException, OSError)):
            plain = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
            plain.request("GET", "/api/state")
            plain.getresponse().read()
        # a client that does not trust the fleet authority cannot verify the server
        with pytest.raises(ssl.SSLError):
            _request(port, ssl.create_default_context(), "GET", "/api/state", bearer)
        assert _request(port, client, "GET", "/api/state", bearer)[0] == 200
    finally:
        source.stop()
        run.join(timeout=20)
        server.stop()


def test_loopback_without_token_is_as_before() -> None:
    sim = Simulation(fast_scenario(), record_frames=False)
    source = InProcessSource(sim, time_scale=1.0, paused=True)
    server = ConsoleServer(source, "127.0.0.1", 0)
    server.start()
    try:
        assert not server.needs_token and server.login_url == server.url
        conn = http.client.HTTPConnection("127.0.0.1", server.address[1], timeout=10)
        conn.request("GET", "/api/state")
        assert conn.getresponse().status == 200
        conn.close()
    finally:
        server.stop()


def test_run_serve_prints_the_token_once_and_needs_it(fleet: Path, tmp_path: Path) -> None:
    """``grammps run --serve 127.0.0.1:0 --tls-cert --tls-key --token``: the address with the
    token on stderr once; 401 without it; nowhere in the result files."""
    tls = tls_files(fleet, OPERATOR, "operator")
    out = tmp_path / "out"
    cmd = [*GRAMMPS, "run", "two-cars", "--fast", "--no-gif", "--json", "--out", str(out)]
    cmd += ["--serve", "127.0.0.1:0", "--time-scale", "40", "--token"]
    cmd += ["--tls-cert", tls.certificate, "--tls-key", tls.key]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stderr is not None
    m, seen = None, ""
    end = time.monotonic() + 40
    try:
        while m is None and time.monotonic() < end:
            line = p.stderr.readline()
            seen += line
            m = re.search(r"the console is at https://127\.0\.0\.1:(\d+)/\?token=([\w-]+)", line)
        assert m, seen
        port, token = int(m.group(1)), m.group(2)
        client = _client_context(fleet)
        assert _request(port, client, "GET", "/api/state")[0] == 401
        code, body, _ = _request(
            port, client, "GET", "/api/state", {"Authorization": f"Bearer {token}"}
        )
        assert code == 200 and json.loads(body)["scenario"] == "two-cars"
        stdout, stderr = p.communicate(timeout=50)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 0, stderr
    assert (seen + stderr).count(token) == 1 and token not in stdout
    for f in out.iterdir():
        assert token not in f.read_text(encoding="utf-8", errors="replace"), f.name


# -- a secure team: an operator's certificate amends, a robot's cannot --------------------------


def _until(cond: Any, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.05)
    return False


def _events(source: RemoteSource) -> list[dict[str, Any]]:
    return [json.loads(e) for e in source.events(0)[1]]


def _console(fleet: Path, team: Team, name: str, role: str, operator: str) -> RemoteSource:
    operators, observers = fleet_roles(fleet)
    acl = access_control_json(team.mission, ["R1", "R2"], operators=operators, observers=observers)
    params = ZenohParams(
        team.mission,
        connect=tuple(team.endpoints.values()),
        tls=tls_files(fleet, name, role),
        access_control=acl,
    )
    return RemoteSource(
        load_scenario("two-cars", fast=True), params, operator=operator, command_timeout=4.0
    )


def _http(url: str, method: str, path: str, token: str, body: object = None) -> tuple[int, Any]:
    m = re.match(r"http://127\.0\.0\.1:(\d+)/", url)
    assert m, url
    conn = http.client.HTTPConnection("127.0.0.1", int(m.group(1)), timeout=20)
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    data = None if body is None else json.dumps(body).encode()
    try:
        conn.request(method, path, body=data, headers=headers)
        r = conn.getresponse()
        return r.status, json.loads(r.read())
    finally:
        conn.close()


def test_an_operator_certificate_amends_a_secure_team_and_a_robot_certificate_cannot(
    fleet: Path,
) -> None:
    """``grammps console --secure DIR --name ops`` amends a secure two-node team's mission
    (the leader's ``amended`` event names ``ops``); a console holding R2's certificate hears
    the mission but its requests are denied by the access control: nothing is amended."""
    team = Team(
        ["R1", "R2"],
        TeamParams(str(resolve_scenario("two-cars")), time_scale=3.0, fast=True, secure=str(fleet)),
    )
    assert all(ep.startswith("tls/") for ep in team.endpoints.values())
    # R2's certificate, sending as an operator: its put under from/<op>/operator is denied
    rogue = _console(fleet, team, "R2", "robot", "intruder")
    cmd = [*GRAMMPS, "console", "--scenario", "two-cars", "--mission", team.mission]
    for ep in team.endpoints.values():
        cmd += ["--connect", ep]
    cmd += ["--secure", str(fleet), "--name", OPERATOR, "--serve", "127.0.0.1:0", "--token"]
    cmd += ["--linger", "0"]
    console = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert console.stderr is not None
    try:
        line = console.stderr.readline()
        m = re.search(r"the console is at (http://127\.0\.0\.1:\d+/)\?token=([\w-]+)", line)
        assert m, line + console.stderr.read() if console.poll() is not None else line
        url, token = m.group(1), m.group(2)
        rogue.start()
        team.start()
        assert _until(lambda: rogue.snapshot().get("status") == "running", 40), team.log("R1")
        assert _until(lambda: _http(url, "GET", "/api/state", token)[1]["status"] == "running", 10)
        assert _http(url, "POST", "/api/amend", "", {"mission": "(R1 | R2)(G1)"})[0] == 401
        # the robot's certificate hears the mission (it is a member) but cannot amend or fail
        with pytest.raises(CommandError, match="no answer from the leader"):
            rogue.amend("(R1 | R2)(G1)", {})
        with pytest.raises(CommandError, match="no answer from the leader"):
            rogue.fail("R2")
        assert not [e for e in _events(rogue) if e["event"] in ("amended", "failed_by_operator")]
        assert not [e for e in _events(rogue) if e.get("operator") == "intruder"]
        # the operator's certificate: applied, and the leader's event names the operator
        code, body = _http(
            url,
            "POST",
            "/api/amend",
            token,
            {"mission": "(R1 | R2)(G9)", "goals": [{"name": "G9", "position": [20.0, 20.0]}]},
        )
        assert code == 200, body
        assert _until(lambda: any(e["event"] == "amended" for e in _events(rogue)), 5)
        amended = [e for e in _events(rogue) if e["event"] == "amended"]
        assert len(amended) == 1 and amended[0]["operator"] == OPERATOR, amended
        assert token not in json.dumps(_events(rogue))
        code, state = _http(url, "GET", "/api/state", token)
        assert code == 200 and "G9" in state["goals"] and state["amendments"] == 1
        assert not [e for e in _events(rogue) if e.get("operator") == "intruder"]
    finally:
        console.terminate()
        _, err = console.communicate(timeout=10)
        rogue.stop()
        team.stop()
    assert "Traceback" not in err and token not in err, err


def test_console_cli_secure_options(fleet: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base = ["console", "--scenario", "two-cars", "--serve", "127.0.0.1:0"]
    cases = [
        (["--connect", "tls/127.0.0.1:9"], "give --secure DIR"),
        (
            ["--connect", "tls/127.0.0.1:9", "--secure", str(fleet), "--name", "nobody"],
            "operators/nobody.pem",
        ),
        (["--connect", "tls/127.0.0.1:9", "--secure", str(fleet), "--name", "R1"], "is a robot"),
        (["--connect", "tcp/127.0.0.1:9", "--secure", str(fleet), "--name", OPERATOR], "tls/"),
    ]
    for extra, needle in cases:
        assert main([*base, *extra]) == 2, extra
        err = capsys.readouterr().err
        assert needle in err and "Traceback" not in err, (extra, err)


# -- the page sends the token ---------------------------------------------------------------------


def test_the_page_keeps_the_token_and_sends_it(fleet: Path) -> None:
    """Headless Chromium opens the login address: the stream (``?token=``) and the API calls
    (Bearer) get through, a reload keeps working, a command from the page is applied; without
    the token even the page is refused."""
    chromium, driver = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")
    if not (chromium.exists() and driver.exists()) and not os.environ.get("CI"):
        pytest.skip("no Chromium (apt-get install -y chromium chromium-driver)")
    webdriver = pytest.importorskip("selenium.webdriver")
    service = pytest.importorskip("selenium.webdriver.chrome.service")
    sim = Simulation(fast_scenario(), record_frames=False)
    source = InProcessSource(sim, time_scale=5.0, paused=True)
    _, token = serving_security("127.0.0.1", 0, token=True)
    server = ConsoleServer(source, "127.0.0.1", 0, token=token)
    server.start()
    run = threading.Thread(target=source.run, daemon=True)
    run.start()
    profile = tempfile.mkdtemp(prefix="grammps-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(chromium)
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run"):
        opts.add_argument(flag)
    opts.add_argument(f"--user-data-dir={profile}")
    drv = webdriver.Chrome(service=service.Service(str(driver)), options=opts)

    def updates_past(n: int) -> bool:
        end = time.monotonic() + 20
        while time.monotonic() < end:
            if int(drv.execute_script("return window.grammps.updates();") or 0) > n:
                return True
            time.sleep(0.05)
        return False

    try:
        drv.get(server.url)  # without the token: the page itself is refused
        assert "401" in drv.page_source and "token" in drv.page_source
        drv.get(server.login_url)
        assert updates_past(2), drv.page_source[:500]
        drv.refresh()  # the address keeps the token
        assert updates_past(2)
        drv.execute_async_script(
            "const done = arguments[arguments.length - 1];"
            "post('/api/resume').then((r) => done(r.status));"
        )
        assert _until(lambda: not source.snapshot()["paused"], 10)
    finally:
        drv.quit()
        shutil.rmtree(profile, ignore_errors=True)
        source.stop()
        run.join(timeout=20)
        server.stop()


def test_a_console_of_another_authority_says_it_has_no_link(fleet: Path, tmp_path: Path) -> None:
    """An operator certificate of another authority: the session opens (a peer's does) but no
    node links to it; after 10 s one line on stderr says so, and the node heard nothing."""
    from grammps.intercom.zenoh_transport import TransportError, ZenohTransport

    other = tmp_path / "other"
    init_authority(other)
    issue(other, OPERATOR, "operator")
    for r in ("R1", "R2"):  # the robots' certificates the console checks signatures with
        issue(other, r)
    acl = access_control_json("m1", ["R1", "R2"], operators=[OPERATOR])
    node = None
    for port in range(47000 + os.getpid() % 1000, 49000, 7):
        ep = f"tls/127.0.0.1:{port}"
        t = ZenohTransport(
            ZenohParams("m1", listen=(ep,), tls=tls_files(fleet, "R1"), access_control=acl)
        )
        try:
            t.setup()
        except TransportError:
            continue
        node = t
        break
    assert node is not None
    cmd = [*GRAMMPS, "console", "--scenario", "two-cars", "--mission", "m1", "--connect", ep]
    cmd += ["--secure", str(other), "--name", OPERATOR, "--serve", "127.0.0.1:0"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []
    assert p.stderr is not None
    err = p.stderr
    reader = threading.Thread(target=lambda: lines.extend(iter(err.readline, "")), daemon=True)
    reader.start()
    try:
        assert _until(lambda: any("no node linked after 10 s" in ln for ln in lines), 25), lines
        assert not node.peers()
    finally:
        p.terminate()
        p.wait(timeout=10)
        reader.join(timeout=5)
        node.shutdown()
    note = next(ln for ln in lines if "no node linked" in ln)
    assert "another authority" in note and "Traceback" not in "".join(lines)
