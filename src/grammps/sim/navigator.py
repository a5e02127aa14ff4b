"""Local navigators: keep the vehicle safe, and follow the path planners' advice when it is safe.

:class:`LocalNavigator` is the protocol a user's navigator implements; :class:`ArcNavigator` is
the in-tree one. Every navigator cycle it gets a :class:`NavigatorView` (its pose, its own
perceived map, its goal, and the latest votes on its arcs, if any) and returns a
:class:`~grammps.sim.vehicle.Command`. It is free to ignore the advice: the planners always
advise from wherever the robot is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from grammps.sim import _kernels as K
from grammps.sim.vehicle import STOP, Arc, Command, VehicleParams, make_arcs

__all__ = ["ArcNavigator", "ArcNavigatorParams", "LocalNavigator", "NavigatorView", "body_cells"]

FArr = npt.NDArray[np.float64]
I8Arr = npt.NDArray[np.int8]


@dataclass(frozen=True)
class NavigatorView:
    """What a navigator knows at one cycle.

    Parameters
    ----------
    time
        Simulated time.
    pose
        ``(x, y, heading)``.
    speed
        Current speed (m/s, negative backward).
    local_map
        The robot's own perceived map: ``int8`` cells, ``2`` = obstacle, ``1`` = seen free,
        ``0`` = unknown (see :mod:`grammps.sim._kernels`), ``3`` = an obstacle other robots
        reported that it has not seen itself (:data:`grammps.sim.robot.HEARD`); every code
        from ``2`` up is an obstacle.
    origin, resolution
        Placement of ``local_map``.
    goal
        Where the robot is sent (None: stand by).
    votes
        The path planner's vote on each arc of the navigator's arc set, in ``[-1, 1]`` (higher
        is better; NaN: vetoed by the planner), or None when no advice has come.
    goal_tolerance
        How close to the goal counts as there.
    others
        The other robots' bodies as shared over the Intercom, rows ``x, y, heading,
        half_length, half_width``: obstacles too, wherever the sensor looks.
    aside
        The goal is a point out of the other robots' way, not a mission goal: no path planner
        advises on it, and how the vehicle ends up facing does not matter.
    """

    time: float
    pose: tuple[float, float, float]
    speed: float
    local_map: I8Arr
    origin: tuple[float, float]
    resolution: float
    goal: tuple[float, float] | None
    votes: FArr | None
    goal_tolerance: float = 1.0
    others: FArr | None = None
    aside: bool = False


@runtime_checkable
class LocalNavigator(Protocol):
    """A local navigator: keeps its vehicle safe and follows the advice when it is safe.

    The simulation makes one per robot (a navigator factory, ``factory(robot_spec)``; shipped:
    :class:`ArcNavigator`, and the user's own, ``docs/simulation.md``). Semantics every
    implementation keeps (``tests/contracts/test_navigator_contract.py``):

    * :meth:`setup` is called once, before any :meth:`tick`, with the vehicle's parameters; it
      returns the arcs (in the robot's frame) the path planners vote on, in a fixed order:
      :attr:`NavigatorView.votes` then has one vote per arc, in that order.
    * :meth:`tick` returns the :class:`~grammps.sim.vehicle.Command` for the next cycle, and
      does not change the view (nor its arrays). With no goal (``view.goal is None``) it
      returns a command of speed 0. The vehicle clips the command to its limits; whether the
      command is safe is the navigator's business (the simulation counts collisions).
    * :meth:`shutdown` is called once at the end; it releases what :meth:`setup` took.
    """

    def setup(self, vehicle: VehicleParams) -> list[Arc]:
        """Prepare for this vehicle; return the arcs the path planners should vote on."""
        ...

    def tick(self, view: NavigatorView) -> Command:
        """The command for the next cycle."""
        ...

    def shutdown(self) -> None:
        """Release whatever :meth:`setup` took."""
        ...


@dataclass(frozen=True)
class ArcNavigatorParams:
    """Parameters of :class:`ArcNavigator`.

    Parameters
    ----------
    lookahead
        Length of the arcs (default: the larger of 2 vehicle lengths and 3 s at top speed).
    margin
        Clearance kept around the body when checking arcs, metres.
    stop_distance
        An arc is vetoed when it is clear for less than this (plus the braking distance).
    slow_distance
        Below this much clear arc ahead the vehicle slows down in proportion.
    vote_weight
        Cost of an arc voted ``-1`` over one voted ``+1`` (default: twice the lookahead, so
        that with the base's default vote scale an arc costs about what the path planner
        says it loses, counted along the arc's end).
    vote_fractions
        The forward arcs are also offered to the path planners cut to these fractions of their
        length (longest first). An arc the planner vetoes (it runs into a grown obstacle of
        the shared map) is judged by its longest cut that is not vetoed.
    veto_weight
        Extra cost per cut of an arc judged by a cut of it (default: a quarter of
        ``vote_weight``); an arc vetoed at every length costs a vote of -1 plus one more. The
        navigator's own check decides what is safe.
    turn_weight
        Cost per unit change of curvature (times the lookahead), against dithering.
    blocked_weight
        Cost per metre of an arc that is not clear.
    reverse_penalty
        Extra cost of backing up (cars), so they do it only when nothing forward is safe.
    backup_distance
        Once a car starts backing up it keeps going this far (metres) before looking forward
        again (default: one vehicle length), so it does not rock back and forth.
    stuck_time
        A vehicle that has a goal but has not moved ``stuck_headway`` metres in this many
        seconds squeezes through with ``squeeze_margin`` for as long.
    stuck_headway
        The headway (metres) that counts as moving, for ``stuck_time``.
    squeeze_margin
        The thin clearance margin of a squeeze (never more than ``margin``).
    turn_direction_weight
        Cost per radian of change in driving direction (omni robots), beside ``turn_weight``.
    reverse_stop_distance
        A backward arc is safe when it is clear for this long (at most ``stop_distance``).
    backup_unknown_after
        A car blocked for longer than this (seconds) may back up into unknown space too (only
        into space seen free before).
    three_point_weight
        Cost per unit change of curvature (times the arc length) of a backward arc away from
        the one that turns the way the best forward arc wants to go (a three-point turn).
    turn_commit_time
        Once a car backs up for a three-point turn, it keeps turning that way for up to this
        many seconds (a multi-point turn): forward it takes only arcs that are straight or
        turn that way (the sharpest preferred, by ``three_point_weight``), and it backs up
        again, turning the other way, when none of them is safe. It turns toward the goal
        when the goal is inside a turning circle, else the way the votes' best forward arc
        turns. The turn ends as soon as the goal is out of the turning circles and the arc
        the votes like best among the forward ones is clear for its whole length. Without
        this a car in a tight spot rocks between two poses for ever, because the votes change
        their mind at each end of the rocking. 0: no commitment.
    min_speed_fraction
        The slowest the vehicle slows to for a short clear length, as a share of its top speed.
    creep_speed
        The speed (m/s) it may always creep at, however little of the arc is clear.
    approach_fraction, approach_time
        Near the goal it drives no faster than ``max(approach_fraction * top speed,
        distance to the goal / approach_time)``.
    reverse_speed_fraction
        Backing up, at most this share of the top speed.
    aside_turn_weight
        A car sent aside weighs how far from facing the point each arc leaves it by this times
        its turning radius per radian.
    """

    lookahead: float | None = None
    vote_weight: float | None = None
    vote_fractions: tuple[float, ...] = (0.5, 0.25)
    veto_weight: float | None = None
    margin: float = 0.2
    stop_distance: float = 1.0
    slow_distance: float = 4.0
    turn_weight: float = 0.6
    blocked_weight: float = 1.0
    reverse_penalty: float = 20.0
    backup_distance: float | None = None
    stuck_time: float = 5.0
    stuck_headway: float = 0.5
    squeeze_margin: float = 0.05
    turn_direction_weight: float = 0.5
    reverse_stop_distance: float = 1.0
    backup_unknown_after: float = 3.0
    three_point_weight: float = 5.0
    turn_commit_time: float = 30.0
    min_speed_fraction: float = 0.15
    creep_speed: float = 0.25
    approach_fraction: float = 0.3
    approach_time: float = 2.0
    reverse_speed_fraction: float = 0.5
    aside_turn_weight: float = 0.5

    def __post_init__(self) -> None:
        if self.lookahead is not None and not self.lookahead > 0:
            raise ValueError("lookahead must be > 0")
        if not all(0 < f < 1 for f in self.vote_fractions) or list(self.vote_fractions) != sorted(
            self.vote_fractions, reverse=True
        ):
            raise ValueError("vote_fractions must be decreasing, each in (0, 1)")
        for name in ("vote_weight", "veto_weight"):
            v = getattr(self, name)
            if v is not None and not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be >= 0")
        for name in (
            "margin",
            "stop_distance",
            "slow_distance",
            "turn_weight",
            "blocked_weight",
            "reverse_penalty",
            "stuck_time",
            "stuck_headway",
            "squeeze_margin",
            "turn_direction_weight",
            "reverse_stop_distance",
            "backup_unknown_after",
            "three_point_weight",
            "turn_commit_time",
            "creep_speed",
            "aside_turn_weight",
        ):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be >= 0")
        for name in ("min_speed_fraction", "approach_fraction", "reverse_speed_fraction"):
            v = getattr(self, name)
            if not 0 < v <= 1:
                raise ValueError(f"{name} must be in (0, 1]")
        if not (self.approach_time > 0 and math.isfinite(self.approach_time)):
            raise ValueError("approach_time must be > 0")


class ArcNavigator:
    """An arc-based local navigator.

    Each cycle it lays its arcs from the current pose over its perceived map, vetoes those whose
    swept body (plus ``margin``) hits an obstacle before ``stop_distance`` plus the braking
    distance, and among the safe ones takes the arc the votes like best, plus costs for turning
    and for the part of the arc that is not clear. Without votes it heads for its goal in a
    straight line, as far as that is safe. It slows down as the clear length of the chosen arc
    (and of the arcs next to it) shrinks and stops when no arc is safe (a car first tries to
    back up).

    The path planners' votes (:func:`grammps.paths.votes.arc_votes`, in ``[-1, 1]``, NaN for a
    vetoed arc) become costs: ``vote_weight * (1 - vote) / 2``. The grown planning map vetoes
    more than the navigator's own fine map does (a gap a car can take may be closed on it), so
    a vetoed arc is not ruled out: it is judged by its longest cut the planner does not veto
    (see :class:`ArcNavigatorParams`).
    """

    def __init__(self, params: ArcNavigatorParams | None = None) -> None:
        self.params = params or ArcNavigatorParams()
        self._vehicle: VehicleParams | None = None
        self._arcs: list[Arc] = []
        self._local: FArr = np.zeros((0, 0, 4))
        self._last = 0
        self.vetoed = 0
        self.chosen: int | None = None
        self._backing = 0.0  # metres of backing up still to do
        self._backing_arc = -1
        self._t_last: float | None = None
        self._blocked_since: float | None = None
        self._history: list[tuple[float, float, float]] = []
        self._tight_until = -math.inf
        #: a multi-point turn under way: its direction (+1 left, -1 right), until when, and
        #: for which goal
        self._turn_sign = 0.0
        self._turn_until = -math.inf
        self._turn_goal: tuple[float, float] | None = None

    @property
    def arcs(self) -> list[Arc]:
        """The arcs it drives (after :meth:`setup`)."""
        return self._arcs

    @property
    def vote_arcs(self) -> list[Arc]:
        """The arcs the path planners vote on (after :meth:`setup`): every driven arc, then
        the forward ones cut to each of ``vote_fractions`` of their length."""
        return self._vote_arcs

    def setup(self, vehicle: VehicleParams) -> list[Arc]:
        """Build the arc set for this vehicle."""
        self._vehicle = vehicle
        look = self.params.lookahead or max(2.0 * vehicle.length, 3.0 * vehicle.max_speed)
        self._arcs = make_arcs(vehicle, look)
        self._vote_weight = (
            self.params.vote_weight if self.params.vote_weight is not None else 2.0 * look
        )
        self._veto_weight = (
            self.params.veto_weight
            if self.params.veto_weight is not None
            else 0.25 * self._vote_weight
        )
        n = max(a.samples.shape[0] for a in self._arcs)
        local = np.zeros((len(self._arcs), n, 4))
        for i, a in enumerate(self._arcs):
            k = a.samples.shape[0]
            local[i, :k] = a.samples
            local[i, k:] = a.samples[-1]
        self._local = local
        self._lengths = np.array([a.length for a in self._arcs])
        self._nsamp = np.array([a.samples.shape[0] for a in self._arcs])
        self._reverse = np.array([a.reverse for a in self._arcs])
        self._kappa = np.array([a.curvature for a in self._arcs])
        self._direc = np.array([a.direction for a in self._arcs])
        self._last = int(np.argmin([abs(a.curvature) + abs(a.direction) for a in self._arcs]))
        fwd = [i for i, a in enumerate(self._arcs) if not a.reverse]
        self._neighbours = _neighbours(self._arcs)
        n = len(self._arcs)
        #: per cut, the vote index of each driven arc's cut (-1: backward arcs are not cut)
        self._cuts = np.full((len(self.params.vote_fractions), n), -1, dtype=np.int64)
        self._vote_arcs = list(self._arcs)
        for k, frac in enumerate(self.params.vote_fractions):
            self._cuts[k, fwd] = len(self._vote_arcs) + np.arange(len(fwd))
            self._vote_arcs += [_cut(self._arcs[i], frac) for i in fwd]
        return self._vote_arcs

    def shutdown(self) -> None:
        """Nothing to release."""

    def _free_length(
        self, free_n: npt.NDArray[np.int64], rows: npt.NDArray[np.int64] | None = None
    ) -> FArr:
        """Clear length of each arc from the number of its leading clear samples."""
        idx = np.arange(len(self._arcs)) if rows is None else rows
        k = np.minimum(free_n, self._nsamp[idx])
        s = self._local[idx, np.maximum(k - 1, 0), 0]
        out: FArr = np.where(k == 0, 0.0, np.where(k >= self._nsamp[idx], self._lengths[idx], s))
        return out

    def _poses(self, pose: tuple[float, float, float]) -> FArr:
        x, y, h = pose
        c, s = math.cos(h), math.sin(h)
        loc = self._local
        out = np.empty((*loc.shape[:2], 3))
        out[..., 0] = x + c * loc[..., 1] - s * loc[..., 2]
        out[..., 1] = y + s * loc[..., 1] + c * loc[..., 2]
        out[..., 2] = h + loc[..., 3]
        return out

    def tick(self, view: NavigatorView) -> Command:
        """Choose an arc and a speed."""
        veh = self._vehicle
        if veh is None:
            raise RuntimeError("ArcNavigator.tick before setup")
        if view.goal is None:
            self.chosen = None
            return STOP
        p = self.params
        margin = self._margin(view)
        if view.others is not None and view.others.shape[0]:
            view = replace(view, local_map=_with_bodies(view, view.others))
        poses = self._poses(view.pose)
        ox, oy = view.origin
        free_n = K.arcs_free(
            view.local_map,
            K.OBSTACLE,
            ox,
            oy,
            view.resolution,
            poses,
            veh.half_length + margin,
            veh.half_width + margin,
        )
        lengths = self._lengths
        free = self._free_length(free_n)
        reverse = self._reverse
        if (
            reverse.any()
            and not (
                free[~reverse]
                >= np.minimum(lengths[~reverse], p.stop_distance + view.speed**2 / (2 * veh.accel))
            ).any()
        ):
            # backing up: only into space seen free (the sensor does not look back)
            stuck = (
                self._blocked_since is not None
                and view.time - self._blocked_since > p.backup_unknown_after
            )
            # after a while stuck, unknown space is good enough (obstacles still are not)
            seen = (
                view.local_map
                if stuck
                else np.where(view.local_map == K.FREE, 0, K.OBSTACLE).astype(np.int8)
            )
            back = K.arcs_free(
                seen,
                K.OBSTACLE,
                ox,
                oy,
                view.resolution,
                poses[reverse],
                veh.half_length + margin,
                veh.half_width + margin,
            )
            idx = np.flatnonzero(reverse)
            free[idx] = self._free_length(back, idx)
        braking = view.speed**2 / (2 * veh.accel)
        need = np.where(
            reverse,
            min(p.stop_distance, p.reverse_stop_distance),
            np.minimum(lengths, p.stop_distance + braking),
        )
        safe = free >= need - 1e-9
        self.vetoed = int((~safe).sum())
        if not safe.any():
            self.chosen = None
            if self._blocked_since is None:
                self._blocked_since = view.time
            return STOP
        self._blocked_since = None
        score = self._advice(view, poses)
        inside = veh.kind == "car" and self._inside_turn(view, veh.turn_radius)
        if inside:
            # the goal is inside a turning circle: no arc reaches it, and following the votes
            # would orbit it; drive straight on until it is out
            score = np.array([abs(a.curvature) * a.length for a in self._arcs])
        kappa = self._kappa
        direc = self._direc
        last = self._arcs[self._last]
        turn = (
            np.abs(kappa - last.curvature) * lengths
            + np.abs(_wrap(direc - last.direction)) * p.turn_direction_weight
        )
        advice = score
        score = score + p.turn_weight * turn + p.blocked_weight * (lengths - free)
        score = score + np.where(reverse, p.reverse_penalty, 0.0)
        forward_ok = safe & ~reverse
        turning = self._turning(view, advice, safe, free, inside)
        if turning:
            # a multi-point turn: forward only straight on or the committed way, sharpest first
            kmax = float(np.abs(kappa).max())
            along = ~reverse & (kappa * self._turn_sign >= -1e-9)
            forward_ok = forward_ok & along
            score = score + np.where(
                along, p.three_point_weight * np.abs(kappa - self._turn_sign * kmax) * lengths, 0.0
            )
        if not forward_ok.any() and self._backing <= 0 and reverse.any():
            # a three-point turn: back up turning the way the best forward arc wants to go
            # (the committed way, while a multi-point turn lasts)
            fwd = np.flatnonzero(~reverse)
            want = (
                self._turn_sign
                if turning
                else self._goal_side(view)
                if inside
                else float(kappa[fwd[int(np.argmin(advice[fwd]))]])
            )
            back_k = (
                -math.copysign(1.0, want) * float(np.abs(kappa).max()) if abs(want) > 1e-9 else 0.0
            )
            score = score + np.where(
                reverse, p.three_point_weight * np.abs(kappa - back_k) * lengths, 0.0
            )
            if not turning and abs(want) > 1e-9 and p.turn_commit_time > 0:
                self._turn_sign = math.copysign(1.0, want)
                self._turn_until = view.time + p.turn_commit_time
                self._turn_goal = view.goal
                turning = True  # this first backing up already turns the committed way
        dt = self._dt(view)
        continuing = self._backing > 0 and bool(safe[self._backing_arc])
        if continuing:
            allowed = np.zeros_like(safe)
            allowed[self._backing_arc] = True
            self._backing -= abs(view.speed) * dt
        else:
            self._backing = 0.0
            back_ok = safe & reverse
            if turning:  # backing up turns the same way round: the other lock, or straight
                back_ok = back_ok & (kappa * self._turn_sign <= 1e-9)
                if not (forward_ok.any() or back_ok.any()):
                    # no move turns that way round: give the turn up, drive as without it
                    self._turn_sign, self._turn_until, self._turn_goal = 0.0, -math.inf, None
                    forward_ok, back_ok = safe & ~reverse, safe & reverse
            allowed = forward_ok if forward_ok.any() else back_ok if back_ok.any() else safe
        score = np.where(allowed, score, np.inf)
        if not np.isfinite(score).any():
            self.chosen = None
            return STOP
        i = int(np.argmin(score))
        self.chosen, self._last = i, i
        arc = self._arcs[i]
        # a body that turns sweeps more between the arcs' samples than the samples show: by
        # an arc that grazes something, judge the clearance by the neighbouring arcs too
        near = self._neighbours[i]
        clear = float(min(free[i], free[near].min(initial=math.inf))) - p.stop_distance
        v = veh.max_speed * min(1.0, max(p.min_speed_fraction, clear / p.slow_distance))
        # never faster than it can stop within the clear part of the arc
        v = min(v, max(p.creep_speed, math.sqrt(2.0 * veh.accel * max(0.0, clear))))
        if view.goal is not None:
            d_goal = math.dist(view.pose[:2], view.goal)
            v = min(v, max(p.approach_fraction * veh.max_speed, d_goal / p.approach_time))
        if arc.reverse:
            if not continuing:
                self._backing = p.backup_distance or veh.length
                self._backing_arc = i
            return Command(-min(v, p.reverse_speed_fraction * veh.max_speed), arc.curvature, 0.0)
        return Command(v, arc.curvature, arc.direction)

    def _turning(self, view: NavigatorView, advice: FArr, safe: npt.NDArray[np.bool_],
                 free: FArr, inside: bool) -> bool:  # fmt: skip
        """Whether a multi-point turn is under way (``turn_commit_time``); ends it when its
        time is up, the goal changed, or the goal is out of the turning circles and the forward
        arc the votes like best is safe and clear for its whole length."""
        if self._turn_sign == 0.0:
            return False
        fwd = np.flatnonzero(~self._reverse)
        best = fwd[int(np.argmin(advice[fwd]))]
        if (
            view.time >= self._turn_until
            or view.goal != self._turn_goal
            or (not inside and safe[best] and free[best] >= self._lengths[best] - 1e-9)
        ):
            self._turn_sign, self._turn_until, self._turn_goal = 0.0, -math.inf, None
            return False
        return True

    @staticmethod
    def _goal_side(view: NavigatorView) -> float:
        """+1 when the goal is to the left of the heading, -1 to the right (0: none)."""
        if view.goal is None:
            return 0.0
        x, y, h = view.pose
        cross = math.cos(h) * (view.goal[1] - y) - math.sin(h) * (view.goal[0] - x)
        return float(np.sign(cross))

    @staticmethod
    def _inside_turn(view: NavigatorView, radius: float) -> bool:
        if view.goal is None:
            return False
        x, y, h = view.pose
        gx, gy = view.goal
        nx, ny = -math.sin(h), math.cos(h)
        margin = view.goal_tolerance
        for side in (1.0, -1.0):
            cx, cy = x + side * radius * nx, y + side * radius * ny
            if math.hypot(gx - cx, gy - cy) < radius - margin:
                return True
        return False

    def _margin(self, view: NavigatorView) -> float:
        """The clearance margin: the normal one, or a thin one for a while after the vehicle
        has made no headway for ``stuck_time`` seconds (a squeeze between rocks)."""
        p = self.params
        x, y = view.pose[0], view.pose[1]
        hist = self._history
        hist.append((view.time, x, y))
        while hist and hist[0][0] < view.time - p.stuck_time:
            hist.pop(0)
        if view.time < self._tight_until:
            return min(p.margin, p.squeeze_margin)
        span = hist[-1][0] - hist[0][0]
        moved = max(math.hypot(a - x, b - y) for _, a, b in hist)
        if span >= p.stuck_time - 1e-9 and moved < p.stuck_headway:
            self._tight_until = view.time + p.stuck_time
            hist.clear()
            return min(p.margin, p.squeeze_margin)
        return p.margin

    def _dt(self, view: NavigatorView) -> float:
        dt = view.time - self._t_last if self._t_last is not None else 0.0
        self._t_last = view.time
        return max(0.0, dt)

    def _advice(self, view: NavigatorView, poses: FArr) -> FArr:
        """The votes as costs (0 for a vote of +1); a straight-line fallback without votes.

        An arc that the path planner vetoes is judged by its longest cut that is not vetoed,
        plus ``veto_weight`` per cut (see :class:`ArcNavigatorParams`).
        """
        votes = view.votes
        n = len(self._arcs)
        if (
            votes is not None
            and votes.shape[0] == len(self._vote_arcs)
            and np.isfinite(votes).any()
        ):
            w, veto = self._vote_weight, self._veto_weight
            out: FArr = np.full(n, w + veto * (1 + self._cuts.shape[0]))
            done = np.zeros(n, dtype=bool)
            levels = [votes[:n]] + [
                np.where(cut >= 0, votes[np.maximum(cut, 0)], np.nan) for cut in self._cuts
            ]
            for k, v in enumerate(levels):
                use = ~done & np.isfinite(v)
                out[use] = 0.5 * w * (1.0 - v[use]) + k * veto
                done |= use
            return out
        assert view.goal is not None
        gx, gy = view.goal
        d = np.hypot(poses[..., 0] - gx, poses[..., 1] - gy).min(axis=1)
        veh = self._vehicle
        if view.aside and veh is not None and veh.turn_radius > 0:
            # a car sent out of the others' way: also how far from facing the point each arc
            # leaves it (a point behind is reached by turning, not by rocking straight back
            # and forth)
            end = poses[np.arange(n), self._nsamp - 1]
            bearing = np.arctan2(gy - end[:, 1], gx - end[:, 0])
            d = d + self.params.aside_turn_weight * veh.turn_radius * np.abs(
                _wrap(bearing - end[:, 2])
            )
        out = np.asarray(d - d.min(), dtype=np.float64)
        return out


def _neighbours(arcs: list[Arc]) -> list[npt.NDArray[np.int64]]:
    """Each arc's neighbours: the arcs of the same direction of travel next to it in
    curvature (cars) or in direction, all around (omni robots)."""
    out: list[npt.NDArray[np.int64]] = []
    for i, a in enumerate(arcs):
        same = [j for j, b in enumerate(arcs) if b.reverse == a.reverse and j != i]
        if all(abs(b.curvature) < 1e-12 for b in arcs):
            # straight lines in several directions: the two closest directions
            gap = [abs(_wrap(np.array(arcs[j].direction - a.direction)).item()) for j in same]
            order = np.argsort(gap, kind="stable")[:2]
            out.append(np.array([same[k] for k in order], dtype=np.int64))
            continue
        lower = [j for j in same if arcs[j].curvature < a.curvature]
        upper = [j for j in same if arcs[j].curvature > a.curvature]
        pick = []
        if lower:
            pick.append(max(lower, key=lambda j: arcs[j].curvature))
        if upper:
            pick.append(min(upper, key=lambda j: arcs[j].curvature))
        out.append(np.array(pick, dtype=np.int64))
    return out


def _cut(arc: Arc, fraction: float) -> Arc:
    """The first ``fraction`` of an arc (at least its first sample)."""
    keep = arc.samples[:, 0] <= fraction * arc.length + 1e-9
    keep[0] = True
    return Arc(arc.curvature, arc.direction, arc.reverse, arc.samples[keep])


def body_cells(
    shape: tuple[int, int],
    origin: tuple[float, float],
    resolution: float,
    body: tuple[float, float, float, float, float],
    grow: float = 0.0,
) -> tuple[slice, slice, npt.NDArray[np.bool_]] | None:
    """The raster cells a body covers: its bounding window and the mask within it.

    ``body`` is ``(x, y, heading, half_length, half_width)``; a cell counts when its centre
    lies within the rectangle grown by ``grow`` plus half a cell (so every cell the body
    touches counts). None when the body is off the raster.
    """
    rows, cols = shape
    ox, oy = origin
    res = resolution
    x, y, h, hl, hw = body
    hl, hw = hl + grow + res / 2, hw + grow + res / 2
    reach = hl + hw
    r0 = max(0, math.floor((y - reach - oy) / res))
    r1 = min(rows, math.ceil((y + reach - oy) / res) + 1)
    c0 = max(0, math.floor((x - reach - ox) / res))
    c1 = min(cols, math.ceil((x + reach - ox) / res) + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    rr, cc = np.mgrid[r0:r1, c0:c1]
    px = ox + (cc + 0.5) * res - x
    py = oy + (rr + 0.5) * res - y
    lx = math.cos(h) * px + math.sin(h) * py
    ly = -math.sin(h) * px + math.cos(h) * py
    inside: npt.NDArray[np.bool_] = (np.abs(lx) <= hl) & (np.abs(ly) <= hw)
    return slice(r0, r1), slice(c0, c1), inside


def _with_bodies(view: NavigatorView, bodies: FArr) -> I8Arr:
    """A copy of the view's map with the other robots' bodies marked as obstacles."""
    local = view.local_map.copy()
    for x, y, h, hl, hw in bodies.tolist():
        cells = body_cells(local.shape, view.origin, view.resolution, (x, y, h, hl, hw))
        if cells is not None:
            rs, cs, inside = cells
            local[rs, cs][inside] = K.OBSTACLE
    return local


def _wrap(a: FArr) -> FArr:
    out: FArr = (a + math.pi) % (2 * math.pi) - math.pi
    return out
