"""Every member signs what it publishes with its certificate's key; every member checks.

:class:`FleetAuthenticity` is the :class:`~grammps.intercom.auth.Authenticity` of a fleet
directory (:mod:`grammps.security.certs`): it signs with this member's private key (ECDSA P-256
over SHA-256, the key of its TLS certificate) and checks a sample against the public key of
the certificate of the member that the sample's key names. The certificates it checks against
are the robots' and the operators' in the directory (``robots/*.pem``, ``operators/*.pem``,
public files), each verified once, at start, to be signed by the fleet authority (``ca.pem``),
in its validity period, and named by its file (common name = file name). Observers sign
nothing (they publish nothing).

Keys never leave the process: the private key is read from its ``.key`` file (mode 0600) into
the ``cryptography`` package's key object and used only to sign.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable
from pathlib import Path
from typing import Final

from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes
from cryptography.hazmat.primitives.asymmetric import ec

from grammps.security.certs import (
    CA_CERT,
    ROLES,
    CertError,
    check_issued,
    identity_files,
    load_certificate,
    load_private_key,
)

__all__ = ["SIGNING_ROLES", "FleetAuthenticity", "fleet_authenticity"]

#: the roles whose members publish, hence sign (an observer publishes nothing)
SIGNING_ROLES: Final = ("robot", "operator")
#: the longest DER signature of P-256 (two 33-byte integers and their headers)
_MAX_SIGNATURE: Final = 72

_ALGORITHM: Final = ec.ECDSA(hashes.SHA256())


class FleetAuthenticity:
    """Signs as ``name`` with ``key``; checks against ``public_keys`` (member name -> key).

    Parameters
    ----------
    name
        The member this session signs as ("" with no ``key``: it signs nothing).
    key
        Its private key.
    public_keys
        The members whose signatures are accepted, by name.

    Examples
    --------
    >>> from cryptography.hazmat.primitives.asymmetric import ec
    >>> k = ec.generate_private_key(ec.SECP256R1())
    >>> auth = FleetAuthenticity("R1", k, {"R1": k.public_key()})
    >>> sig = auth.sign(b"hello")
    >>> auth.check("R1", b"hello", sig) is None, auth.check("R1", b"hellO", sig)
    (True, 'signature')
    >>> auth.check("R2", b"hello", sig), auth.check("R1", b"hello", None)
    ('signer', 'unsigned')
    """

    def __init__(
        self,
        name: str,
        key: ec.EllipticCurvePrivateKey | None,
        public_keys: dict[str, ec.EllipticCurvePublicKey],
    ) -> None:
        if (key is None) != (name == ""):
            raise ValueError("a signing member needs a name and a key, an observer neither")
        self._name = name
        self._key = key
        self._public = dict(public_keys)

    @property
    def name(self) -> str:
        """The member this session signs as ("": none)."""
        return self._name

    @property
    def members(self) -> frozenset[str]:
        """The members whose signatures are checked."""
        return frozenset(self._public)

    def sign(self, data: bytes) -> bytes:
        """The DER signature of ``data`` with this member's key."""
        if self._key is None:
            raise ValueError("this session holds no signing key (an observer publishes nothing)")
        return self._key.sign(data, _ALGORITHM)

    def check(self, signer: str, data: bytes, signature: bytes | None) -> str | None:
        """Why ``signature`` is not ``signer``'s over ``data`` (``unsigned``, ``signer``,
        ``signature``), or None when it is."""
        if not signature:
            return "unsigned"
        pk = self._public.get(signer)
        if pk is None:
            return "signer"
        if len(signature) > _MAX_SIGNATURE:
            return "signature"
        try:
            pk.verify(signature, data, _ALGORITHM)
        except (InvalidSignature, ValueError):
            return "signature"
        return None


def _checked_public_key(
    path: Path, ca: x509.Certificate, name: str, now: dt.datetime
) -> ec.EllipticCurvePublicKey:
    cert = check_issued(path, ca, name)
    if not cert.not_valid_before_utc <= now <= cert.not_valid_after_utc:
        raise CertError(f"{path}: not valid now (valid {cert.not_valid_before_utc:%Y-%m-%d} to "
                        f"{cert.not_valid_after_utc:%Y-%m-%d})")  # fmt: skip
    pk = cert.public_key()
    if not isinstance(pk, ec.EllipticCurvePublicKey):
        raise CertError(f"{path}: not an EC certificate made by `grammps certs`")
    return pk


def fleet_authenticity(
    directory: str | Path, name: str, role: str, robots: Iterable[str]
) -> FleetAuthenticity:
    """The :class:`FleetAuthenticity` of member ``name`` (of ``role``) in the fleet directory
    ``directory``, checking the signatures of every robot in ``robots`` and of the operators
    whose certificates the directory holds.

    Raises
    ------
    CertError
        The directory lacks a robot's certificate (every member's public certificate is needed
        to check its messages), a certificate is not the authority's or not valid now, or this
        member's key does not match its certificate.
    """
    d = Path(directory)
    if role not in ROLES:
        raise CertError(f"role {role!r}: one of {', '.join(ROLES)}")
    ca = load_certificate(d / CA_CERT)
    now = dt.datetime.now(dt.UTC)
    public: dict[str, ec.EllipticCurvePublicKey] = {}
    for r in robots:
        path = identity_files(d, r, "robot")[0]
        if not path.is_file():
            raise CertError(
                f"--secure {d}: no {path.relative_to(d)}: every robot's certificate (a public "
                f"file) is needed to check its signed messages; copy it from the fleet's "
                f"directory, or issue it with `grammps certs robot {r} --dir {d}`"
            )
        public[r] = _checked_public_key(path, ca, r, now)
    ops = d / ROLES["operator"]
    for path in sorted(ops.glob("*.pem")) if ops.is_dir() else ():
        public.setdefault(path.stem, _checked_public_key(path, ca, path.stem, now))
    if role not in SIGNING_ROLES:
        return FleetAuthenticity("", None, public)
    cert_path, key_path = identity_files(d, name, role)
    key = load_private_key(key_path)
    own = public.get(name) or _checked_public_key(cert_path, ca, name, now)
    if key.public_key().public_numbers() != own.public_numbers():
        raise CertError(f"{key_path}: not the key of {cert_path.name}")
    public[name] = own
    return FleetAuthenticity(name, key, public)
