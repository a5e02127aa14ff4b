"""``grammps node SCENARIO --robot NAME [--listen EP]... [--connect EP]... [--config FILE]``: one
robot's process of a mission run across processes over Eclipse Zenoh.

The node simulates its robot's vehicle against the scenario's true world, runs its navigator,
shares its pose and map changes, keeps the shared map and the latest mission state, and runs
the mission planner and path planners while it is the leader (the first robot, in the
scenario's order, whose process is alive). Endpoints are explicit (``tcp/127.0.0.1:7447``);
scouting is off. ``--config FILE`` (YAML or JSON) may give ``listen``, ``connect``,
``mission``, ``mode``, ``lease_ms``, ``time_scale``, ``startup_timeout``, ``secure`` and
``low_latency`` (Zenoh's low-latency links, default true; false: Zenoh's ordinary, queued and
batched links); options on the command line win. ``--secure DIR`` (a fleet directory,
:mod:`grammps.security`): TLS links with mutual authentication, and the access control
generated from the scenario (this robot may publish only under its own keys).

Exit status: 0 the mission was completed, 1 it ended incomplete, 2 bad input. SIGTERM and SIGINT
leave the network cleanly (status 1: the mission did not end here).
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from pathlib import Path
from typing import Any

import yaml

from grammps.errors import InputError
from grammps.intercom.zenoh_transport import TransportError, ZenohParams
from grammps.sim.scenario import SimScenario, resolve_scenario

__all__ = ["add_arguments", "load_scenario", "mission_id_for", "run"]

_CONFIG_KEYS = frozenset(
    {
        "listen",
        "connect",
        "mission",
        "mode",
        "lease_ms",
        "time_scale",
        "startup_timeout",
        "secure",
        "low_latency",
    }
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``grammps node``."""
    parser.add_argument("scenario", metavar="SCENARIO", help="a scenario file or shipped name")
    parser.add_argument("--robot", required=True, metavar="NAME", help="the robot this node is")
    parser.add_argument(
        "--listen", action="append", default=None, metavar="EP", help="endpoint to listen on"
    )
    parser.add_argument(
        "--connect", action="append", default=None, metavar="EP", help="endpoint to connect to"
    )
    parser.add_argument("--config", metavar="FILE", help="YAML/JSON file of the options above")
    parser.add_argument("--mission", metavar="ID", help="mission id (default: the scenario's)")
    parser.add_argument("--mode", choices=("peer", "router", "client"), help="Zenoh mode")
    parser.add_argument(
        "--lease-ms", type=int, metavar="MS", help="liveliness lease (default 2000 ms)"
    )
    parser.add_argument(
        "--time-scale",
        type=float,
        metavar="X",
        help="mission seconds per wall second, if this node starts the mission (default 1)",
    )
    parser.add_argument(
        "--startup-timeout", type=float, metavar="S", help="wait for the team (default 60 s)"
    )
    parser.add_argument("--seed", type=int, help="seed (random clutter, annealing)")
    parser.add_argument(
        "--fast", action="store_true", help="coarser time steps and shorter plans (quick checks)"
    )
    parser.add_argument(
        "--secure",
        metavar="DIR",
        help="TLS links with mutual authentication and per-robot access control, with the "
        "fleet directory DIR (ca.pem, robots/NAME.pem and .key; see docs/security.md); every "
        "endpoint is then tls/HOST:PORT",
    )
    parser.add_argument("--verbose", "-v", action="store_true", help="log more")


def load_scenario(name: str, *, seed: int | None = None, fast: bool = False) -> SimScenario:
    """The scenario as ``grammps run`` would run it (seed and ``--fast`` applied)."""
    scenario = SimScenario.load(resolve_scenario(name))
    if seed is not None:
        scenario = scenario.with_seed(seed)
    if fast:
        longest = min(r.max_step / r.speed for r in scenario.robots)
        scenario = scenario.with_sim(
            dt=max(scenario.sim.dt, min(0.25, longest)),
            plan_time_limit=min(scenario.sim.plan_time_limit, 0.1),
        )
    return scenario


def mission_id_for(name: str) -> str:
    """A mission id from a scenario name (characters a key cannot hold become ``_``)."""
    out = re.sub(r"[^A-Za-z0-9_-]", "_", name)[:64].lstrip("-")
    return out or "mission"


def _config(path: str | None) -> dict[str, Any]:
    if path is None:
        return {}
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"--config {path}: cannot read it ({exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputError(
            f"--config {path}: not YAML or JSON ({str(exc).splitlines()[0]})"
        ) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError(f"--config {path}: must be a mapping of options")
    unknown = sorted(str(k) for k in data if k not in _CONFIG_KEYS)
    if unknown:
        raise InputError(
            f"--config {path}: unknown option(s) {', '.join(unknown)} (known: "
            f"{', '.join(sorted(_CONFIG_KEYS))})"
        )
    for key in ("listen", "connect"):
        v = data.get(key)
        if isinstance(v, str):
            data[key] = [v]
        elif v is not None and not (isinstance(v, list) and all(isinstance(e, str) for e in v)):
            raise InputError(f"--config {path}: {key} must be an endpoint or a list of them")
    return data


def _pick(args: argparse.Namespace, cfg: dict[str, Any], name: str, default: Any) -> Any:
    v = getattr(args, name)
    if v is not None:
        return v
    return cfg.get(name, default)


def _secure(
    directory: Any, robot: str, scenario: SimScenario, mission: str, mode: str, lease_ms: Any
) -> dict[str, Any]:
    """``ZenohParams``' ``tls``, ``access_control`` and ``auth`` for ``--secure DIR`` (none
    without)."""
    if directory is None:
        return {}
    from grammps.security.acl import secure_transport

    if not isinstance(directory, str):
        raise InputError(f"--secure must be a fleet directory, not {directory!r}")
    if robot not in scenario.robot_names:
        raise InputError(f"--robot {robot}: not a robot of {scenario.name}")
    return secure_transport(
        directory, robot, "robot", mission, list(scenario.robot_names),
        forwarding=mode == "router", lease_ms=lease_ms if isinstance(lease_ms, int) else 2000,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Run the node; its exit status."""
    from grammps.node.runtime import Node, NodeParams, install_signal_handlers

    # the transport's receiving thread needs the interpreter lock to stamp and queue a
    # message: hand it over after 0.5 ms of Python instead of 5 (the kernels release it)
    sys.setswitchinterval(0.0005)
    cfg = _config(args.config)
    scenario = load_scenario(args.scenario, seed=args.seed, fast=args.fast)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format=f"grammps node {args.robot}: %(message)s",
    )
    mission = str(_pick(args, cfg, "mission", mission_id_for(scenario.name)))
    mode = str(_pick(args, cfg, "mode", "peer"))
    secure = _pick(args, cfg, "secure", None)
    lease_ms = _pick(args, cfg, "lease_ms", 2000)
    try:
        transport = ZenohParams(
            mission=mission,
            listen=tuple(_pick(args, cfg, "listen", []) or ()),
            connect=tuple(_pick(args, cfg, "connect", []) or ()),
            mode=mode,
            lease_ms=lease_ms,
            low_latency=cfg.get("low_latency", True),
            **_secure(secure, args.robot, scenario, mission, mode, lease_ms),
        )
        params = NodeParams(
            robot=args.robot,
            transport=transport,
            time_scale=_pick(args, cfg, "time_scale", 1.0),
            startup_timeout=_pick(args, cfg, "startup_timeout", 60.0),
        )
    except ValueError as exc:
        raise InputError(str(exc)) from None
    node = Node(scenario, params)
    install_signal_handlers(node)
    try:
        return node.run()
    except TransportError as exc:
        raise InputError(str(exc)) from None
