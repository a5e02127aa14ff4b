"""The access control generated from a scenario (pure data) and ``--secure`` on the command
line (bad fleet directories are exit 2, before any network)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import zenoh
from _secure_fleet import make_fleet

from grammps.cli import main
from grammps.intercom.zenoh_transport import ZenohParams, zenoh_config
from grammps.security.acl import (
    ROBOT_TOPICS,
    access_control,
    access_control_json,
    prepare_team,
    tls_files,
)
from grammps.security.certs import CertError, init_authority, issue

ROBOTS = ["R1", "R2", "R3"]


def _rules_of(acl: dict[str, Any], name: str) -> list[dict[str, Any]]:
    """The ingress rules that apply to the certificate common name ``name``."""
    subjects = {s["id"] for s in acl["subjects"] if name in s["cert_common_names"]}
    ids = {r for p in acl["policies"] if set(p["subjects"]) & subjects for r in p["rules"]}
    return [r for r in acl["rules"] if r["id"] in ids and "ingress" in r["flows"]]


def _allowed(acl: dict[str, Any], name: str, message: str, key: str) -> bool:
    k = zenoh.KeyExpr(key)
    return any(
        message in r["messages"] and any(zenoh.KeyExpr(e).intersects(k) for e in r["key_exprs"])
        for r in _rules_of(acl, name)
    )


def test_each_robot_only_under_its_own_keys() -> None:
    acl = access_control("m", ROBOTS, operators=["op"], observers=["rec"])
    assert acl["enabled"] and acl["default_permission"] == "deny"
    for r in ROBOTS:
        for topic in ("pose", "status", "map", "assign", "state", "votes/R1", "report"):
            assert _allowed(acl, r, "put", f"grammps/m/from/{r}/{topic}")
        assert _allowed(acl, r, "liveliness_token", f"grammps/m/alive/{r}")
        assert _allowed(acl, r, "reply", f"grammps/m/history/{r}/status")
        for o in [*ROBOTS, "op", "rec"]:
            if o == r:
                continue
            assert not _allowed(acl, r, "put", f"grammps/m/from/{o}/**")
            assert not _allowed(acl, r, "liveliness_token", f"grammps/m/alive/{o}")
            assert not _allowed(acl, r, "reply", f"grammps/m/history/{o}/**")
        assert not _allowed(acl, r, "put", f"grammps/m/from/{r}/operator")
        assert not _allowed(acl, r, "delete", "grammps/m/**")
        assert not _allowed(acl, r, "put", "grammps/other/**")
    assert _allowed(acl, "op", "put", "grammps/m/from/op/operator")
    assert not _allowed(acl, "op", "put", "grammps/m/from/op/pose")
    for who in ("op", "rec"):
        assert not _allowed(acl, who, "liveliness_token", "grammps/m/alive/**")
        assert not _allowed(acl, who, "reply", "grammps/m/**")
        assert _allowed(acl, who, "declare_subscriber", "grammps/m/from/*/pose")
    for msg in ("put", "declare_subscriber", "query"):
        assert not _allowed(acl, "stranger", msg, "**")
    assert len(ROBOT_TOPICS) == len(set(ROBOT_TOPICS))


def test_forwarding_is_fleet_wide() -> None:
    acl = access_control("m", ROBOTS, operators=["op"], forwarding=True)
    assert _allowed(acl, "R2", "put", "grammps/m/from/R1/pose")
    assert _allowed(acl, "R2", "put", "grammps/m/from/op/operator")  # forwarded for the operator
    assert _allowed(acl, "R2", "liveliness_token", "grammps/m/alive/R1")
    assert not _allowed(acl, "op", "put", "grammps/m/from/R1/pose")
    assert not _allowed(acl, "stranger", "put", "**")


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"robots": []}, "at least one robot"),
        ({"robots": ["R1", "bad-name"]}, "robot"),
        ({"robots": ["R1"], "operators": ["R1"]}, "one identity"),
        ({"robots": ["R1"], "observers": ["*"]}, "observer"),
    ],
)
def test_refusals(kw: dict[str, Any], message: str) -> None:
    with pytest.raises(CertError, match=message):
        access_control("m", **kw)
    with pytest.raises(CertError, match="mission"):
        access_control("bad/id", ["R1"])


def test_zenoh_takes_it(tmp_path: Path) -> None:
    fleet = make_fleet(tmp_path / "f")
    for fwd in (False, True):
        text = access_control_json("m", ROBOTS, operators=["op1"], forwarding=fwd)
        p = ZenohParams(
            "m", listen=("tls/127.0.0.1:0",), tls=tls_files(fleet, "R1"), access_control=text
        )
        cfg = json.loads(str(zenoh_config(p)))
        assert cfg["access_control"]["enabled"] is True
        assert cfg["transport"]["link"]["tls"]["enable_mtls"] is True
        zenoh.open(zenoh_config(p)).close()  # type: ignore[no-untyped-call]


def test_plain_config_unchanged() -> None:
    cfg = json.loads(str(zenoh_config(ZenohParams("m", listen=("tcp/127.0.0.1:0",)))))
    assert cfg["access_control"]["enabled"] is False
    assert cfg["transport"]["link"]["tls"]["enable_mtls"] in (None, False)


def test_prepare_team(tmp_path: Path) -> None:
    d = tmp_path / "new"
    assert prepare_team(d, ["R1", "R2"]) == [
        "authority",
        "robot R1",
        "robot R2",
        "observer recorder",
    ]
    assert prepare_team(d, ["R1", "R2", "R3"]) == ["robot R3"]
    (d / "ca.key").unlink()  # the authority's key kept elsewhere: nothing can be issued
    with pytest.raises(CertError, match="no fleet authority key"):
        prepare_team(d, ["R4"])
    assert prepare_team(d, ["R1"]) == []


@pytest.mark.parametrize(
    ("setup", "extra", "message"),
    [
        ("none", [], "no such fleet directory"),
        ("fleet", ["--robot", "R2"], "no robots/R2.pem"),
        ("both", ["--listen", "tcp/127.0.0.1:1"], "tls/"),
        # R1's own files are there, R2's public certificate is not: R2's signatures could
        # not be checked
        ("fleet", [], "every robot's certificate"),
        ("foreign-R1", [], "not issued by the fleet authority"),
    ],
)
def test_node_secure_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], setup: str, extra: list[str], message: str
) -> None:
    d = tmp_path / "fleet"
    if setup != "none":
        init_authority(d)
        issue(d, "R1")
    if setup == "both":
        issue(d, "R2")
    if setup == "foreign-R1":
        other = tmp_path / "other"
        init_authority(other)
        issue(other, "R1")
        (d / "robots" / "R1.pem").write_bytes((other / "robots" / "R1.pem").read_bytes())
    argv = ["node", "two-cars", "--secure", str(d), "--startup-timeout", "1", *extra]
    if "--robot" not in extra:
        argv += ["--robot", "R1"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_run_secure_needs_distributed(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "two-cars", "--secure", "/tmp/x", "--no-files"]) == 2
    assert "--secure goes with --distributed" in capsys.readouterr().err


def test_every_wire_topic_has_a_publisher_role() -> None:
    """A topic added to the wire without a role in the access control would be denied to
    everyone under --secure: every topic the wire knows is a robot's or an operator's."""
    from grammps.intercom.wire import TOPIC_TYPES
    from grammps.security.acl import OPERATOR_TOPICS

    heads = {t.split("/")[0] for t in (*ROBOT_TOPICS, *OPERATOR_TOPICS)}
    assert set(TOPIC_TYPES) <= heads
    assert not set(ROBOT_TOPICS) & set(OPERATOR_TOPICS)
