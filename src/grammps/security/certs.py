"""A fleet's certificates: one authority, one certificate per robot and per operator.

A *fleet directory* holds:

* ``ca.pem`` — the fleet authority's self-signed certificate (every node trusts it);
* ``ca.key`` — its private key (only where certificates are issued; never on a robot);
* ``robots/<NAME>.pem`` and ``robots/<NAME>.key`` — a robot's certificate and key;
* ``operators/<NAME>.pem`` and ``operators/<NAME>.key`` — an operator's;
* ``observers/<NAME>.pem`` and ``observers/<NAME>.key`` — a listener's that publishes nothing
  (the recorder of ``grammps run --distributed --secure``).

A certificate's subject common name is the robot's or the operator's name: that is the
identity Zenoh's access control matches (``cert_common_names``). So a name is one identity:
a robot and an operator may not share one in a directory. Keys are ECDSA P-256, written
PKCS#8 PEM, unencrypted (Zenoh reads them at start), with mode ``0600``; nothing here prints
or logs a key. An existing file is never overwritten unless ``force`` is given.
"""

from __future__ import annotations

import datetime as dt
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from grammps.errors import InputError

__all__ = [
    "CA_CERT",
    "CA_KEY",
    "ROLES",
    "CertError",
    "Issued",
    "check_issued",
    "check_name",
    "common_name",
    "identity_files",
    "init_authority",
    "issue",
    "load_certificate",
    "load_private_key",
    "names",
]

#: the authority's certificate and key, in a fleet directory
CA_CERT: Final = "ca.pem"
CA_KEY: Final = "ca.key"
#: the roles a certificate is issued for, and the sub-folder of each
ROLES: Final = {"robot": "robots", "operator": "operators", "observer": "observers"}

#: a robot's (or operator's) name: the scenario's name rule, 1-64 characters
_NAME_RE: Final = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")
_AUTHORITY_DAYS: Final = 3650
_LEAF_DAYS: Final = 825


class CertError(InputError):
    """A fleet directory or a name that cannot be used (bad input: exit status 2)."""


@dataclass(frozen=True)
class Issued:
    """What was written: the certificate and the key (paths, never the key itself)."""

    name: str
    role: str
    certificate: Path
    key: Path


def check_name(name: str, role: str = "robot") -> str:
    """``name`` if it is a valid robot/operator name, else :class:`CertError`.

    >>> check_name("R1")
    'R1'
    """
    if not isinstance(name, str) or not _NAME_RE.match(name):
        shown = repr(name)[:70]
        raise CertError(
            f"{role} name {shown}: 1-64 letters, digits and _, not starting with a digit"
        )
    return name


def _folder(directory: str | Path, *, must_exist: bool = True) -> Path:
    d = Path(directory)
    if must_exist and not d.is_dir():
        raise CertError(f"{d}: no such fleet directory (make one with `grammps certs init {d}`)")
    return d


def _write(path: Path, data: bytes, *, private: bool, force: bool) -> None:
    """Write ``data`` to ``path`` (``0600`` when ``private``), atomically; refuse to
    overwrite unless ``force``."""
    if path.exists() and not force:
        raise CertError(f"{path} exists (use --force to replace it)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise CertError(f"{path}: cannot write it ({exc.strerror or exc})") from None
    try:
        os.fchmod(fd, 0o600 if private else 0o644)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )


def _now() -> dt.datetime:
    return dt.datetime.now(dt.UTC).replace(microsecond=0)


def init_authority(
    directory: str | Path, *, fleet: str = "grammps fleet", force: bool = False
) -> Issued:
    """Make a fleet authority in ``directory`` (created if missing): ``ca.key`` and ``ca.pem``.

    Raises
    ------
    CertError
        ``ca.pem`` or ``ca.key`` exists and ``force`` is not given; ``directory`` is a file.
    """
    d = Path(directory)
    if d.exists() and not d.is_dir():
        raise CertError(f"{d}: not a directory")
    for f in (CA_CERT, CA_KEY):
        if (d / f).exists() and not force:
            raise CertError(f"{d / f} exists (use --force to replace the authority)")
    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name(
        [
            x509.NameAttribute(NameOID.ORGANIZATION_NAME, fleet[:64] or "grammps fleet"),
            x509.NameAttribute(NameOID.COMMON_NAME, "grammps fleet authority"),
        ]
    )
    now = _now()
    cert = (
        x509.CertificateBuilder()
        .subject_name(subject)
        .issuer_name(subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=_AUTHORITY_DAYS))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                key_cert_sign=True,
                crl_sign=True,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CertError(f"{d}: cannot make it ({exc.strerror or exc})") from None
    _write(d / CA_KEY, _key_pem(key), private=True, force=force)
    _write(d / CA_CERT, cert.public_bytes(serialization.Encoding.PEM), private=False, force=force)
    return Issued("grammps fleet authority", "authority", d / CA_CERT, d / CA_KEY)


def load_certificate(path: str | Path) -> x509.Certificate:
    """The certificate in the PEM file ``path`` (:class:`CertError` if it is not one)."""
    p = Path(path)
    try:
        return x509.load_pem_x509_certificate(p.read_bytes())
    except OSError as exc:
        raise CertError(f"{p}: cannot read it ({exc.strerror})") from None
    except ValueError:
        raise CertError(f"{p}: not a PEM certificate") from None


def _load_authority(d: Path) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    cert_path, key_path = d / CA_CERT, d / CA_KEY
    if not key_path.is_file():
        raise CertError(
            f"{d}: no fleet authority key ({CA_KEY}); make one with `grammps certs init {d}`"
        )
    return load_certificate(cert_path), load_private_key(key_path, "grammps certs init")


def load_private_key(path: Path, made_by: str = "grammps certs") -> ec.EllipticCurvePrivateKey:
    """The EC private key in the PEM file ``path`` (:class:`CertError` if it is not one that
    ``made_by`` writes)."""
    try:
        key = serialization.load_pem_private_key(path.read_bytes(), password=None)
    except OSError as exc:
        raise CertError(f"{path}: cannot read it ({exc.strerror})") from None
    except (ValueError, TypeError):
        raise CertError(f"{path}: not an unencrypted PEM private key") from None
    if not isinstance(key, ec.EllipticCurvePrivateKey):
        raise CertError(f"{path}: not an EC key made by `{made_by}`")
    return key


def common_name(cert: x509.Certificate) -> str:
    """The subject common name of ``cert`` ("" when it has none)."""
    attrs = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    return str(attrs[0].value) if attrs else ""


def check_issued(
    path: Path, ca: x509.Certificate, name: str, authority: str = ""
) -> x509.Certificate:
    """The certificate in ``path``, checked to be ``name``'s (its common name) and signed by
    ``ca`` (:class:`CertError` naming the file otherwise; ``authority``: how the message names
    the authority's file, if at all)."""
    cert = load_certificate(path)
    if common_name(cert) != name:
        raise CertError(f"{path}: its common name is {common_name(cert)!r}, not {name!r}")
    try:
        cert.verify_directly_issued_by(ca)
    except (ValueError, TypeError, InvalidSignature):
        where = f" {authority}" if authority else ""
        raise CertError(f"{path}: not issued by the fleet authority{where}") from None
    return cert


def names(directory: str | Path, role: str) -> list[str]:
    """The names that have a certificate of ``role`` in ``directory`` (sorted)."""
    sub = Path(directory) / ROLES[role]
    if not sub.is_dir():
        return []
    return sorted(p.stem for p in sub.glob("*.pem") if _NAME_RE.match(p.stem))


def identity_files(directory: str | Path, name: str, role: str = "robot") -> tuple[Path, Path]:
    """The certificate and key paths of ``name`` in a fleet directory (they may not exist)."""
    if role not in ROLES:
        raise CertError(f"role {role!r}: one of {', '.join(ROLES)}")
    sub = Path(directory) / ROLES[role]
    return sub / f"{name}.pem", sub / f"{name}.key"


def issue(directory: str | Path, name: str, role: str = "robot", *, force: bool = False) -> Issued:
    """Issue ``name`` a certificate of ``role`` (``robot``, ``operator`` or ``observer``),
    signed by the fleet authority of ``directory``; its common name is ``name``.

    Raises
    ------
    CertError
        No such directory or authority; a bad name; ``name`` has a certificate of the other
        role (the common name is the identity: it must be unique); the files exist and
        ``force`` is not given.
    """
    if role not in ROLES:
        raise CertError(f"role {role!r}: one of {', '.join(ROLES)}")
    check_name(name, role)
    d = _folder(directory)
    for other in ROLES:
        if other != role and identity_files(d, name, other)[0].exists():
            article = "an" if other[0] in "aeiou" else "a"
            raise CertError(
                f"{name} already has {article} {other} certificate in {d}: a name is one "
                f"identity (the certificate's common name), pick another"
            )
    cert_path, key_path = identity_files(d, name, role)
    for p in (cert_path, key_path):
        if p.exists() and not force:
            raise CertError(f"{p} exists (use --force to re-issue it)")
    ca_cert, ca_key = _load_authority(d)
    key = ec.generate_private_key(ec.SECP256R1())
    now = _now()
    usage = [ExtendedKeyUsageOID.CLIENT_AUTH, ExtendedKeyUsageOID.SERVER_AUTH]
    cert = (
        x509.CertificateBuilder()
        .subject_name(
            x509.Name(
                [
                    x509.NameAttribute(NameOID.ORGANIZATIONAL_UNIT_NAME, role),
                    x509.NameAttribute(NameOID.COMMON_NAME, name),
                ]
            )
        )
        .issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(min(now + dt.timedelta(days=_LEAF_DAYS), ca_cert.not_valid_after_utc))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=True,
                key_cert_sign=False,
                crl_sign=False,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(x509.ExtendedKeyUsage(usage), critical=False)
        .add_extension(x509.SubjectAlternativeName([x509.DNSName(name.lower())]), critical=False)
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()),
            critical=False,
        )
        .sign(ca_key, hashes.SHA256())
    )
    _write(key_path, _key_pem(key), private=True, force=force)
    _write(cert_path, cert.public_bytes(serialization.Encoding.PEM), private=False, force=force)
    return Issued(name, role, cert_path, key_path)
