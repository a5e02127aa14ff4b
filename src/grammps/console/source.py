"""What the console shows and what it can do: the :class:`LiveSource` boundary.

The web server (:mod:`grammps.console.server`) talks to a running mission only through a
:class:`LiveSource`: it reads snapshots and the run's events, and hands over commands
(amend, pause, resume, fail). :class:`InProcessSource` is the one for ``grammps run --serve``:
it drives a :class:`~grammps.sim.loop.Simulation` at real time times a scale, in one thread
(the *sim thread*), takes a snapshot under a lock at most ``update_rate`` times a wall second,
and applies the commands the server threads queue between two steps. A distributed observer
(``grammps console --connect``) can implement the same protocol over the network.

Threading: only the sim thread touches the simulation. Snapshots and encoded events are
immutable once published; the server threads read them under :attr:`InProcessSource.lock` and
never see a half-made one.
"""

from __future__ import annotations

import base64
import json
import math
import queue
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from grammps.errors import InputError
from grammps.sim.loop import SimStatus, Simulation
from grammps.sim.result import RunResult
from grammps.sim.robot import RobotState

__all__ = [
    "CommandError",
    "InProcessSource",
    "LiveSource",
    "Point",
    "PublishedState",
    "encode",
    "goal_states",
    "map_body",
]

Point = tuple[float, float]


class CommandError(Exception):
    """A command the source cannot take (not bad mission text, which is an
    :class:`~grammps.errors.InputError`): an unknown robot, a run already over.

    Parameters
    ----------
    message
        What went wrong, one sentence.
    status
        The HTTP status it maps to (400 bad request, 404 unknown, 409 not now).
    """

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = status


class LiveSource(Protocol):
    """A running mission as the console sees it.

    Every method may be called from any thread. ``snapshot`` and ``known_map`` return JSON-ready
    mappings that are never changed afterwards; commands return when the mission has taken
    them (or raise).
    """

    def snapshot(self) -> Mapping[str, Any]:
        """The latest state (the ``GET /api/state`` body; ``version`` grows with each)."""
        ...

    def known_map(self) -> Mapping[str, Any]:
        """The map as the robots know it (the ``GET /api/map`` body; ``version`` grows when
        it changes, and the snapshot's ``map_version`` names the current one)."""
        ...

    def wait(self, version: int, timeout: float) -> int:
        """Block until a snapshot newer than ``version`` is out, the run is over, or
        ``timeout`` seconds pass; the latest snapshot's version."""
        ...

    def events(self, after: int) -> tuple[int, list[str]]:
        """The run's events from number ``after`` on, each encoded as JSON, and the number to
        ask from next time."""
        ...

    @property
    def finished(self) -> bool:
        """Whether the run is over (no more snapshots or events come)."""
        ...

    def amend(self, mission: str, goals: Mapping[str, Point]) -> Mapping[str, Any]:
        """Amend the mission with ``mission`` and new ``goals``; the new plan.

        Raises :class:`~grammps.errors.InputError` (the command line's message; nothing
        changed) or :class:`CommandError`.
        """
        ...

    def pause(self) -> None:
        """Stop the mission's clock (commands are still taken)."""
        ...

    def resume(self) -> None:
        """Start the mission's clock again."""
        ...

    def fail(self, robot: str) -> None:
        """Fail ``robot`` where it stands (:class:`CommandError` for an unknown one)."""
        ...


@dataclass
class _Command:
    """A command queued for the sim thread, and its answer."""

    run: Callable[[], Any]
    done: threading.Event = field(default_factory=threading.Event)
    result: Any = None
    error: BaseException | None = None


def _finite(x: Any) -> Any:
    """``x`` with every float that is not finite replaced by None (JSON has no NaN)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {str(k): _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    return x


def encode(data: Any) -> str:
    """``data`` as strict JSON (one line; a number that is not finite becomes null; what JSON
    cannot hold, its ``str``)."""
    try:
        return json.dumps(data, allow_nan=False, default=str, separators=(",", ":"))
    except ValueError:
        return json.dumps(_finite(data), allow_nan=False, default=str, separators=(",", ":"))


def _num(x: float) -> float | None:
    """A finite number rounded for the wire, or None."""
    return round(float(x), 3) if math.isfinite(x) else None


class PublishedState:
    """The read side of a :class:`LiveSource`: the latest snapshot, known map and encoded
    events, published under :attr:`lock` by the one thread that makes them (a subclass sets
    ``_snapshot``, ``_map``, ``_events`` and ``_finished`` under ``_changed``)."""

    lock: threading.Lock
    _changed: threading.Condition
    _snapshot: dict[str, Any]
    _map: dict[str, Any]
    _events: list[str]
    _finished: bool

    def snapshot(self) -> Mapping[str, Any]:
        """The latest snapshot."""
        with self.lock:
            return self._snapshot

    def known_map(self) -> Mapping[str, Any]:
        """The latest known map."""
        with self.lock:
            return self._map

    def wait(self, version: int, timeout: float) -> int:
        """Wait for a snapshot newer than ``version``."""
        with self._changed:
            self._changed.wait_for(
                lambda: self._snapshot["version"] > version or self._finished, timeout
            )
            return int(self._snapshot["version"])

    def events(self, after: int) -> tuple[int, list[str]]:
        """The encoded events from ``after`` on."""
        with self.lock:
            after = max(0, after)
            return len(self._events), self._events[after:]

    @property
    def finished(self) -> bool:
        """Whether the run is over."""
        with self.lock:
            return self._finished

    def _publish(
        self, snap: dict[str, Any], new_map: dict[str, Any] | None, finished: bool | None = None
    ) -> None:
        """Make ``snap`` the latest snapshot (the next version; ``new_map`` the known map when
        it changed; ``finished`` when the source says so) and wake the waiting readers."""
        with self._changed:
            snap["version"] = int(self._snapshot["version"]) + 1
            snap["events"] = len(self._events)
            self._snapshot = snap
            if new_map is not None:
                self._map = new_map
            if finished is not None:
                self._finished = finished
            self._changed.notify_all()


def goal_states(
    goals: Mapping[str, Point],
    *,
    unreachable: set[str],
    planned: set[str],
    reached: Mapping[str, tuple[str, float]],
    in_mission: set[str],
) -> dict[str, Any]:
    """Each goal's position and state for the page: ``unreachable``, ``pending`` (planned, or
    still in the mission), ``reached`` (by whom, when: ``reached`` maps a goal to its last
    visit), else ``dropped`` (by an amendment)."""
    out: dict[str, Any] = {}
    for g, (x, y) in goals.items():
        if g in unreachable:
            state = "unreachable"
        elif g in planned:
            state = "pending"
        elif g in reached:
            state = "reached"
        elif g in in_mission:
            state = "pending"
        else:
            state = "dropped"
        entry: dict[str, Any] = {"position": [_num(x), _num(y)], "state": state}
        if g in reached:
            entry["reached_by"], entry["reached_at"] = reached[g]
        out[g] = entry
    return out


def map_body(shared: Any, version: int) -> dict[str, Any]:
    """The ``GET /api/map`` body of a shared map (its obstacle cells packed, base64)."""
    cells = np.asarray(shared.raw) != 0
    rows, cols = cells.shape
    bits = base64.b64encode(np.packbits(cells, axis=None).tobytes()).decode("ascii")
    return {
        "version": version,
        "rows": int(rows),
        "cols": int(cols),
        "origin": [float(shared.origin[0]), float(shared.origin[1])],
        "resolution": float(shared.resolution),
        "encoding": "packbits-base64",
        "obstacles": bits,
    }


class InProcessSource(PublishedState):
    """The console's view of an in-process :class:`~grammps.sim.loop.Simulation`.

    Parameters
    ----------
    sim
        The simulation (set up or not; :meth:`run` sets it up).
    time_scale
        Mission seconds per wall second (> 0).
    update_rate
        Snapshots per wall second (taken between steps, on a fixed beat).
    path_period
        Wall seconds between two searches of the robots' current paths (and at each new
        assignment); the snapshots between reuse them.
    map_period
        Wall seconds between two copies of the known map (when it changed; the snapshot's
        ``map_version`` names the copy :meth:`known_map` gives).
    command_timeout
        How long (wall seconds) a server thread waits for the sim thread to take a command.
    paused
        Start paused (the clock waits for :meth:`resume`).
    """

    def __init__(
        self,
        sim: Simulation,
        *,
        time_scale: float = 1.0,
        update_rate: float = 15.0,
        path_period: float = 0.5,
        map_period: float = 0.5,
        command_timeout: float = 30.0,
        paused: bool = False,
    ) -> None:
        if not (math.isfinite(time_scale) and time_scale > 0):
            raise ValueError(f"time_scale must be a positive number, got {time_scale!r}")
        self.sim = sim
        self.time_scale = float(time_scale)
        self.update_period = 1.0 / update_rate
        self.path_period = path_period
        self.map_period = map_period
        self.command_timeout = command_timeout
        self.lock = threading.Lock()
        self._changed = threading.Condition(self.lock)
        self._commands: queue.Queue[_Command] = queue.Queue()
        self._snapshot: dict[str, Any] = {
            "version": 0,
            "time": 0.0,
            "status": "setting up",
            "finished": False,
            "paused": paused,
            "time_scale": self.time_scale,
            "scenario": sim.scenario.name,
        }
        self._map: dict[str, Any] = {"version": -1}
        self._events: list[str] = []
        self._finished = False
        self._paused = paused
        self._adopted_time = 0.0
        self._clock_reset = True
        self._stop = threading.Event()
        self._next_snapshot = 0.0
        self._paths_due = 0.0
        self._map_due = 0.0
        self._paths_key: tuple[tuple[str, str], ...] = ()
        self._path_cache: dict[str, list[list[float]]] = {}
        self._goals_key: tuple[int, ...] = ()
        self._goals: dict[str, Any] = {}
        self._mission_key: tuple[int, int, int] | None = None
        self._mission_text: str | None = None
        #: CPU seconds the sim thread spent taking snapshots (the console's share of it)
        self.snapshot_cpu = 0.0
        self.snapshots = 0

    # -- the LiveSource protocol (any thread; the read side: PublishedState) -----------------

    def amend(self, mission: str, goals: Mapping[str, Point]) -> Mapping[str, Any]:
        """Queue the amendment for the sim thread and wait for its answer."""
        new = {str(k): (float(v[0]), float(v[1])) for k, v in goals.items()}

        def apply() -> dict[str, Any]:
            refusal = self.sim.amend(mission, new)
            if refusal is not None:
                raise InputError(refusal)
            self._take_snapshot(whole=True)
            return self._plan_body()

        result: Mapping[str, Any] = self._command(apply)
        return result

    def pause(self) -> None:
        """Pause the mission's clock."""
        self._command(lambda: self._set_paused(True))

    def resume(self) -> None:
        """Resume the mission's clock."""
        self._command(lambda: self._set_paused(False))

    def fail(self, robot: str) -> None:
        """Fail ``robot`` now."""
        names = [r.name for r in self.sim.scenario.robots]
        if robot not in names:
            raise CommandError(f"no robot {robot!r}; the robots are {', '.join(names)}", status=404)

        def apply() -> None:
            self.sim.fail_robot(robot)
            self._take_snapshot(whole=True)

        self._command(apply)

    def stop(self) -> None:
        """End the run after the step under way (its result is what was done so far)."""
        self._stop.set()

    # -- commands ----------------------------------------------------------------------------

    def _command(self, run: Callable[[], Any]) -> Any:
        """Queue ``run`` for the sim thread; its result (or its exception, raised here)."""
        if self.finished:
            raise CommandError("the run is over", status=409)
        cmd = _Command(run)
        self._commands.put(cmd)
        end = time.monotonic() + self.command_timeout
        while not cmd.done.wait(0.2) and time.monotonic() < end:
            with self.lock:
                over = self._finished
            if over and not cmd.done.is_set():  # queued as the run ended
                raise CommandError("the run is over", status=409)
        if not cmd.done.is_set():
            raise CommandError(
                f"the simulation has not finished the command after {self.command_timeout:g} s; "
                "it may still be applied (watch /api/state)",
                status=503,
            )
        if cmd.error is not None:
            raise cmd.error
        return cmd.result

    def _serve_commands(self, until: float) -> None:
        """Apply queued commands until the wall clock reads ``until`` (at least once)."""
        while True:
            left = until - time.monotonic()
            try:
                cmd = (
                    self._commands.get(timeout=max(0.0, left))
                    if left > 0
                    else (self._commands.get_nowait())
                )
            except queue.Empty:
                return
            try:
                cmd.result = cmd.run()
            except Exception as exc:  # refused (InputError, CommandError) or a fault: its
                cmd.error = exc  # client hears it, the run goes on
            finally:
                cmd.done.set()

    def _refuse_pending(self) -> None:
        """Answer every command still queued: the run is over."""
        while True:
            try:
                cmd = self._commands.get_nowait()
            except queue.Empty:
                return
            cmd.error = CommandError("the run is over", status=409)
            cmd.done.set()

    def _set_paused(self, paused: bool) -> None:
        self._paused = paused
        self._clock_reset = True
        self._take_snapshot(whole=True)

    # -- the sim thread ----------------------------------------------------------------------

    def prepare(self) -> None:
        """Set the simulation up (if not yet) and take the first snapshot; :meth:`run` does
        it when not done before. Raises what :meth:`Simulation.setup` raises."""
        sim = self.sim
        if self not in sim.observers:
            sim.observers.append(self)
        if sim.status is SimStatus.INVALID:
            sim.setup()
        self._take_snapshot(whole=True)

    def run(self) -> RunResult:
        """Run the simulation to its end at the time scale (call it in the sim thread);
        its result (as :meth:`Simulation.run`)."""
        sim = self.sim
        try:
            if sim.status is SimStatus.INVALID or self not in sim.observers:
                self.prepare()
            self._loop()
            result = sim.result()
            sim.shutdown()
            for o in sim.observers:
                o.on_end(result)
        finally:
            with self._changed:
                self._finished = True
                self._changed.notify_all()
            self._refuse_pending()
        return result

    def _loop(self) -> None:
        sim = self.sim
        self._clock_reset = True
        wall0 = sim_t0 = 0.0
        while sim.status is SimStatus.RUNNING and not self._stop.is_set():
            if self._clock_reset:
                wall0, sim_t0, self._clock_reset = time.monotonic(), sim.time, False
            if self._paused:
                self._serve_commands(time.monotonic() + 0.1)
                continue
            due = wall0 + (sim.time + sim.params.dt - sim_t0) / self.time_scale
            now = time.monotonic()
            if now - due > 1.0:  # far behind (a long plan): drop the lag, do not race
                self._clock_reset = True
            self._serve_commands(due)
            if self._paused or self._clock_reset:
                continue
            sim.tick()
            if time.monotonic() >= self._next_snapshot:
                self._snapshot_safely()
        self._snapshot_safely(whole=True)

    def _snapshot_safely(self, *, whole: bool = False) -> None:
        """:meth:`_take_snapshot`, but a fault in it does not stop the run: the last snapshot
        is published again with the fault in ``error`` (and the next one tries again)."""
        try:
            self._take_snapshot(whole=whole)
        except Exception as exc:  # the console must never end the mission
            self._next_snapshot = time.monotonic() + self.update_period
            with self._changed:
                snap = dict(self._snapshot)
                snap["version"] = int(snap["version"]) + 1
                snap["error"] = (
                    f"the console could not take a snapshot: {type(exc).__name__}: {exc}"
                )
                snap["time"] = _num(self.sim.time)
                self._snapshot = snap
                self._changed.notify_all()

    # SimObserver callbacks (sim thread)

    def on_start(self, sim: Simulation) -> None:
        """Nothing (the first snapshot follows the setup)."""

    def on_event(self, event: dict[str, Any]) -> None:
        """Encode and publish the event."""
        if event.get("event") == "plan" and event.get("adopted"):
            self._adopted_time = float(event.get("time", self.sim.time))
        text = encode(event)
        with self.lock:
            self._events.append(text)

    def on_step(self, sim: Simulation) -> None:
        """Nothing (snapshots are taken by :meth:`run`)."""

    def on_end(self, result: RunResult) -> None:
        """Nothing."""

    # -- snapshots (sim thread) --------------------------------------------------------------

    def _remaining(self) -> str | None:
        """The remaining mission text, computed again only when the mission moved on."""
        base = self.sim.base
        key = (base.replans, len(base.reached), len(base.failed))
        if key != self._mission_key:
            assert base.planner is not None
            self._mission_key = key
            self._mission_text = base.planner.remaining_mission()
        return self._mission_text

    def _plan_body(self) -> dict[str, Any]:
        """The plan as the amend answer and the snapshot give it."""
        base = self.sim.base
        plan = base.last_plan
        return {
            "time": _num(self.sim.time),
            "routes": {r: list(v) for r, v in base.routes.items()},
            "assigned": dict(base.assigned),
            "cost": None if plan is None or plan.cost is None else _num(plan.cost),
            "optimal": bool(plan.optimal) if plan is not None else False,
            "unreachable": sorted({u.goal for u in plan.unreachable}) if plan else [],
            "replans": base.replans,
            "mission": self._remaining(),
        }

    def _etas(self, robot: str, route: Sequence[str]) -> list[float | None]:
        """Mission times the adopted plan expects ``robot`` at each goal of its route (the
        route is what is left of the plan's: a tail of it), None where it does not say."""
        plan = self.sim.base.adopted_plan
        planned = list(plan.routes.get(robot, [])) if plan is not None else []
        times = list(plan.times.get(robot, [])) if plan is not None else []
        k = len(planned) - len(route)
        if plan is None or k < 0 or planned[k:] != list(route) or len(times) != len(planned):
            return [None] * len(route)
        return [_num(self._adopted_time + t) for t in times[k:]]

    def _take_snapshot(self, *, whole: bool = False) -> None:
        """Publish the state (``whole``: the known map too, however recent its last copy)."""
        c0 = time.thread_time()
        sim, base = self.sim, self.sim.base
        now = time.monotonic()
        # due times on a fixed beat (not "now + period": steps would stretch every period)
        self._next_snapshot = max(self._next_snapshot + self.update_period, now)
        paths = self._paths(now, fresh=whole)
        plan = self._plan_body()
        robots: dict[str, Any] = {}
        for r in sim.robots:
            spec = sim.robot_specs[r.name]
            x, y, h = r.vehicle.display_pose
            route = plan["routes"].get(r.name, [])
            etas = self._etas(r.name, route)
            failed = r.state is RobotState.FAILED or r.name in base.failed
            robots[r.name] = {
                "pose": [_num(x), _num(y)],
                "heading": _num(math.degrees(h)),
                "state": "failed" if failed else r.state.value,
                "goal": None if failed else base.assigned.get(r.name),
                "route": route,
                "etas": etas,
                "eta": etas[-1] if etas else None,
                "path": paths.get(r.name, []),
                "kind": spec.kind,
                "body": [float(spec.body[0]), float(spec.body[1])],
                "sensor_range": float(spec.sensor_range),
                "sensor_fov": float(spec.sensor_fov),
                "distance": _num(r.vehicle.odometer),
            }
        key = (base.replans, len(base.reached), len(base.failed), len(base.goals))
        if key != self._goals_key:
            self._goals_key, self._goals = key, self._goal_states(plan)
        goals = self._goals
        shared = base.shared
        map_version = int(self._map.get("version", -1))
        new_map = None
        if int(shared.updates) != map_version and (now >= self._map_due or whole):
            self._map_due = now + self.map_period
            map_version = int(shared.updates)
            new_map = map_body(self.sim.base.shared, map_version)
        ox, oy, w, h = _world_extent(sim)
        snap = {
            "time": _num(sim.time),
            "paused": self._paused,
            "status": sim.status.value,
            "finished": sim.status is not SimStatus.RUNNING or self._stop.is_set(),
            "time_scale": self.time_scale,
            "scenario": sim.scenario.name,
            "world": {"origin": [ox, oy], "size": [w, h]},
            "map_version": map_version,
            "robots": robots,
            "goals": goals,
            "plan": {k: plan[k] for k in ("cost", "optimal", "unreachable", "replans")},
            "mission": plan["mission"],
            "failed": sorted(base.failed),
            "amendments": len(base.amendments),
        }
        self._publish(snap, new_map)
        self.snapshots += 1
        self.snapshot_cpu += time.thread_time() - c0

    def _paths(self, now: float, *, fresh: bool = False) -> dict[str, list[list[float]]]:
        """Each working robot's current path (rounded points), found again every
        :attr:`path_period` wall seconds, when an assignment changed, or ``fresh``."""
        base = self.sim.base
        key = tuple(sorted((r, g) for r, g in base.assigned.items() if g is not None))
        if fresh or now >= self._paths_due or key != self._paths_key:
            self._paths_due, self._paths_key = now + self.path_period, key
            self._path_cache = {
                r: np.round(np.asarray(pts, dtype=np.float64).reshape(-1, 2), 3).tolist()
                for r, pts in base.current_paths().items()
            }
        return self._path_cache

    def _goal_states(self, plan: Mapping[str, Any]) -> dict[str, Any]:
        base = self.sim.base
        assert base.planner is not None
        planned = {g for route in plan["routes"].values() for g in route}
        if self.sim.status is SimStatus.RUNNING:  # at the end a robot's last goal stays assigned
            planned |= {g for g in base.assigned.values() if g is not None}
        reached = {
            str(rec["goal"]): (str(rec["robot"]), float(rec["time"]))  # type: ignore[arg-type]
            for rec in base.reached
        }
        return goal_states(
            base.goals,
            unreachable=set(plan["unreachable"]),
            planned=planned,
            reached=reached,
            in_mission=set(base.planner.plannable.goals),
        )


def _world_extent(sim: Simulation) -> tuple[float, float, float, float]:
    """``(x0, y0, width, height)`` of the simulated world."""
    w = sim.world
    rows, cols = w.shape
    return (
        float(w.origin[0]),
        float(w.origin[1]),
        float(cols * w.resolution),
        float(rows * w.resolution),
    )
