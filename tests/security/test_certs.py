"""Fleet certificates: the authority, robot/operator certificates (CN, chain, 0600), refusals,
and the ``grammps certs`` command (no key ever printed)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest
from cryptography import x509
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

from grammps.cli import main
from grammps.security.acl import common_name, tls_files
from grammps.security.certs import CertError, init_authority, issue, names


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_authority_and_robot_certificate(tmp_path: Path) -> None:
    ca = init_authority(tmp_path / "fleet")
    made = issue(tmp_path / "fleet", "R1")
    assert _mode(ca.key) == 0o600 and _mode(made.key) == 0o600
    root = x509.load_pem_x509_certificate(ca.certificate.read_bytes())
    cert = x509.load_pem_x509_certificate(made.certificate.read_bytes())
    assert common_name(cert) == "R1"
    assert cert.subject.get_attributes_for_oid(NameOID.ORGANIZATIONAL_UNIT_NAME)[0].value == "robot"
    cert.verify_directly_issued_by(root)  # raises if the authority did not sign it
    assert root.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    assert not cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    assert isinstance(cert.public_key(), ec.EllipticCurvePublicKey)
    op = issue(tmp_path / "fleet", "alice", "operator")
    assert op.certificate == tmp_path / "fleet" / "operators" / "alice.pem"
    assert names(tmp_path / "fleet", "robot") == ["R1"]
    assert names(tmp_path / "fleet", "operator") == ["alice"]


def test_refusals(tmp_path: Path) -> None:
    d = tmp_path / "f"
    with pytest.raises(CertError, match="no such fleet directory"):
        issue(d, "R1")
    init_authority(d)
    with pytest.raises(CertError, match="exists"):
        init_authority(d)
    issue(d, "R1")
    before = (d / "robots" / "R1.pem").read_bytes()
    with pytest.raises(CertError, match="--force"):
        issue(d, "R1")
    assert (d / "robots" / "R1.pem").read_bytes() == before
    issue(d, "R1", force=True)
    assert (d / "robots" / "R1.pem").read_bytes() != before
    with pytest.raises(CertError, match="one identity"):
        issue(d, "R1", "operator")
    for bad in ("", "1R", "R-1", "R 1", "*", "R1/x", "a" * 65, "../R1", "R1\n"):
        with pytest.raises(CertError, match="name"):
            issue(d, bad)
    with pytest.raises(CertError, match="role"):
        issue(d, "R2", "admin")


def test_tls_files_checks(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    init_authority(a)
    init_authority(b)
    issue(a, "R1")
    issue(b, "R1")
    assert tls_files(a, "R1").certificate.endswith("R1.pem")
    with pytest.raises(CertError, match=r"no robots/R2\.pem"):
        tls_files(a, "R2")
    # R1's certificate of authority b in a's directory: refused
    (a / "robots" / "R1.pem").write_bytes((b / "robots" / "R1.pem").read_bytes())
    with pytest.raises(CertError, match="not issued by the fleet authority"):
        tls_files(a, "R1")
    # a certificate named R2 under R1's file name: refused
    issue(b, "R2")
    (b / "robots" / "R1.pem").write_bytes((b / "robots" / "R2.pem").read_bytes())
    with pytest.raises(CertError, match="common name is 'R2'"):
        tls_files(b, "R1")
    with pytest.raises(CertError, match=r"no ca\.pem"):
        tls_files(tmp_path, "R1")


def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "fleet"
    assert main(["certs", "init", str(d)]) == 0
    assert main(["certs", "robot", "R1", "R2", "--dir", str(d)]) == 0
    assert main(["certs", "operator", "alice", "--dir", str(d)]) == 0
    out = capsys.readouterr()
    keys = [p for p in d.rglob("*.key")]
    assert len(keys) == 4 and all(_mode(p) == 0o600 for p in keys)
    for p in keys:  # no key material in what was printed
        secret = p.read_text().splitlines()[1]
        assert secret not in out.out and secret not in out.err
    assert "PRIVATE KEY" not in out.out + out.err
    assert "CN=R1" in out.out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["certs", "robot", "R1", "--dir", "{d}/missing"], "no such fleet directory"),
        (["certs", "robot", "9x", "--dir", "{d}"], "robot name '9x'"),
        (["certs", "robot", "ok", "b-d", "--dir", "{d}"], "robot name 'b-d'"),
        (["certs", "operator", "R0", "--dir", "{d}"], "one identity"),
        (["certs", "robot", "R0", "--dir", "{d}"], "exists"),
        (["certs", "init", "{d}"], "exists"),
        (["certs", "init", "{d}/ca.pem"], "not a directory"),
    ],
)
def test_cli_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    init_authority(tmp_path)
    issue(tmp_path, "R0")
    capsys.readouterr()
    code = main([a.replace("{d}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "robots" / "ok.pem").exists()  # nothing written on a refusal


def test_unwritable_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    if os.geteuid() == 0:
        pytest.skip("root writes anywhere")
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        assert main(["certs", "init", str(d / "x")]) == 2
    finally:
        d.chmod(0o700)
