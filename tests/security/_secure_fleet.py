"""Helpers for the security tests: a fleet directory, secure transports, an attacker's raw
Zenoh session, and a tally of the attacks tried and denied (printed at the end)."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from grammps.intercom.zenoh_transport import (
    TlsFiles,
    TransportError,
    ZenohParams,
    ZenohTransport,
)
from grammps.security.acl import access_control_json, tls_files
from grammps.security.certs import init_authority, issue

ROBOTS = ("R1", "R2", "R3")
OPERATOR = "op1"
OBSERVER = "watcher"


def make_fleet(d: Path) -> Path:
    """An authority, the robots R1-R3, the operator op1 and the observer watcher."""
    init_authority(d)
    for r in ROBOTS:
        issue(d, r)
    issue(d, OPERATOR, "operator")
    issue(d, OBSERVER, "observer")
    return d


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def secure_params(
    fleet: Path, mission: str, name: str, role: str = "robot", **kw: Any
) -> ZenohParams:
    """A member's transport parameters, the access control as a node builds it."""
    acl = access_control_json(mission, list(ROBOTS), operators=[OPERATOR], observers=[OBSERVER])
    return ZenohParams(mission, tls=tls_files(fleet, name, role), access_control=acl, **kw)


def listening(
    fleet: Path, mission: str, name: str, role: str = "robot"
) -> tuple[ZenohTransport, str]:
    """A secure transport listening on a free TLS port (retried if the port is taken)."""
    for _ in range(10):
        ep = f"tls/127.0.0.1:{free_port()}"
        t = ZenohTransport(secure_params(fleet, mission, name, role, listen=(ep,)))
        try:
            t.setup()
        except TransportError:  # the port was taken meanwhile: try another
            continue
        return t, ep
    raise RuntimeError("no free port")


def raw_config(
    connect: str | list[str], tls: TlsFiles | None, *, cert: bool = True, listen: str = ""
) -> zenoh.Config:
    """An attacker's own session: scouting off, connecting to ``connect`` (and listening on
    ``listen``, if given), with the TLS files given (``cert=False``: trusting the authority
    but presenting no certificate)."""
    c: dict[str, Any] = {
        "mode": "peer",
        "connect": {"endpoints": [connect] if isinstance(connect, str) else list(connect)},
        "listen": {"endpoints": [listen] if listen else []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    if tls is not None:
        t: dict[str, Any] = {"root_ca_certificate": tls.ca, "verify_name_on_connect": False}
        if cert:
            t.update(
                connect_private_key=tls.key,
                connect_certificate=tls.certificate,
                listen_private_key=tls.key,
                listen_certificate=tls.certificate,
                enable_mtls=True,
            )
        c["transport"] = {"link": {"tls": t}}
    return zenoh.Config.from_json5(json.dumps(c))


def pump(ts: list[ZenohTransport], until: Callable[[], bool], timeout: float) -> bool:
    """Deliver on every transport until ``until()`` or ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for t in ts:
            t.deliver()
        if until():
            return True
        time.sleep(0.02)
    for t in ts:
        t.deliver()
    return until()


@dataclass
class Tally:
    """Attacks tried and denied, by kind (the closing note's counts)."""

    tried: dict[str, int] = field(default_factory=dict)
    denied: dict[str, int] = field(default_factory=dict)

    def record(self, kind: str, denied: bool) -> None:
        self.tried[kind] = self.tried.get(kind, 0) + 1
        self.denied[kind] = self.denied.get(kind, 0) + int(denied)
