"""Benchmark: the wire format and the Zenoh transport on loopback, against in-process JSON.

For a pose (``Pose``) and a map change (``MapUpdate`` of ``--cells`` shared-map cells):

* ``encode`` / ``decode``: :func:`grammps.intercom.wire.encode` / ``decode`` (msgpack with every
  schema check) against what ``InProcessTransport(serialize=True)`` does per message
  (``json.dumps(message.to_dict())`` / ``message_from_dict(json.loads(...))``, no checks):
  microseconds per message (median of ``--repeat`` runs) and bytes;
* ``round trip``: one ``ZenohTransport`` publishes, a second one (its own thread, own session,
  connected over ``tcp/127.0.0.1``) echoes from its handler, the first delivers the echo; half
  the round trip, p50 and p99 over ``--n`` pings. The peer is the same ping-pong through one
  ``InProcessTransport(serialize=True)`` (publish, deliver, echo, deliver).

Run: ``python benchmarks/bench_wire.py [--n 500] [--cells 1000] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import json
import random
import socket
import statistics
import threading
import time
from collections.abc import Callable

from grammps.intercom.messages import MapUpdate, Message, Pose, message_from_dict
from grammps.intercom.transport import InProcessTransport
from grammps.intercom.wire import decode, encode
from grammps.intercom.zenoh_transport import ZenohParams, ZenohTransport


def _pose(sender: str = "R1", t: float = 12.5) -> Pose:
    return Pose(
        sender,
        t,
        x=31.25,
        y=-7.5,
        heading=1.2,
        speed=0.8,
        moving=True,
        priority=2,
        radius=0.6,
        length=1.1,
        width=0.7,
    )


def _map_update(cells: int, sender: str = "R1", t: float = 12.5, seed: int = 0) -> MapUpdate:
    rng = random.Random(seed)
    cs = [[rng.randrange(1000), rng.randrange(1000)] for _ in range(cells)]
    return MapUpdate(sender, t, cells=cs, obstacle=[rng.random() < 0.3 for _ in cs])


def _per_call(fn: Callable[[], object], repeat: int, budget: float = 0.2) -> float:
    """Median seconds per call of ``fn`` over ``repeat`` runs of about ``budget`` seconds."""
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        if time.perf_counter() - t0 > budget / 4:
            break
        n *= 2
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - t0) / n)
    return statistics.median(runs)


def codec_rows(messages: dict[str, Message], repeat: int) -> list[list[str]]:
    rows = []
    for name, m in messages.items():
        body = encode(m, seq=1, stamp=time.time())
        text = json.dumps(m.to_dict())
        enc = _per_call(lambda m=m: encode(m, seq=1, stamp=1.0), repeat)  # type: ignore[misc]
        dec = _per_call(lambda b=body: decode(b), repeat)  # type: ignore[misc]
        jenc = _per_call(lambda m=m: json.dumps(m.to_dict()), repeat)  # type: ignore[misc]
        jdec = _per_call(lambda s=text: message_from_dict(json.loads(s)), repeat)  # type: ignore[misc]
        assert decode(body).message == m and message_from_dict(json.loads(text)) == m
        rows.append(
            [
                name,
                f"{len(body)}",
                f"{len(text.encode())}",
                f"{enc * 1e6:.1f}",
                f"{jenc * 1e6:.1f}",
                f"{dec * 1e6:.1f}",
                f"{jdec * 1e6:.1f}",
                f"{1 / (enc + dec):,.0f}",
                f"{1 / (jenc + jdec):,.0f}",
            ]
        )
    return rows


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _percentiles(xs: list[float]) -> tuple[float, float]:
    xs = sorted(xs)
    return xs[len(xs) // 2], xs[min(len(xs) - 1, round(0.99 * (len(xs) - 1)))]


def zenoh_ping(topic: str, make: Callable[[str, float], Message], n: int) -> list[float]:
    """Half round trips (s) between two Zenoh sessions on loopback."""
    ep = f"tcp/127.0.0.1:{_free_port()}"
    a = ZenohTransport(ZenohParams("bench", listen=(ep,)))
    b = ZenohTransport(ZenohParams("bench", connect=(ep,)))
    a.setup()
    b.setup()
    stop = threading.Event()
    echo = f"{topic}_echo"
    b.subscribe(topic, lambda m: b.publish(echo, make("B", m.time)))
    got: list[Message] = []
    a.subscribe(echo, got.append)

    def serve() -> None:
        while not stop.is_set():
            b.wait(0.05)
            b.deliver()

    server = threading.Thread(target=serve, daemon=True)
    server.start()
    try:
        # until both subscriptions are through
        deadline = time.monotonic() + 10
        i = 0
        while not got:
            if time.monotonic() > deadline:
                raise RuntimeError("the two sessions never met")
            a.publish(topic, make("A", float(i)))
            i += 1
            a.wait(0.02)
            a.deliver()
        time.sleep(0.1)
        a.deliver()
        out = []
        for k in range(n):
            got.clear()
            t0 = time.perf_counter()
            a.publish(topic, make("A", float(i + k)))
            while not got:
                a.wait(0.5)
                a.deliver()
            out.append((time.perf_counter() - t0) / 2)
        return out
    finally:
        stop.set()
        server.join(2)
        b.shutdown()
        a.shutdown()


def inprocess_ping(topic: str, make: Callable[[str, float], Message], n: int) -> list[float]:
    """The same ping-pong through one in-process JSON transport."""
    t = InProcessTransport(serialize=True)
    got: list[Message] = []
    t.subscribe(topic, lambda m: t.publish(f"{topic}_echo", make("B", m.time)))
    t.subscribe(f"{topic}_echo", got.append)
    out = []
    for k in range(n):
        got.clear()
        t0 = time.perf_counter()
        t.publish(topic, make("A", float(k)))
        t.deliver()
        assert got
        out.append((time.perf_counter() - t0) / 2)
    return out


def _table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = "  ".join("-" * w for w in widths)
    fmt = "  ".join(f"{{:>{w}}}" for w in widths)
    return "\n".join([fmt.format(*header), line, *(fmt.format(*r) for r in rows)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=500, help="pings per message kind")
    ap.add_argument("--cells", type=int, default=1000, help="cells of the map change")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    cells = args.cells
    kinds: dict[str, tuple[str, Callable[[str, float], Message]]] = {
        "pose": ("pose", lambda s, t: _pose(s, t)),
        f"map change ({cells} cells)": ("map", lambda s, t: _map_update(cells, s, t)),
    }
    messages = {name: make("R1", 12.5) for name, (_, make) in kinds.items()}

    print("Codec: microseconds per message (msgpack wire with checks vs JSON without)\n")
    print(
        _table(
            [
                "message",
                "wire B",
                "JSON B",
                "enc wire",
                "enc JSON",
                "dec wire",
                "dec JSON",
                "wire msg/s",
                "JSON msg/s",
            ],
            codec_rows(messages, args.repeat),
        )
    )

    print(f"\nLatency: half a round trip, microseconds, {args.n} pings\n")
    rows = []
    for name, (topic, make) in kinds.items():
        z50, z99 = _percentiles(zenoh_ping(topic, make, args.n))
        j50, j99 = _percentiles(inprocess_ping(topic, make, args.n))
        rows.append(
            [name, f"{z50 * 1e6:.0f}", f"{z99 * 1e6:.0f}", f"{j50 * 1e6:.0f}", f"{j99 * 1e6:.0f}"]
        )
    print(
        _table(
            ["message", "Zenoh p50", "Zenoh p99", "in-process JSON p50", "in-process JSON p99"],
            rows,
        )
    )
    print(
        "\nThe in-process peer only serializes (one process, no network, no checks); the Zenoh"
        "\nrows add two sessions on tcp/127.0.0.1, Zenoh's threads and the hand-over to"
        " deliver()."
    )


if __name__ == "__main__":
    main()
