"""The Zenoh transport: :class:`~grammps.intercom.transport.Transport` between processes.

:class:`ZenohTransport` carries messages on an Eclipse Zenoh session with explicit endpoints and
scouting off (:class:`ZenohParams`). Bodies are :mod:`grammps.intercom.wire` envelopes on the
keys ``grammps/<mission>/<topic>``. It keeps the protocol's semantics — every subscriber of a
topic gets each message once, in publication order per publisher, and only inside
:meth:`ZenohTransport.deliver` — with these network rules:

* Zenoh calls back on its own threads; the callbacks only decode, check and queue (under one
  lock). Handlers, liveliness callbacks and re-requests all run inside ``deliver()``.
* A body that fails :func:`~grammps.intercom.wire.decode` (or carries a type the topic does not
  allow) is dropped with one warning naming the sender and the reason, and counted; it changes
  no state.
* *Latest-wins* topics (``pose``, ``votes/<robot>``: :attr:`ZenohParams.latest_topics`) keep at
  most :attr:`ZenohParams.latest_capacity` queued messages per sender, dropping the oldest, and
  drop a message older than one already delivered.
* Every other topic is *reliable* (map changes, arrivals, assignments, arcs): nothing is dropped
  for being old or many until :attr:`ZenohParams.reliable_capacity` messages wait (then the
  newest is dropped and counted, and recovered like a lost one). Each stream (sender, topic) is
  numbered; a gap in ``seq`` holds later messages back for at most
  :attr:`ZenohParams.reorder_timeout` seconds while the missing ones are asked for with a
  Zenoh query (:meth:`ZenohTransport.request`) on ``grammps/<mission>/history/<sender>/<topic>``.
  Every node answers such queries from a bounded history of the reliable messages it sent or
  received. A missing message that comes after its successors were released is delivered late
  (and counted); one still missing after :attr:`ZenohParams.request_attempts` requests is given
  up (counted).
* A sender's ``run`` (its session's start, in ns) renumbers it: a larger run restarts its
  streams, messages of a smaller one are dropped.

Liveliness: :meth:`ZenohTransport.declare_alive` holds the token ``grammps/<mission>/alive/
<robot>``; :meth:`ZenohTransport.watch_alive` calls back (inside ``deliver()``) when a token
appears or disappears (closed session, or lease expired).
"""

from __future__ import annotations

import heapq
import logging
import math
import re
import threading
import time
from collections import OrderedDict, defaultdict, deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Final

import msgpack  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt
import zenoh

from grammps.errors import InputError
from grammps.intercom.auth import Authenticity, signed_bytes
from grammps.intercom.messages import Message, Part
from grammps.intercom.transport import Handler
from grammps.intercom.wire import (
    MAX_BODY_BYTES,
    MAX_SEQ,
    Envelope,
    GapTracker,
    SeqVerdict,
    WireError,
    alive_key,
    alive_pattern,
    check_mission_id,
    check_name,
    check_topic,
    check_topic_message,
    decode,
    encode,
    history_key,
    history_pattern,
    parse_key,
    topic_key,
    topic_pattern,
)

__all__ = [
    "KEEP_ALIVES_PER_LEASE",
    "LATEST_TOPICS",
    "LINK_LEASE_FRACTION",
    "PART_LIMIT",
    "AliveCallback",
    "TlsFiles",
    "TransportConfigError",
    "TransportError",
    "ZenohParams",
    "ZenohTransport",
    "cut_body",
    "link_lease_ms",
    "zenoh_config",
]

_log = logging.getLogger(__name__)

#: topics (first chunk) whose messages may be dropped under load: the latest wins
LATEST_TOPICS: Final = ("pose", "votes")
#: Zenoh's link lease as a fraction of :attr:`ZenohParams.lease_ms` (the rest is margin)
LINK_LEASE_FRACTION: Final = 0.85
#: keep-alives a session sends per Zenoh link lease
KEEP_ALIVES_PER_LEASE: Final = 4
#: the largest :attr:`ZenohParams.part_bytes`: a low-latency link carries a sample of about
#: 48 KB at most (one batch), key and envelope included
PART_LIMIT: Final = 40 << 10
#: a liveliness callback: called with the robot's name
AliveCallback = Callable[[str], None]

_ENDPOINT_RE: Final = re.compile(r"[a-z][a-z0-9-]*/\S+\Z")
_MODES: Final = ("peer", "client", "router")


class TransportConfigError(InputError, ValueError):
    """Bad transport parameters (a mission id, an endpoint, a bound): bad input."""


class TransportError(RuntimeError):
    """The Zenoh session could not be opened (an endpoint in use or unreachable)."""


@dataclass(frozen=True)
class TlsFiles:
    """A session's TLS identity: PEM files (paths), for mutually authenticated links.

    Parameters
    ----------
    ca
        The fleet authority's certificate: the only one trusted.
    certificate, key
        This session's certificate (its common name is the member's name: what access
        control matches) and private key, used both to listen and to connect.
    """

    ca: str
    certificate: str
    key: str


@dataclass(frozen=True)
class ZenohParams:
    """How a :class:`ZenohTransport` connects and how much it holds.

    Parameters
    ----------
    mission
        The mission id: every key is under ``grammps/<mission>/``; transports of different
        missions on one network never see each other's messages.
    listen, connect
        Zenoh endpoints (``tcp/127.0.0.1:7447``) to listen on and to connect to. Nothing else:
        multicast and gossip scouting are off, and with no ``listen`` the session accepts no
        connection.
    mode
        The Zenoh mode: ``peer`` (default), ``client`` or ``router``.
    lease_ms
        The lease: a peer silent this long (killed, hung, link lost) is gone, and so are its
        liveliness tokens, at every other session. Zenoh's own link lease is set to
        :data:`LINK_LEASE_FRACTION` of it (:func:`link_lease_ms`): Zenoh closes a link within
        its lease of the last keep-alive, and the rest is left for the token's drop to reach
        the other sessions, so the drop arrives within ``lease_ms`` of the hang.
    max_body_bytes
        The size limit of a body, sent or received.
    latest_topics
        Topics (first chunk) where the latest message wins.
    latest_capacity
        Queued messages kept per (latest-wins topic, sender) between two ``deliver()``.
    reliable_capacity
        Queued reliable messages before new ones are dropped (and later re-requested).
    history_per_stream, history_bytes
        The history kept to answer re-requests: messages per (sender, topic), bytes in all.
    reorder_timeout
        Seconds a gap holds back a stream's later messages.
    request_interval
        Seconds from seeing a gap to the first re-request; each retry waits twice as long.
    request_attempts
        Re-requests of a gap before it is given up.
    request_timeout
        Seconds a re-request waits for replies.
    max_request_span
        The most seqs one re-request asks for (larger gaps are asked for from their newest
        end).
    max_reply_bytes
        The most body bytes this node sends in answer to one re-request (the oldest asked for
        first; the requester asks again for the rest).
    max_streams
        Distinct (sender, topic) streams followed; messages of further ones are dropped.
    latency_window
        Latency samples kept per topic for the statistics.
    low_latency
        Zenoh's low-latency links (``transport/unicast/lowlatency``, with ``qos`` off): a
        sample is written to the socket by the thread that publishes it, with no queue and no
        batching thread in between (on loopback under the five-robot scenario this halves the
        p99 latency). Such a link carries a sample only whole, in one batch: bodies larger
        than ``part_bytes`` are sent as :class:`~grammps.intercom.messages.Part` messages and
        joined again on arrival. A link to a session without it (an external robot on Zenoh's
        defaults) falls back to Zenoh's ordinary links, and parts still arrive whole.
    part_bytes
        The largest body sent as one sample; larger ones go in parts of this size.
    max_assemblies
        Bodies being joined from parts at once; the oldest is dropped beyond
        (``part-evicted``).
    tls
        With TLS files, every link is TLS with mutual authentication (``enable_mtls``):
        every endpoint must be ``tls/...``, and a session without a certificate of the same
        authority cannot link. The peer's host name is not checked (fleet addresses change);
        the certificate's authority and common name are.
    access_control
        Zenoh's ``access_control`` section as JSON text (``""``: none), e.g. from
        :func:`grammps.security.acl.access_control_json`; it needs ``tls`` (it matches
        certificate common names).
    auth
        End-to-end authenticity (:mod:`grammps.intercom.auth`): every sample sent is signed
        as :attr:`~grammps.intercom.auth.Authenticity.name` (a message under another sender
        is not sent: ``send:auth``), and every sample received is checked against the key of
        the member its key names before it is unpacked (dropped as ``auth:unsigned``,
        ``auth:signer`` or ``auth:signature``). None: nothing is signed or checked.
    presence
        Seconds (0: off; needs ``auth``): a robot counts as alive only while its token is and
        something it signed arrived within this time (or its token appeared within it).
        Liveliness tokens carry nothing that can be signed: where a router forwards the
        others' tokens (the ring), one could hold another robot's token and keep a dead
        robot looking alive; its signed messages it cannot make up. A node publishes at least
        a pose a second.
    """

    mission: str
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    mode: str = "peer"
    lease_ms: int = 10_000
    max_body_bytes: int = MAX_BODY_BYTES
    latest_topics: tuple[str, ...] = LATEST_TOPICS
    latest_capacity: int = 8
    reliable_capacity: int = 100_000
    history_per_stream: int = 4096
    history_bytes: int = 64 << 20
    reorder_timeout: float = 1.0
    request_interval: float = 0.2
    request_attempts: int = 6
    request_timeout: float = 2.0
    max_request_span: int = 4096
    max_reply_bytes: int = 8 << 20
    max_streams: int = 4096
    latency_window: int = 2048
    low_latency: bool = True
    part_bytes: int = 32 << 10
    max_assemblies: int = 64
    tls: TlsFiles | None = None
    access_control: str = ""
    auth: Authenticity | None = None
    presence: float = 0.0

    def __post_init__(self) -> None:
        def bad(text: str) -> TransportConfigError:
            return TransportConfigError(f"Zenoh transport: {text}")

        try:
            check_mission_id(self.mission)
        except WireError as exc:
            raise bad(f"mission: {exc.detail}") from None
        for name in ("listen", "connect"):
            eps = getattr(self, name)
            if not isinstance(eps, tuple) or not all(isinstance(e, str) for e in eps):
                raise bad(f"{name} must be a tuple of endpoint strings")
            for e in eps:
                if len(e) > 512 or not _ENDPOINT_RE.match(e):
                    raise bad(
                        f"{name}: {e[:60]!r} is not a Zenoh endpoint (like tcp/127.0.0.1:7447)"
                    )
        if self.mode not in _MODES:
            raise bad(f"mode must be one of {', '.join(_MODES)}, not {self.mode!r}")
        for name, lo, hi in (
            ("lease_ms", 100, 3_600_000),
            ("max_body_bytes", 64, 64 << 20),
            ("latest_capacity", 1, 1 << 20),
            ("reliable_capacity", 1, 1 << 24),
            ("history_per_stream", 0, 1 << 24),
            ("history_bytes", 0, 1 << 34),
            ("request_attempts", 0, 1000),
            ("max_request_span", 1, 1 << 20),
            ("max_reply_bytes", 1, 1 << 34),
            ("max_streams", 1, 1 << 20),
            ("latency_window", 1, 1 << 20),
            ("part_bytes", 1024, PART_LIMIT),
            ("max_assemblies", 1, 1 << 16),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise bad(f"{name} must be a whole number in [{lo}, {hi}], got {v!r}")
        for name in ("reorder_timeout", "request_interval", "request_timeout"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0 <= v <= 3600:
                raise bad(f"{name} must be a number of seconds in [0, 3600], got {v!r}")
        for t in self.latest_topics:
            try:
                check_topic(t)
            except WireError as exc:
                raise bad(f"latest_topics: {exc.detail}") from None
        if not isinstance(self.low_latency, bool):
            raise bad(f"low_latency must be true or false, got {self.low_latency!r}")
        if self.tls is not None:
            plain = [e for e in (*self.listen, *self.connect) if not e.startswith("tls/")]
            if plain:
                raise bad(f"with TLS every endpoint must be tls/..., not {plain[0][:60]!r}")
        v = self.presence
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0 <= v <= 3600:
            raise bad(f"presence must be a number of seconds in [0, 3600], got {v!r}")
        if v and self.auth is None:
            raise bad("presence needs auth (only signed messages prove a robot is there)")
        if self.access_control and self.tls is None:
            raise bad("access control needs TLS (it matches certificate common names)")


def link_lease_ms(lease_ms: int) -> int:
    """Zenoh's link lease for a lease of ``lease_ms`` (:data:`LINK_LEASE_FRACTION` of it).

    >>> link_lease_ms(1000)
    850
    """
    return max(50, int(lease_ms * LINK_LEASE_FRACTION))


def zenoh_config(params: ZenohParams) -> zenoh.Config:
    """The Zenoh configuration of ``params``: mode, explicit endpoints, scouting off, lease.

    Sets ``mode``, ``listen/endpoints``, ``connect/endpoints``,
    ``scouting/multicast/enabled = false``, ``scouting/gossip/enabled = false``,
    ``transport/link/tx/lease`` (:func:`link_lease_ms`) and ``transport/link/tx/keep_alive``
    (:data:`KEEP_ALIVES_PER_LEASE`); with :attr:`ZenohParams.low_latency`,
    ``transport/unicast/lowlatency = true`` and ``transport/unicast/qos/enabled = false``;
    with :attr:`ZenohParams.tls`, ``transport/link/tls`` (the authority, the certificate and
    key to listen and to connect with, ``enable_mtls``, ``verify_name_on_connect = false``);
    with :attr:`ZenohParams.access_control`, ``access_control``.
    """
    import json

    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(params.mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps(list(params.listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(params.connect)))
    cfg.insert_json5("transport/link/tx/lease", str(link_lease_ms(params.lease_ms)))
    cfg.insert_json5("transport/link/tx/keep_alive", str(KEEP_ALIVES_PER_LEASE))
    if params.low_latency:
        cfg.insert_json5("transport/unicast/lowlatency", "true")
        cfg.insert_json5("transport/unicast/qos/enabled", "false")
    if params.tls is not None:
        tls = params.tls
        cfg.insert_json5(
            "transport/link/tls",
            json.dumps(
                {
                    "root_ca_certificate": tls.ca,
                    "listen_private_key": tls.key,
                    "listen_certificate": tls.certificate,
                    "connect_private_key": tls.key,
                    "connect_certificate": tls.certificate,
                    "enable_mtls": True,
                    "verify_name_on_connect": False,
                }
            ),
        )
    if params.access_control:
        cfg.insert_json5("access_control", params.access_control)
    return cfg


# ----------------------------------------------------------------------------- internals


@dataclass
class _Item:
    """One thing for ``deliver()``: a checked message, or a liveliness event."""

    order: int
    topic: str
    env: Envelope | None = None
    body: bytes = b""
    recovered: bool = False
    event: str = ""  # "appear" / "disappear" for liveliness
    robot: str = ""
    wall: float = 0.0  # when a liveliness event arrived (UNIX seconds)
    arrived: float = 0.0  # when the body reached this process (UNIX seconds)
    own: bool = False  # this session's own publication (no latency sample)
    signature: bytes | None = None  # what the body came with (kept for re-requests)

    def __lt__(self, other: _Item) -> bool:
        return self.order < other.order


@dataclass
class _Stream:
    """What ``deliver()`` knows of one (sender, topic)."""

    run: int
    latest: bool
    last: int = 0  # latest-wins: the newest seq delivered
    tracker: GapTracker = field(default_factory=GapTracker)
    next_release: int = 1  # reliable: the next seq in order
    held: dict[int, Envelope] = field(default_factory=dict)
    held_since: float = 0.0
    next_request: float = 0.0
    attempts: int = 0


@dataclass
class _History:
    run: int
    #: seq -> (body, the signature it arrived with: None for this session's own or one
    #: joined from parts)
    bodies: OrderedDict[int, tuple[bytes, bytes | None]] = field(default_factory=OrderedDict)


@dataclass
class _Assembly:
    """The parts of one body so far: how many it has, their bytes held, by index."""

    count: int
    held: int = 0
    parts: dict[int, Part] = field(default_factory=dict)


#: the whole session's latency histogram: bins of 10 µs up to 0.5 s (the last bin holds
#: everything later); a percentile read from it is exact to one bin
LATENCY_BIN: Final = 1e-5
LATENCY_BINS: Final = 50_000


def _hist_percentiles(
    hist: npt.NDArray[np.int64], count: int, qs: tuple[float, ...]
) -> list[float]:
    """The upper edges (seconds) of the bins holding the quantiles ``qs`` of ``count``
    samples (one pass, numpy: the histogram has :data:`LATENCY_BINS` bins)."""
    cum = np.cumsum(hist)
    ranks = [max(1, math.ceil(q * count)) for q in qs]
    return [float(i + 1) * LATENCY_BIN for i in np.searchsorted(cum, ranks).tolist()]


def cut_body(body: bytes, size: int) -> list[bytes]:
    """``body`` as the samples that carry it: itself when at most ``size`` bytes, else its
    parts of ``size`` bytes (each a :class:`~grammps.intercom.messages.Part` with the whole
    body's envelope: sender, time, seq, run, stamp). ``body`` is one :func:`encode` made."""
    if len(body) <= size:
        return [body]
    head = msgpack.unpackb(body)  # a body encode() made: no checks needed
    count = -(-len(body) // size)
    return [
        encode(
            Part(head["sender"], head["time"], index=i, count=count,
                 data=body[i * size : (i + 1) * size]),
            seq=head["seq"],
            run=head.get("run", 0),
            stamp=head.get("stamp"),
            max_bytes=size + 1024,
        )
        for i in range(count)
    ]  # fmt: skip


def _percentile(sorted_values: list[float], q: float) -> float:
    if not sorted_values:
        return float("nan")
    i = min(len(sorted_values) - 1, max(0, round(q * (len(sorted_values) - 1))))
    return sorted_values[i]


class ZenohTransport:
    """The :class:`~grammps.intercom.transport.Transport` protocol over a Zenoh session.

    ``__init__`` does no I/O; :meth:`setup` opens the session, :meth:`shutdown` closes it.
    See the module docstring for the delivery rules.

    Parameters
    ----------
    params
        Endpoints, mission id and bounds.

    Examples
    --------
    >>> t = ZenohTransport(ZenohParams("demo", listen=("tcp/127.0.0.1:0",)))
    >>> t.stats()["sent"]
    {}
    """

    def __init__(self, params: ZenohParams) -> None:
        self.params = params
        self._session: zenoh.Session | None = None
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._subs: dict[str, list[Handler]] = {}
        self._zsubs: dict[str, Any] = {}
        self._publishers: dict[tuple[str, str], Any] = {}
        self._queryable: Any = None
        self._tokens: dict[str, Any] = {}
        self._watchers: list[tuple[AliveCallback, AliveCallback]] = []
        self._alive_sub: Any = None
        self._alive: set[str] = set()
        # presence (ZenohParams.presence): tokens seen, when each appeared, when each robot's
        # last signed message arrived (monotonic seconds)
        self._tokens_up: set[str] = set()
        self._token_at: dict[str, float] = {}
        self._heard: dict[str, float] = {}
        self._changed_at: dict[str, float] = {}
        self._run = 0
        self._seq: dict[tuple[str, str], int] = {}
        # inbox (shared with zenoh threads, under _lock)
        self._order = 0
        self._reliable: deque[_Item] = deque()
        self._latest: dict[tuple[str, str], deque[_Item]] = {}
        self._events: deque[_Item] = deque()
        # deliver()'s own state (main thread)
        self._backlog: deque[_Item] = deque()
        self._streams: dict[tuple[str, str], _Stream] = {}
        self._holding: set[tuple[str, str]] = set()
        self._gappy: set[tuple[str, str]] = set()
        # history (under _lock: queries are answered on zenoh threads)
        self._history: dict[tuple[str, str], _History] = {}
        self._history_size = 0
        # statistics (under _lock)
        self._sent: dict[str, list[int]] = defaultdict(lambda: [0, 0])
        self._received: dict[str, list[int]] = defaultdict(lambda: [0, 0])
        self._drops: dict[str, int] = defaultdict(int)
        self._latency: dict[str, deque[float]] = {}
        # bodies as Zenoh's threads took them in: (topic, body, arrival, key's sender,
        # signature)
        self._raw: list[tuple[str, bytes, float, str, bytes | None]] = []
        self._absorbing = threading.Lock()  # one _absorb() at a time, in order
        # parts of bodies being joined, oldest first (under _lock)
        self._assemblies: OrderedDict[tuple[str, str, int, int], _Assembly] = OrderedDict()
        # every arrival of the session, all topics
        self._lat_hist = np.zeros(LATENCY_BINS, dtype=np.int64)
        self._lat_count = 0
        self._lat_max = 0.0
        self._counts: dict[str, int] = defaultdict(int)
        self.sent = 0
        self.delivered = 0

    # ------------------------------------------------------------------ lifecycle

    @property
    def is_open(self) -> bool:
        """Whether the session is open."""
        return self._session is not None

    @property
    def run(self) -> int:
        """This session's run number (its start in ns; 0 before :meth:`setup`)."""
        return self._run

    def peers(self) -> list[str]:
        """The Zenoh ids of the peers and routers this session is connected to now."""
        session = self._session
        if session is None:
            return []
        info = session.info
        return [str(z) for z in (*info.peers_zid(), *info.routers_zid())]

    def setup(self) -> None:
        """Open the Zenoh session and declare what was subscribed, watched or held so far.

        Raises
        ------
        TransportError
            When Zenoh refuses the configuration (an endpoint in use, malformed).
        """
        if self._session is not None:
            return
        self._run = max(time.time_ns(), self._run + 1)
        self._seq.clear()
        try:
            session = zenoh.open(zenoh_config(self.params))
        except zenoh.ZError as exc:
            raise TransportError(
                f"Zenoh transport: cannot open a session listening on "
                f"{list(self.params.listen)} and connecting to {list(self.params.connect)}: "
                f"{str(exc).split(' at ')[0]}"
            ) from None
        self._session = session
        self._queryable = session.declare_queryable(
            history_pattern(self.params.mission), self._on_query
        )
        for topic in self._subs:
            self._declare_subscriber(topic)
        for robot in list(self._tokens):
            self._tokens[robot] = session.liveliness().declare_token(
                alive_key(self.params.mission, robot)
            )
        if self._watchers:
            self._declare_alive_watch()

    def shutdown(self) -> None:
        """Close the session (its liveliness tokens go with it); later publications are
        dropped and counted as ``closed``; pending messages are dropped."""
        session, self._session = self._session, None
        if session is not None:
            session.close()  # type: ignore[no-untyped-call]
        self._zsubs.clear()
        self._publishers.clear()
        self._queryable = None
        self._alive_sub = None
        self._tokens = dict.fromkeys(self._tokens)
        with self._lock:
            self._reliable.clear()
            self._latest.clear()
            self._events.clear()
        self._backlog.clear()
        with self._lock:
            self._assemblies.clear()
            self._raw.clear()
        self._holding.clear()
        self._gappy.clear()
        self._streams.clear()
        self._alive.clear()
        self._tokens_up.clear()

    # ------------------------------------------------------------------ publish / subscribe

    def _is_latest(self, topic: str) -> bool:
        return topic.partition("/")[0] in self.params.latest_topics

    def publish(self, topic: str, message: Message) -> None:
        """Send ``message`` on ``topic`` (numbered per sender and topic, stamped).

        A message that would fail a receiver's checks is not sent: it is logged and counted
        as ``send:<code>``. A bad topic raises :class:`~grammps.intercom.wire.WireError`.
        """
        check_topic(topic)
        check_topic_message(topic, message)
        session = self._session
        if session is None:
            with self._lock:
                self._drops["closed"] += 1
            return
        key = (message.sender, topic)
        seq = self._seq.get(key, 0) + 1
        try:
            body = encode(
                message,
                seq=seq,
                run=self._run,
                stamp=time.time(),
                max_bytes=self.params.max_body_bytes,
            )
            samples = self._cut(body)
            signatures = self._sign(message.sender, topic, samples)
        except WireError as exc:
            _log.error(
                "not sending a %s from %s on %s: %s",
                message.type_name,
                message.sender,
                topic,
                exc.reason,
            )
            with self._lock:
                self._drops[f"send:{exc.code}"] += 1
            return
        self._seq[key] = seq
        self._heard[message.sender] = time.monotonic()
        latest = self._is_latest(topic)
        if not latest:
            with self._lock:
                self._remember(key, self._run, seq, body)
        pub = self._publishers.get(key)
        if pub is None:
            pub = session.declare_publisher(
                topic_key(self.params.mission, topic, message.sender),
                congestion_control=(
                    zenoh.CongestionControl.DROP if latest else zenoh.CongestionControl.BLOCK
                ),
                reliability=zenoh.Reliability.RELIABLE,
                # this session's own subscribers get the body below, not through Zenoh: a
                # local delivery inside put() would take the interpreter lock on the way out
                allowed_destination=zenoh.Locality.REMOTE,
            )
            self._publishers[key] = pub
        for sample, signature in zip(samples, signatures, strict=True):
            pub.put(sample, attachment=signature)
        if topic in self._subs:
            # as if it had arrived (checked, numbered, queued), but not a latency sample: it
            # never crossed a link
            self._arrive(topic, body, recovered=False, keyed=message.sender, own=True)
        with self._lock:
            s = self._sent[topic]
            s[0] += 1
            s[1] += sum(len(b) for b in samples)
        self.sent += 1

    def _sign(self, sender: str, topic: str, samples: list[bytes]) -> list[bytes | None]:
        """The attachment of each sample: its signature (None for each without
        :attr:`ZenohParams.auth`)."""
        auth = self.params.auth
        if auth is None:
            return [None] * len(samples)
        if sender != auth.name:
            signer = auth.name or "nobody"
            raise WireError("auth", f"this session signs as {signer}, not as {sender}")
        mission = self.params.mission
        return [auth.sign(signed_bytes(mission, topic, s)) for s in samples]

    def _cut(self, body: bytes) -> list[bytes]:
        """``body`` as the samples that carry it (:func:`cut_body` at
        :attr:`ZenohParams.part_bytes`)."""
        return cut_body(body, self.params.part_bytes)

    def subscribe(self, topic: str, handler: Handler) -> None:
        """Call ``handler`` (inside :meth:`deliver`) with every message later received on
        ``topic``, this session's own publications included."""
        check_topic(topic)
        first = topic not in self._subs
        self._subs.setdefault(topic, []).append(handler)
        if first and self._session is not None:
            self._declare_subscriber(topic)

    def _declare_subscriber(self, topic: str) -> None:
        assert self._session is not None

        def on_sample(sample: zenoh.Sample) -> None:
            self._on_sample(topic, sample)

        self._zsubs[topic] = self._session.declare_subscriber(
            topic_pattern(self.params.mission, topic), on_sample
        )

    # ------------------------------------------------------------------ zenoh threads

    def _on_sample(self, topic: str, sample: zenoh.Sample) -> None:
        if sample.kind != zenoh.SampleKind.PUT:
            with self._lock:
                self._drops["delete"] += 1
            return
        now = time.time()  # arrival: the latency is the link's, not the checks' below
        # grammps/<mission>/from/<sender>/<topic>: the key's sender (the subscription's
        # pattern matched everything else)
        parts = str(sample.key_expr).split("/", 4)
        sender = parts[3] if len(parts) == 5 and parts[2] == "from" else "?"
        body = sample.payload.to_bytes()
        att = sample.attachment
        signature = att.to_bytes() if att is not None else None
        # only queued here: the checks run in deliver() (or stats()), off Zenoh's thread, so
        # that the next sample of a burst is taken in (and stamped) without waiting for them
        with self._lock:
            if len(self._raw) >= self.params.reliable_capacity:
                self._count_received(topic, len(body))
                self._drops["overflow"] += 1
                return
            self._raw.append((topic, body, now, sender, signature))
        self._ready.set()

    def _count_received(self, topic: str, size: int) -> None:
        """One body of ``size`` bytes arrived on ``topic`` (under the lock)."""
        r = self._received[topic]
        r[0] += 1
        r[1] += size

    def _absorb(self) -> None:
        """Check and queue what Zenoh's threads took in (in arrival order)."""
        with self._absorbing:
            with self._lock:
                raw, self._raw = self._raw, []
            for topic, body, now, sender, signature in raw:
                self._arrive(
                    topic, body, recovered=False, arrived=now, keyed=sender, signature=signature
                )

    def _arrive(
        self,
        topic: str,
        body: bytes,
        *,
        recovered: bool,
        sender: str = "",
        arrived: float | None = None,
        keyed: str = "",
        own: bool = False,
        part_of: Envelope | None = None,
        signature: bytes | None = None,
    ) -> None:
        """Check ``body`` and queue it (any thread); ``arrived``: when it reached this
        process (UNIX seconds; default now); ``keyed``: the sender its key names; ``own``: a
        publication of this session (no latency sample); ``part_of``: a body joined from
        parts, and the envelope they came in (counted as received part by part);
        ``signature``: the sample's attachment, checked first (:attr:`ZenohParams.auth`)."""
        env: Envelope | None = None
        auth = self.params.auth
        if auth is not None and not own and part_of is None:
            signer = sender or keyed
            why = auth.check(signer, signed_bytes(self.params.mission, topic, body), signature)
            if why is not None:
                with self._lock:
                    self._count_received(topic, len(body))
                    self._drops[f"auth:{why}"] += 1
                    n = self._drops[f"auth:{why}"]
                if n & (n - 1):
                    return  # logged at the 1st, 2nd, 4th, 8th... of a reason: a flood is counted
                _log.warning(
                    "dropped a message under %s's key on %s: %s (%d so far)",
                    signer,
                    topic_pattern(self.params.mission, topic),
                    {"unsigned": "not signed", "signer": "no certificate of this member",
                     "signature": "a bad signature"}.get(why, why), n,
                )  # fmt: skip
                return
        try:
            env = decode(body, max_bytes=self.params.max_body_bytes)
            if sender and env.sender != sender:
                raise WireError("schema", f"a reply for {sender}'s history came from {env.sender}")
            if keyed and env.sender != keyed:
                raise WireError("key", f"a message under {keyed}'s key names {env.sender}")
            if part_of is not None and (
                isinstance(env.message, Part)
                or (env.sender, env.seq, env.run) != (part_of.sender, part_of.seq, part_of.run)
            ):
                raise WireError("part", "the parts joined into another body than they named")
            if isinstance(env.message, Part):
                self._join(topic, env, len(body), recovered, sender, arrived, keyed)
                return
            check_topic_message(topic, env.message)
        except WireError as exc:
            with self._lock:
                if part_of is None:
                    self._count_received(topic, len(body))
                self._drops[f"wire:{exc.code}"] += 1
            _log.warning(
                "dropped a message from %s on %s: %s",
                exc.sender or (env.sender if env is not None else "an unknown sender"),
                topic_pattern(self.params.mission, topic),
                exc.reason,
            )
            return
        now = time.time() if arrived is None else arrived
        with self._lock:
            if part_of is None:
                self._count_received(topic, len(body))
            self._order += 1
            item = _Item(
                self._order, topic, env, body, recovered, arrived=now, own=own,
                signature=signature if part_of is None else None,
            )  # fmt: skip
            if self._is_latest(topic):
                key = (env.sender, topic)
                q = self._latest.get(key)
                if q is None:
                    if len(self._latest) >= self.params.max_streams:
                        self._drops["streams"] += 1
                        return
                    q = self._latest[key] = deque()
                if len(q) >= self.params.latest_capacity:
                    q.popleft()
                    self._drops["latest-wins"] += 1
                q.append(item)
            elif len(self._reliable) >= self.params.reliable_capacity:
                self._drops["overflow"] += 1
                return
            else:
                self._reliable.append(item)
        self._ready.set()

    def _join(
        self,
        topic: str,
        env: Envelope,
        size: int,
        recovered: bool,
        sender: str,
        arrived: float | None,
        keyed: str,
    ) -> None:
        """Keep part ``env`` (any thread); when its body is whole, check and queue that."""
        part = env.message
        assert isinstance(part, Part)
        key = (env.sender, topic, env.run, env.seq)
        whole: bytes | None = None
        with self._lock:
            self._count_received(topic, size)
            entry = self._assemblies.get(key)
            if entry is None:
                while len(self._assemblies) >= self.params.max_assemblies:
                    self._assemblies.popitem(last=False)
                    self._drops["part-evicted"] += 1
                entry = self._assemblies[key] = _Assembly(part.count)
            parts = entry.parts
            old = parts.get(part.index)
            entry.held += len(part.data) - (len(old.data) if old is not None else 0)
            if entry.count != part.count or entry.held > self.params.max_body_bytes:
                del self._assemblies[key]
                self._drops["wire:part"] += 1
                _log.warning(
                    "dropped the parts of %s's body %d on %s: they do not add up",
                    env.sender,
                    env.seq,
                    topic_pattern(self.params.mission, topic),
                )
                return
            parts[part.index] = part
            if len(parts) == part.count:
                del self._assemblies[key]
                whole = b"".join(parts[i].data for i in range(part.count))
        if whole is not None:
            self._arrive(
                topic, whole, recovered=recovered, sender=sender, arrived=arrived,
                keyed=keyed, part_of=env,
            )  # fmt: skip

    def _on_query(self, query: zenoh.Query) -> None:
        """Answer a re-request from the history (a zenoh thread)."""
        try:
            parsed = parse_key(str(query.key_expr))
            if parsed.kind != "history" or parsed.mission != self.params.mission:
                raise WireError("key", "not a history key of this mission")
            params = query.parameters
            lo = _seq_param(params.get("from"))
            hi = _seq_param(params.get("to"))
            run_text = params.get("run")
            run = None if run_text is None else _seq_param(run_text, low=0)
            if hi < lo or hi - lo >= self.params.max_request_span:
                raise WireError("key", f"bad range {lo}..{hi}")
        except WireError as exc:
            with self._lock:
                self._drops["bad-query"] += 1
            _log.warning("refused a history query %s: %s", str(query.selector)[:120], exc.reason)
            query.reply_err(exc.reason.encode())
            return
        assert parsed.robot is not None and parsed.topic is not None
        auth = self.params.auth
        own = auth is None or parsed.robot == auth.name
        with self._lock:
            h = self._history.get((parsed.robot, parsed.topic))
            bodies: list[tuple[bytes, bytes | None]] = []
            if h is not None and (run is None or h.run == run):
                size = 0
                for s, (b, sig) in sorted(h.bodies.items()):
                    if lo <= s <= hi:
                        if not own and sig is None:
                            continue  # another's body, without its signature: it answers
                        size += len(b)
                        if size > self.params.max_reply_bytes:
                            break
                        bodies.append((b, sig))
            self._counts["answered"] += len(bodies)
        for b, sig in bodies:
            if not own:  # another member's body, whole, with its own signature
                query.reply(query.key_expr, b, attachment=sig)
                continue
            samples = self._cut(b)
            signatures = self._sign(parsed.robot, parsed.topic, samples)
            for sample, signature in zip(samples, signatures, strict=True):
                query.reply(query.key_expr, sample, attachment=signature)

    def _remember(
        self,
        key: tuple[str, str],
        run: int,
        seq: int,
        body: bytes,
        signature: bytes | None = None,
    ) -> None:
        """Keep a reliable body (and the signature it came with, if it came whole) for
        re-requests (under the lock)."""
        if self.params.history_per_stream == 0:
            return
        h = self._history.get(key)
        if h is None or run > h.run:
            if h is not None:
                self._history_size -= sum(len(b) for b, _ in h.bodies.values())
            h = self._history[key] = _History(run)
        elif run < h.run or seq in h.bodies:
            return
        h.bodies[seq] = (body, signature)
        self._history_size += len(body)
        while len(h.bodies) > self.params.history_per_stream or (
            self._history_size > self.params.history_bytes and h.bodies
        ):
            _, (old, _sig) = h.bodies.popitem(last=False)
            self._history_size -= len(old)

    # ------------------------------------------------------------------ delivery

    def wait(self, timeout: float) -> bool:
        """Block until something arrived (or ``timeout`` seconds); whether anything did."""
        return self._ready.wait(timeout)

    def _drain(self) -> list[_Item]:
        self._absorb()
        with self._lock:
            self._ready.clear()
            queues: list[Iterable[_Item]] = [self._reliable, self._events]
            queues.extend(self._latest.values())
            items = list(heapq.merge(*queues))
            self._reliable = deque()
            self._events = deque()
            self._latest = {}
        return items

    def deliver(self) -> int:
        """Hand what arrived to the subscribers, in arrival order per publisher; call
        liveliness callbacks; release held-back messages whose gap timed out; send due
        re-requests. Returns how many handler calls were made."""
        n = 0
        for _ in range(8):  # what handlers publish meanwhile, but never forever
            self._backlog.extend(self._drain())
            if not self._backlog:
                break
            while self._backlog:
                item = self._backlog.popleft()
                if item.event:
                    self._on_event(item)
                else:
                    n += self._process(item)
        now = time.monotonic()
        for key in list(self._holding):
            st = self._streams.get(key)
            if st is not None and now - st.held_since >= self.params.reorder_timeout:
                n += self._release_held(key, st)
        self._request_due(now)
        if self.params.presence:
            self._check_presence()
        self.delivered += n
        return n

    def _call(self, topic: str, message: Message) -> int:
        hs = self._subs.get(topic, ())
        for h in hs:
            h(message)
        return len(hs)

    def _process(self, item: _Item) -> int:
        env = item.env
        assert env is not None
        key = (env.sender, item.topic)
        st = self._streams.get(key)
        if st is None or env.run > st.run:
            if st is None and len(self._streams) >= self.params.max_streams:
                self._count_drop("streams")
                return 0
            if st is not None:
                self._counts["restarts"] += 1
                self._holding.discard(key)
                self._gappy.discard(key)
            st = self._streams[key] = _Stream(env.run, self._is_latest(item.topic))
        elif env.run < st.run:
            self._count_drop("old-run")
            return 0
        if st.latest:
            if env.seq <= st.last:
                self._count_drop("stale")
                return 0
            st.last = env.seq
            self._sample_latency(item)
            return self._call(item.topic, env.message)
        verdict = st.tracker.feed(env.seq)
        if verdict is SeqVerdict.DUPLICATE:
            self._count_drop("duplicate")
            return 0
        self._sample_latency(item)
        with self._lock:
            self._remember(key, env.run, env.seq, item.body, item.signature)
            if item.recovered:
                self._counts["recovered"] += 1
        if st.tracker.missing():
            if key not in self._gappy:
                self._gappy.add(key)
                st.attempts = 0
                st.next_request = time.monotonic() + self.params.request_interval
        else:
            self._gappy.discard(key)
        if env.seq < st.next_release:
            with self._lock:
                self._counts["late"] += 1
            return self._call(item.topic, env.message)
        if env.seq > st.next_release:
            if not st.held:
                st.held_since = time.monotonic()
                self._holding.add(key)
            st.held[env.seq] = env
            return 0
        n = self._call(item.topic, env.message)
        st.next_release += 1
        return n + self._flush(key, st)

    def _sample_latency(self, item: _Item) -> None:
        """One latency sample for ``item``, taken only once it passed every check (a replayed
        or stale body is counted as dropped, never as a sample); none for a reply (stamped at
        its first sending) nor for this session's own body. Notes its sender as heard
        (:attr:`ZenohParams.presence`)."""
        env = item.env
        if env is None or item.recovered:
            return
        # a new message of its sender, signed (when auth is on): the sender is there. Not a
        # replay (dropped before this) nor a reply, which anyone holding the old bodies
        # could send
        self._heard[env.sender] = time.monotonic()
        if env.stamp is None or item.own:
            return
        d = item.arrived - env.stamp
        with self._lock:
            lat = self._latency.get(item.topic)
            if lat is None:
                lat = self._latency[item.topic] = deque(maxlen=self.params.latency_window)
            lat.append(d)
            self._lat_hist[min(max(int(d / LATENCY_BIN), 0), LATENCY_BINS - 1)] += 1
            self._lat_count += 1
            self._lat_max = max(self._lat_max, d)

    def _flush(self, key: tuple[str, str], st: _Stream) -> int:
        n = 0
        while st.next_release in st.held:
            env = st.held.pop(st.next_release)
            st.next_release += 1
            n += self._call(key[1], env.message)
        if not st.held:
            self._holding.discard(key)
        elif n:
            st.held_since = time.monotonic()
        return n

    def _release_held(self, key: tuple[str, str], st: _Stream) -> int:
        """The gap below held messages timed out: deliver them in order."""
        n = 0
        for seq in sorted(st.held):
            n += self._call(key[1], st.held.pop(seq).message)
            st.next_release = seq + 1
        self._holding.discard(key)
        with self._lock:
            self._counts["released"] += 1
        return n

    def _count_drop(self, reason: str) -> None:
        with self._lock:
            self._drops[reason] += 1

    # ------------------------------------------------------------------ re-requests

    def missing(self) -> dict[tuple[str, str], list[tuple[int, int]]]:
        """The missing seqs of every reliable stream that has a gap, by (sender, topic)."""
        return {
            key: st.tracker.missing()
            for key, st in self._streams.items()
            if not st.latest and st.tracker.missing()
        }

    def _request_due(self, now: float) -> None:
        for key in list(self._gappy):
            st = self._streams.get(key)
            if st is None or not st.tracker.missing():
                self._gappy.discard(key)
                continue
            if now < st.next_request:
                continue
            if st.attempts >= self.params.request_attempts:
                n = st.tracker.give_up()
                self._gappy.discard(key)
                with self._lock:
                    self._counts["given_up"] += n
                continue
            st.attempts += 1
            st.next_request = now + self.params.request_interval * 2**st.attempts
            budget = self.params.max_request_span
            for lo, hi in reversed(st.tracker.missing()):
                if budget <= 0:
                    break
                lo = max(lo, hi - budget + 1)
                budget -= hi - lo + 1
                self.request(key[0], key[1], lo, hi, run=st.run)

    def request(self, sender: str, topic: str, lo: int, hi: int, *, run: int | None = None) -> None:
        """Ask every other node for ``sender``'s messages ``lo..hi`` on ``topic`` (of ``run``).

        The replies arrive like publications (decoded and checked, on the reliable path) and
        are delivered by :meth:`deliver` once, whoever answers. Does nothing when closed.
        """
        check_name(sender, "sender")
        if not 1 <= lo <= hi <= MAX_SEQ or hi - lo >= self.params.max_request_span:
            raise ValueError(f"request: bad range {lo}..{hi}")
        session = self._session
        if session is None:
            return
        selector = f"{history_key(self.params.mission, sender, topic)}?from={lo};to={hi}"
        if run is not None:
            selector += f";run={run}"

        def on_reply(reply: zenoh.Reply) -> None:
            sample = reply.ok
            if sample is None:
                with self._lock:
                    self._drops["bad-reply"] += 1
                return
            att = sample.attachment
            self._arrive(
                topic,
                sample.payload.to_bytes(),
                recovered=True,
                sender=sender,
                signature=att.to_bytes() if att is not None else None,
            )

        with self._lock:
            self._counts["requests"] += 1
        session.get(
            selector,
            on_reply,
            target=zenoh.QueryTarget.ALL,
            consolidation=zenoh.ConsolidationMode.NONE,
            timeout=self.params.request_timeout,
            allowed_destination=zenoh.Locality.REMOTE,
        )

    # ------------------------------------------------------------------ liveliness

    def declare_alive(self, robot: str) -> None:
        """Hold the liveliness token ``grammps/<mission>/alive/<robot>`` (from :meth:`setup`
        on, if called before)."""
        key = alive_key(self.params.mission, robot)
        if self._session is not None and self._tokens.get(robot) is None:
            self._tokens[robot] = self._session.liveliness().declare_token(key)
        else:
            self._tokens.setdefault(robot, None)

    def retract_alive(self, robot: str) -> None:
        """Drop the token of ``robot`` (watchers see it disappear)."""
        token = self._tokens.pop(robot, None)
        if token is not None:
            token.undeclare()

    def watch_alive(self, on_appear: AliveCallback, on_disappear: AliveCallback) -> None:
        """Call ``on_appear(robot)`` / ``on_disappear(robot)`` (inside :meth:`deliver`) when a
        robot's token of this mission appears (tokens alive already included) or disappears."""
        self._watchers.append((on_appear, on_disappear))
        if self._session is not None and self._alive_sub is None:
            self._declare_alive_watch()

    def alive(self) -> frozenset[str]:
        """The robots whose tokens are alive, as far as :meth:`deliver` has seen."""
        return frozenset(self._alive)

    def _declare_alive_watch(self) -> None:
        assert self._session is not None

        def on_token(sample: zenoh.Sample) -> None:
            try:
                parsed = parse_key(str(sample.key_expr))
                if parsed.kind != "alive" or parsed.robot is None:
                    raise WireError("key", "not an alive key")
            except WireError as exc:
                with self._lock:
                    self._drops["bad-token"] += 1
                _log.warning("ignored a liveliness token: %s", exc.reason)
                return
            event = "appear" if sample.kind == zenoh.SampleKind.PUT else "disappear"
            with self._lock:
                self._order += 1
                if len(self._events) >= self.params.reliable_capacity:
                    self._drops["events-overflow"] += 1
                    return
                self._events.append(
                    _Item(self._order, "", event=event, robot=parsed.robot, wall=time.time())
                )
            self._ready.set()

        self._alive_sub = self._session.liveliness().declare_subscriber(
            alive_pattern(self.params.mission), on_token, history=True
        )

    def changed_at(self, robot: str) -> float | None:
        """When (UNIX seconds, at arrival on Zenoh's thread) the last appearance or
        disappearance of ``robot``'s token that :meth:`deliver` handled arrived."""
        return self._changed_at.get(robot)

    def _on_event(self, item: _Item) -> None:
        if self.params.presence:
            if item.event == "appear":
                self._tokens_up.add(item.robot)
                self._token_at[item.robot] = time.monotonic()
            else:
                self._tokens_up.discard(item.robot)
        self._set_alive(item.robot, item.event == "appear", item.wall)

    def _set_alive(self, robot: str, up: bool, wall: float) -> None:
        if up == (robot in self._alive):
            return
        if up:
            self._alive.add(robot)
        else:
            self._alive.discard(robot)
        self._changed_at[robot] = wall
        for on_appear, on_disappear in self._watchers:
            (on_appear if up else on_disappear)(robot)

    def _check_presence(self) -> None:
        """A token with nothing signed behind it for :attr:`ZenohParams.presence` seconds
        counts as gone (and as back with the next signed message)."""
        window = self.params.presence
        now = time.monotonic()
        for robot in sorted(self._tokens_up):
            last = max(self._token_at.get(robot, -math.inf), self._heard.get(robot, -math.inf))
            up = now - last <= window
            if up != (robot in self._alive):
                if not up:
                    with self._lock:
                        self._counts["silent"] += 1
                    _log.warning(
                        "%s's token is held but nothing %s signed came for %.1f s: counted "
                        "as gone", robot, robot, now - last,
                    )  # fmt: skip
                self._set_alive(robot, up, time.time())

    # ------------------------------------------------------------------ statistics

    def _latency_all(self) -> dict[str, Any]:
        """``stats()['latency_all']`` (under the lock)."""
        if not self._lat_count:
            return {"count": 0, "p50": None, "p99": None, "p999": None, "max": None}
        p50, p99, p999 = _hist_percentiles(self._lat_hist, self._lat_count, (0.5, 0.99, 0.999))
        return {"count": self._lat_count, "p50": p50, "p99": p99, "p999": p999,
                "max": self._lat_max}  # fmt: skip

    def stats(self) -> dict[str, Any]:
        """Counters (plain data):

        ``sent`` / ``received``: per topic ``{"messages", "bytes"}`` (received counts every
        body that arrived, dropped ones included); ``delivered``: handler calls;
        ``dropped``: per reason (``wire:<code>``, ``latest-wins``, ``stale``, ``duplicate``,
        ``old-run``, ``overflow``, ``streams``, ``closed``, ``send:<code>``, ``bad-query``,
        ``bad-reply``, ``bad-token``, ``delete``); ``latency``: per topic, seconds from the
        sender's stamp to arrival (``count``, ``mean``, ``p50``, ``p99``, ``max`` over the last
        samples); ``latency_all``: the same over every arrival of the session, all topics
        together (``count``, ``p50``, ``p99``, ``p999``, ``max``; percentiles to
        :data:`LATENCY_BIN`); ``recovery``: ``requests`` sent, ``answered`` (bodies sent in
        replies), ``recovered`` (delivered from replies), ``late``, ``released`` (gaps that
        timed out), ``given_up`` (seqs), ``restarts``; ``queued``, ``held``, ``missing``: now.
        """
        self._absorb()  # what Zenoh took in counts as arrived
        with self._lock:
            latency = {}
            for topic, samples in self._latency.items():
                vals = sorted(samples)
                latency[topic] = {
                    "count": len(vals),
                    "mean": sum(vals) / len(vals) if vals else float("nan"),
                    "p50": _percentile(vals, 0.5),
                    "p99": _percentile(vals, 0.99),
                    "max": vals[-1] if vals else float("nan"),
                }
            queued = len(self._reliable) + sum(len(q) for q in self._latest.values())
            return {
                "mission": self.params.mission,
                "run": self._run,
                "sent": {t: {"messages": m, "bytes": b} for t, (m, b) in self._sent.items()},
                "received": {
                    t: {"messages": m, "bytes": b} for t, (m, b) in self._received.items()
                },
                "delivered": self.delivered,
                "dropped": dict(self._drops),
                "latency": latency,
                "latency_all": self._latency_all(),
                "recovery": {
                    k: self._counts.get(k, 0)
                    for k in (
                        "requests",
                        "answered",
                        "recovered",
                        "late",
                        "released",
                        "given_up",
                        "restarts",
                    )
                },
                "queued": queued + len(self._backlog),
                "held": sum(len(s.held) for s in self._streams.values()),
                "missing": sum(s.tracker.missing_count() for s in self._streams.values()),
                "history_bytes": self._history_size,
            }


def _seq_param(text: str | None, *, low: int = 1) -> int:
    if text is None or not text.isdigit() or len(text) > 19:
        raise WireError("key", f"{text!r} is not a sequence number")
    v = int(text)
    if not low <= v <= MAX_SEQ:
        raise WireError("key", f"{v} is out of range")
    return v
