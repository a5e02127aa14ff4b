"""End-to-end authenticity of a transport's samples: what is signed, and who signs it.

A transport with an :class:`Authenticity` signs every sample it sends (a whole body, or each
part of a large one) and verifies every sample it receives *before anything else* — before the
body is even unpacked — against the key of the member its key expression names
(``grammps/<mission>/from/<sender>/<topic>``; for a re-request's reply, the sender asked for).
The signature travels in the sample's Zenoh *attachment*, so the body is the same bytes with or
without it and a plain (unsigned) fleet reads exactly what it read before.

What is signed (:func:`signed_bytes`) binds the body to its mission and topic, so a signed body
cannot be moved to another mission's keys, another topic or another robot's votes; the sender
and its ``(run, seq)`` are inside the body, so a replay is refused by the transport's
numbering. A router that forwards a sample (the ``ring`` topology, a relay chain) cannot
change a byte of it nor make one up in another member's name: per-member rights hold on every
topology, not only on direct links.

The implementation with the fleet's certificates is
:class:`grammps.security.signing.FleetAuthenticity`; this module holds only the protocol, so
the transport depends on no key format.
"""

from __future__ import annotations

from typing import Final, Protocol

__all__ = ["AUTH_DROPS", "Authenticity", "signed_bytes"]

#: the reasons a sample fails :meth:`Authenticity.check` (counted as ``auth:<reason>``)
AUTH_DROPS: Final = ("unsigned", "signer", "signature")

_PREFIX: Final = b"grammps-sig-v1\x00"


def signed_bytes(mission: str, topic: str, payload: bytes) -> bytes:
    """The bytes a signature covers: a version tag, the mission id, the topic and the sample.

    >>> signed_bytes("m", "pose", b"x")
    b'grammps-sig-v1\\x00m\\x00pose\\x00x'
    """
    return b"".join((_PREFIX, mission.encode(), b"\x00", topic.encode(), b"\x00", payload))


class Authenticity(Protocol):
    """Who a session signs as, and whose signatures it can check."""

    @property
    def name(self) -> str:
        """The member this session signs as ("" : it signs nothing, e.g. an observer)."""
        ...

    def sign(self, data: bytes) -> bytes:
        """The signature of ``data`` (:func:`signed_bytes`) with this member's key.

        Raises
        ------
        ValueError
            This session holds no signing key.
        """
        ...

    def check(self, signer: str, data: bytes, signature: bytes | None) -> str | None:
        """Why ``signature`` is not ``signer``'s over ``data`` (one of :data:`AUTH_DROPS`),
        or None when it is."""
        ...
