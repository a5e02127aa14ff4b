"""The figure of a run, in the style of the paper's figures.

Obstacle cells some robot knew by the end (seen, or in the prior) dark; true obstacles no robot
ever saw faint; the paths driven, solid, one colour per robot, from a dot at the start; the
current plans dashed (the path planner's path to the next goal, then dotted legs through the
rest of the route); goals as stars (reached: filled, unreachable: crossed out); robots drawn by
kind (cars as boxes with a nose, omni robots as discs) at their final heading, failed robots
crossed; at each robot's final pose a marker and a label saying why it stopped there (done,
idle, failed, still driving). The title counts the plans and the goals traded between robots.
Labels carry a white outline and are placed clear of each other, of the goals and of the robots.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon, Wedge
from matplotlib.text import Annotation
from matplotlib.transforms import Bbox

from grammps.sim.result import Frame, RobotRecord, RunResult, WorldRecord

__all__ = [
    "ROBOT_COLORS",
    "EndState",
    "end_states",
    "final_frame",
    "plot_frame",
    "plot_run",
    "save_figure",
]

#: one colour per robot, in team order
ROBOT_COLORS = [
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
]

_UNSEEN = "#e2e2e2"  # a true obstacle no robot has seen
_KNOWN = "#262626"  # an obstacle cell the robots know
_GOLD = "#ffd700"  # a reached goal
_UNREACHABLE = "#a50026"
_AMENDED = "#7b1fa2"  # what an amendment brought: new goals, the robots' places at the time
_DROPPED = "#9e9e9e"  # a goal an amendment took out of the mission
_SENSOR_ALPHA = 0.07
#: end-of-run markers: kind -> (marker, colour, legend text)
_END_STYLE: dict[str, tuple[str, str, str]] = {
    "done": ("o", "#000000", "ended: done"),
    "idle": ("s", "#555555", "ended: idle"),
    "failed": ("X", "#000000", "ended: failed"),
    "active": ("D", "#f0027f", "ended: still going"),
}
_OUTLINE = [patheffects.withStroke(linewidth=3.0, foreground="white")]
_LAYER_CMAP = ListedColormap([_UNSEEN, _KNOWN])

BArr = npt.NDArray[np.bool_]
FArr = npt.NDArray[np.float64]


def _color(i: int) -> str:
    return ROBOT_COLORS[i % len(ROBOT_COLORS)]


def _colors(result: RunResult) -> dict[str, str]:
    return {r.name: _color(i) for i, r in enumerate(result.robots)}


# -- state at the end and at a frame ---------------------------------------------------------


def final_frame(result: RunResult) -> Frame:
    """The run's end as a :class:`~grammps.sim.result.Frame` (snapshots are taken every
    ``sim.frame_period`` seconds, so the last recorded one is usually before the end)."""
    return Frame(
        time=result.sim_time,
        poses=dict(result.final_poses),
        states=dict(result.states),
        routes={k: list(v) for k, v in result.routes.items()},
        known=result.world.discovered,
        reached=frozenset(str(g["goal"]) for g in result.summary.get("goals_reached", [])),
        paths={k: list(v) for k, v in result.paths.items()},
    )


def _is_final(result: RunResult, frame: Frame) -> bool:
    return frame.time >= result.sim_time - 1e-9


def _unreachable_at(result: RunResult, time: float) -> set[str]:
    """The goals the planner called unreachable and not reachable again by ``time``."""
    out: set[str] = set()
    for e in result.events:
        if float(e.get("time", 0.0)) > time + 1e-9:
            continue
        if e.get("event") == "unreachable":
            out.add(str(e["goal"]))
        elif e.get("event") == "reachable_again":
            out.discard(str(e["goal"]))
    return out


def _amendments(result: RunResult) -> list[dict[str, Any]]:
    """The ``amended`` events of the run, in time order."""
    return [e for e in result.events if e.get("event") == "amended"]


def _added(result: RunResult) -> dict[str, float]:
    """Goals an amendment brought -> when."""
    out: dict[str, float] = {}
    for e in _amendments(result):
        for g in e.get("goals", []):
            out.setdefault(str(g["name"]), float(e.get("time", 0.0)))
    return out


def _dropped_at(result: RunResult, time: float) -> set[str]:
    """Goals taken out of the mission by the amendments up to ``time`` (and not named again
    by a later one)."""
    out: set[str] = set()
    for e in _amendments(result):
        if float(e.get("time", 0.0)) > time + 1e-9:
            break
        out -= {str(g["name"]) for g in e.get("goals", [])}
        out |= {str(g) for g in e.get("dropped", [])}
    return out


def _draw_amendments(ax: Axes, result: RunResult, fontsize: float = 8.5) -> None:
    """Each amendment: where every robot was at its time (a diamond on its track), and its
    time, text and what it dropped and added, in a box at the top left of the map."""
    notes = []
    for k, e in enumerate(_amendments(result)):
        t = float(e.get("time", 0.0))
        for name, tr in result.tracks.items():
            if tr.ndim != 2 or not len(tr):
                continue
            i = min(int(np.searchsorted(tr[:, 0], t + 1e-9, side="right")), len(tr)) - 1
            (mark,) = ax.plot(
                tr[max(i, 0), 1],
                tr[max(i, 0), 2],
                marker="D",
                markersize=7,
                markerfacecolor="white",
                markeredgecolor=_AMENDED,
                markeredgewidth=2.0,
                linestyle="none",
                zorder=6,
            )
            mark.set_gid(f"amendment:{k}:{name}")
        what = []
        if e.get("dropped"):
            what.append("dropped " + ", ".join(map(str, e["dropped"])))
        if e.get("goals"):
            what.append("added " + ", ".join(str(g["name"]) for g in e["goals"]))
        tail = f" ({'; '.join(what)})" if what else ""
        notes.append(f"amended at t = {t:.0f} s: {e.get('mission', '')}{tail}")
    if notes:
        box = ax.annotate(
            "\n".join(notes),
            (0.01, 0.99),
            xycoords="axes fraction",
            va="top",
            ha="left",
            fontsize=fontsize,
            color=_AMENDED,
            zorder=11,
            bbox={"boxstyle": "round,pad=0.3", "facecolor": "white", "alpha": 0.85,
                  "edgecolor": _AMENDED},
        )  # fmt: skip
        box.set_gid("amendments")


def _unreachable_final(result: RunResult) -> set[str]:
    return set(map(str, result.summary.get("unreachable", []))) | _unreachable_at(
        result, result.sim_time
    )


def _count(result: RunResult, kind: str) -> int:
    counts = result.summary.get("event_counts")
    if isinstance(counts, Mapping) and kind in counts:
        return int(counts[kind])
    return sum(1 for e in result.events if e.get("event") == kind)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _failure_time(result: RunResult, robot: str) -> float | None:
    for e in result.events:
        if e.get("event") == "robot_failed" and e.get("robot") == robot:
            return float(e.get("time", 0.0))
    return None


@dataclass(frozen=True)
class EndState:
    """Why a robot stopped where it did.

    ``kind``: ``done`` (the mission was completed), ``idle`` (nothing it could do was left,
    or waiting at a goal), ``failed``, or ``active`` (still driving when the run ended);
    ``label``: a short text for the figure, starting with the robot's name.
    """

    kind: str
    label: str


def end_states(result: RunResult) -> dict[str, EndState]:
    """How each robot ended the run (see :class:`EndState`), from the summary and events."""
    failed = set(result.summary.get("failed_robots", []))
    visits: dict[str, int] = {}
    for g in result.summary.get("goals_reached", []):
        visits[str(g.get("robot"))] = visits.get(str(g.get("robot")), 0) + 1
    unreachable = sorted(_unreachable_final(result))
    out: dict[str, EndState] = {}
    for rec in result.robots:
        name, state = rec.name, result.states.get(rec.name, "")
        route = result.routes.get(name, [])
        if name in failed or state == "failed":
            t = _failure_time(result, name)
            out[name] = EndState(
                "failed", f"{name} failed" + ("" if t is None else f" at t = {t:.0f} s")
            )
        elif result.completed:
            out[name] = EndState("done", f"{name} done, {_plural(visits.get(name, 0), 'visit')}")
        elif state in ("idle", "aside"):
            why = ""
            if len(unreachable) == 1:
                why = f": {unreachable[0]} unreachable"
            elif unreachable:
                why = f": {len(unreachable)} goals unreachable"
            out[name] = EndState("idle", f"{name} idle{why}")
        elif state == "at_goal":
            at = f" at {route[0]}" if route else ""
            out[name] = EndState("idle", f"{name} waiting{at}")
        else:
            to = f" to {route[0]}" if route else ""
            out[name] = EndState("active", f"{name} still {state}{to}")
    return out


# -- drawing pieces --------------------------------------------------------------------------


def _layers(world: WorldRecord, known: BArr) -> FArr:
    """0 a true obstacle never seen, 1 an obstacle cell known; NaN free (and the world's border
    wall, which is left out)."""
    truth = np.asarray(world.truth, dtype=bool)
    seen = np.asarray(known, dtype=bool) & truth
    layer = np.full(truth.shape, np.nan)
    layer[truth] = 0.0
    layer[seen] = 1.0
    layer[0, :] = layer[-1, :] = np.nan
    layer[:, 0] = layer[:, -1] = np.nan
    return layer


def _car_outline(rec: RobotRecord, pose: tuple[float, float, float]) -> list[tuple[float, float]]:
    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    hl, hw = rec.length / 2, rec.width / 2
    body = [(-hl, -hw), (hl * 0.55, -hw), (hl, 0.0), (hl * 0.55, hw), (-hl, hw)]
    return [(x + c * dx - s * dy, y + s * dx + c * dy) for dx, dy in body]


class _RobotArtists:
    """One robot's artists, made once and moved to each pose: the sensor's field of view, a
    dot of a fixed size for robots a few pixels wide, the body (cars: a box with a nose, omni
    robots: a disc with a heading tick), and a cross when it failed."""

    def __init__(self, ax: Axes, rec: RobotRecord, color: str, world_width: float) -> None:
        self.rec = rec
        self.sensor: Circle | Wedge
        if rec.sensor_fov >= 359.9:
            self.sensor = Circle((0.0, 0.0), rec.sensor_range, facecolor=color, edgecolor="none")
        else:
            self.sensor = Wedge(
                (0.0, 0.0), rec.sensor_range, 0.0, rec.sensor_fov, facecolor=color, edgecolor="none"
            )
        self.sensor.set_alpha(_SENSOR_ALPHA)
        self.sensor.set_zorder(2)
        ax.add_patch(self.sensor)
        small = max(rec.length, rec.width) < 0.025 * world_width
        (self.dot,) = ax.plot(
            [],
            [],
            marker="o",
            markersize=8,
            color=color,
            markeredgecolor="black",
            linestyle="none",
            zorder=6,
            visible=small,
        )
        self.small = small
        self.body: Polygon | Circle
        if rec.kind == "car":
            self.body = Polygon(
                _car_outline(rec, (0.0, 0.0, 0.0)),
                closed=True,
                facecolor=color,
                edgecolor="black",
                linewidth=0.8,
                zorder=6,
            )
        else:
            self.body = Circle(
                (0.0, 0.0),
                max(rec.length, rec.width) / 2,
                facecolor=color,
                edgecolor="black",
                linewidth=0.8,
                zorder=6,
            )
        self.body.set_gid(f"robot:{rec.name}")
        ax.add_patch(self.body)
        (self.tick,) = ax.plot([], [], color="black", linewidth=1.0, zorder=6)
        (self.cross,) = ax.plot([], [], color="black", linewidth=2.0, zorder=7)
        self.set_visible(False)

    def set_visible(self, on: bool) -> None:
        for a in (self.sensor, self.body, self.tick, self.cross):
            a.set_visible(on)
        self.dot.set_visible(on and self.small)

    def move(
        self, pose: tuple[float, float, float], failed: bool, *, sensors: bool, cross: bool
    ) -> None:
        rec = self.rec
        x, y, h = pose
        self.set_visible(True)
        self.sensor.set_center((x, y))
        if isinstance(self.sensor, Wedge):
            d = math.degrees(h)
            self.sensor.set_theta1(d - rec.sensor_fov / 2)
            self.sensor.set_theta2(d + rec.sensor_fov / 2)
        self.sensor.set_visible(sensors and not failed)
        self.dot.set_data([x], [y])
        r = max(rec.length, rec.width) / 2
        if isinstance(self.body, Polygon):
            self.body.set_xy(_car_outline(rec, pose))
            self.tick.set_data([], [])
        else:
            self.body.set_center((x, y))
            self.tick.set_data([x, x + 1.4 * r * math.cos(h)], [y, y + 1.4 * r * math.sin(h)])
        if failed and cross:
            d = 1.4 * r / math.sqrt(2)
            self.cross.set_data(
                [x - d, x + d, np.nan, x - d, x + d], [y - d, y + d, np.nan, y + d, y - d]
            )
        else:
            self.cross.set_data([], [])


class _FrameDrawing:
    """The artists of a run on one axes, made once; :meth:`draw` shows a frame.

    Static: the axes' limits and labels, the start dots, the goal labels, the legend. Moved or
    restyled by :meth:`draw`: the obstacle raster, the driven tracks up to the frame's time,
    the plans, the goal markers (to visit, reached, unreachable), the robots, the title and
    the robots' states beside the legend.
    """

    def __init__(
        self,
        result: RunResult,
        ax: Axes,
        *,
        fontsize: float = 10.0,
        legend: bool = True,
        sensors: bool = True,
        cross_failed: bool = True,
    ) -> None:
        self.result, self.ax = result, ax
        self.fontsize, self.sensors, self.cross_failed = fontsize, sensors, cross_failed
        self.colors = colors = _colors(result)
        world = result.world
        ext = world.extent
        self.image = ax.imshow(
            _layers(world, np.zeros_like(world.truth, dtype=bool)),
            origin="lower",
            extent=ext,
            cmap=_LAYER_CMAP,
            vmin=-0.5,
            vmax=1.5,
            interpolation="nearest",
            zorder=0,
        )
        self.image.set_gid("obstacles")
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)", fontsize=fontsize)
        ax.set_ylabel("y (m)", fontsize=fontsize)
        ax.tick_params(labelsize=fontsize - 1)
        self.tracks: dict[str, Line2D] = {}
        for name, tr in result.tracks.items():
            col = colors.get(name, "black")
            (self.tracks[name],) = ax.plot(
                [], [], color=col, linewidth=2.0, zorder=3, solid_capstyle="round"
            )
            if tr.ndim == 2 and len(tr):
                ax.plot(
                    tr[0, 1],
                    tr[0, 2],
                    marker="o",
                    markersize=6,
                    color=col,
                    markeredgecolor="black",
                    linestyle="none",
                    zorder=5,
                )
        self.next_path: dict[str, Line2D] = {}
        self.rest: dict[str, Line2D] = {}
        for rec in result.robots:
            col = colors[rec.name]
            (self.next_path[rec.name],) = ax.plot(
                [], [], linestyle=(0, (4, 2)), color=col, linewidth=1.4, zorder=4
            )
            (self.rest[rec.name],) = ax.plot(
                [], [], linestyle=(0, (1, 2)), color=col, linewidth=1.2, zorder=4
            )
        self.goal_marks: dict[str, Line2D] = {}
        self.goal_labels: dict[str, Annotation] = {}
        self.added = added = _added(result)
        for name, (x, y) in result.goals.items():
            new = name in added
            (mark,) = ax.plot(
                x,
                y,
                marker="*",
                markeredgecolor=_AMENDED if new else "black",
                markeredgewidth=2.0 if new else 1.0,
                linestyle="none",
                zorder=7,
            )
            mark.set_gid(f"goal:{name}")
            self.goal_marks[name] = mark
            label = ax.annotate(
                f"{name} (new at {added[name]:.0f} s)" if new else name,
                (x, y),
                xytext=(7, 4),
                textcoords="offset points",
                fontsize=fontsize - 1 if legend else fontsize,
                fontweight="bold",
                zorder=8,
                path_effects=_OUTLINE,
            )
            label.set_gid(f"goal-label:{name}")
            if new:
                label.set_color(_AMENDED)
            self.goal_labels[name] = label
        x0, x1 = ext[0], ext[1]
        self.robots = {
            rec.name: _RobotArtists(ax, rec, colors[rec.name], x1 - x0) for rec in result.robots
        }
        self.status: list[Annotation] = []
        self.unseen_label: Any = None
        if legend:
            ever = _unreachable_final(result) | {
                str(e["goal"]) for e in result.events if e.get("event") == "unreachable"
            }
            handles = _legend_handles(
                result,
                colors,
                set(),
                plans=True,
                unreachable=bool(ever),
                final=False,
                amended=bool(_amendments(result)),
            )
            leg = ax.legend(
                handles=handles,
                loc="upper left",
                bbox_to_anchor=(1.02, 1.0),
                borderaxespad=0.0,
                fontsize=fontsize,
                frameon=False,
            )
            self.unseen_label = next(
                t for t in leg.get_texts() if t.get_text() == "obstacle not yet seen"
            )
            n = len(result.robots)
            for i, rec in enumerate(result.robots):
                self.status.append(
                    ax.annotate(
                        "",
                        (1.02, 0.0),
                        xycoords="axes fraction",
                        xytext=(0, 1.5 * fontsize * (n - 1 - i)),
                        textcoords="offset points",
                        fontsize=fontsize,
                        fontweight="bold",
                        color=colors[rec.name],
                        va="bottom",
                        annotation_clip=False,
                    )
                )
        arrange_labels(ax)

    def draw(self, frame: Frame) -> None:
        """Show ``frame`` (the run up to ``frame.time``)."""
        result, ax = self.result, self.ax
        final = _is_final(result, frame)
        self.image.set_data(_layers(result.world, frame.known))
        for name, line in self.tracks.items():
            tr = result.tracks[name]
            if tr.ndim != 2 or not len(tr):
                continue
            n = int(np.searchsorted(tr[:, 0], frame.time + 1e-9, side="right"))
            line.set_data(tr[:n, 1], tr[:n, 2])
        for name in self.next_path:
            path = list(frame.paths.get(name, []))
            self.next_path[name].set_data([p[0] for p in path], [p[1] for p in path])
            rest = [result.goals[g] for g in frame.routes.get(name, []) if g in result.goals]
            if len(rest) < 2:
                rest = []
            self.rest[name].set_data([p[0] for p in rest], [p[1] for p in rest])
        unreachable = _unreachable_final(result) if final else _unreachable_at(result, frame.time)
        dropped = _dropped_at(result, result.sim_time if final else frame.time)
        for name, mark in self.goal_marks.items():
            shown = final or self.added.get(name, 0.0) <= frame.time + 1e-9
            mark.set_visible(shown)
            self.goal_labels[name].set_visible(shown)
            if name in dropped and name not in frame.reached:
                mark.set_marker("X")
                mark.set_markersize(11)
                mark.set_markerfacecolor(_DROPPED)
            elif name in unreachable:
                mark.set_marker("X")
                mark.set_markersize(11)
                mark.set_markerfacecolor(_UNREACHABLE)
            else:
                mark.set_marker("*")
                mark.set_markersize(15)
                mark.set_markerfacecolor(_GOLD if name in frame.reached else "white")
        failed = {k for k, v in frame.states.items() if v == "failed"}
        if final:
            failed |= set(result.summary.get("failed_robots", []))
        for name, art in self.robots.items():
            pose = frame.poses.get(name)
            if pose is None:
                art.set_visible(False)
                continue
            art.move(pose, name in failed, sensors=self.sensors, cross=self.cross_failed)
        ax.set_title(_frame_title(result, frame), fontsize=self.fontsize + 2)
        if self.status:
            for text, words in zip(self.status, _status_lines(result, frame), strict=True):
                text.set_text(words)
        if self.unseen_label is not None:
            self.unseen_label.set_text("obstacle never seen" if final else "obstacle not yet seen")


def _draw_end_marks(
    ax: Axes, result: RunResult, ends: Mapping[str, EndState], fontsize: float = 8.5
) -> None:
    for rec in result.robots:
        end = ends[rec.name]
        if rec.name not in result.final_poses:
            continue
        x, y, _ = result.final_poses[rec.name]
        marker, color, _ = _END_STYLE[end.kind]
        filled = end.kind == "failed"
        (mark,) = ax.plot(
            x,
            y,
            marker=marker,
            markersize=14 if filled else 15,
            markerfacecolor=color if filled else "none",
            markeredgecolor="white" if filled else color,
            markeredgewidth=1.2 if filled else 2.2,
            linestyle="none",
            zorder=9,
        )
        mark.set_gid(f"end:{rec.name}")
        label = ax.annotate(
            end.label,
            (x, y),
            xytext=(12, 6),
            textcoords="offset points",
            fontsize=fontsize,
            zorder=10,
            path_effects=_OUTLINE,
        )
        label.set_gid(f"end-label:{rec.name}")


def _legend_handles(
    result: RunResult,
    colors: Mapping[str, str],
    failed: set[str],
    *,
    plans: bool,
    unreachable: bool,
    ends: Iterable[str] = (),
    final: bool = True,
    to_visit: bool = True,
    amended: bool = False,
) -> list[Any]:
    handles: list[Any] = [
        Line2D(
            [],
            [],
            color=colors[r.name],
            linewidth=2.5,
            marker="o" if r.kind != "car" else "s",
            markeredgecolor="black",
            label=f"{r.name} ({r.kind}{', failed' if r.name in failed else ''})",
        )
        for r in result.robots
    ]
    handles += [
        Patch(facecolor=_KNOWN, label="obstacle known"),
        Patch(
            facecolor=_UNSEEN,
            edgecolor="0.6",
            label="obstacle never seen" if final else "obstacle not yet seen",
        ),
    ]
    if to_visit:
        handles.append(
            Line2D(
                [],
                [],
                marker="*",
                markersize=13,
                markerfacecolor="white",
                markeredgecolor="black",
                linestyle="none",
                label="goal to visit",
            )
        )
    handles += [
        Line2D(
            [],
            [],
            marker="*",
            markersize=13,
            markerfacecolor=_GOLD,
            markeredgecolor="black",
            linestyle="none",
            label="goal reached",
        ),
    ]
    if unreachable:
        handles.append(
            Line2D(
                [],
                [],
                marker="X",
                markersize=10,
                color=_UNREACHABLE,
                markeredgecolor="black",
                linestyle="none",
                label="goal unreachable",
            )
        )
    if amended:
        handles += [
            Line2D([], [], marker="*", markersize=13, markerfacecolor="white",
                   markeredgecolor=_AMENDED, markeredgewidth=2.0, linestyle="none",
                   label="goal added by an amendment"),
            Line2D([], [], marker="X", markersize=10, color=_DROPPED, markeredgecolor="black",
                   linestyle="none", label="goal dropped by an amendment"),
        ]  # fmt: skip
    if amended and final:  # the whole run's figure marks where the robots were
        handles.append(
            Line2D([], [], marker="D", markersize=7, markerfacecolor="white",
                   markeredgecolor=_AMENDED, markeredgewidth=2.0, linestyle="none",
                   label="robots at an amendment")
        )  # fmt: skip
    if plans:
        handles += [
            Line2D([], [], color="0.3", linestyle=(0, (4, 2)), label="path to next goal"),
            Line2D([], [], color="0.3", linestyle=(0, (1, 2)), label="rest of the route"),
        ]
    for kind in dict.fromkeys(ends):
        marker, color, text = _END_STYLE[kind]
        filled = kind == "failed"
        handles.append(
            Line2D(
                [],
                [],
                marker=marker,
                markersize=10 if filled else 11,
                markerfacecolor=color if filled else "none",
                markeredgecolor="white" if filled else color,
                markeredgewidth=1.0 if filled else 2.0,
                linestyle="none",
                label=text,
            )
        )
    return handles


# -- keeping labels apart --------------------------------------------------------------------

#: directions (degrees) tried for a label, nearest first, at growing distances (points)
_DIRECTIONS = (45, -45, 135, -135, 90, -90, 0, 180)
_RADII = (1.0, 2.0, 3.5)
_HAlign = Literal["left", "center", "right"]
_VAlign = Literal["bottom", "center", "top"]


def _overlap(a: Bbox, b: Bbox) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return float(max(0.0, w) * max(0.0, h))


def arrange_labels(ax: Axes) -> None:
    """Move the goal and end-of-run labels of ``ax`` so that none overlaps another label, a
    goal marker or a robot (greedy: each label takes the first free place around its anchor,
    or the least crowded one). Call again after the axes change size."""
    fig = ax.get_figure()
    if fig is None:
        return
    ax.apply_aspect()
    labels = [
        t
        for t in ax.texts
        if isinstance(t, Annotation)
        and str(t.get_gid() or "").startswith(("goal-label:", "end-label:"))
    ]
    if not labels:
        return
    px = fig.dpi / 72.0
    blocked: list[Bbox] = []
    for ln in ax.get_lines():
        gid = str(ln.get_gid() or "")
        if ln.get_visible() and gid.startswith(("goal:", "end:")):
            half = 0.5 * ln.get_markersize() * px
            for x, y in ax.transData.transform(np.asarray(ln.get_xydata())):
                blocked.append(Bbox.from_extents(x - half, y - half, x + half, y + half))
    for patch in ax.patches:
        if patch.get_visible() and str(patch.get_gid() or "").startswith("robot:"):
            blocked.append(patch.get_window_extent())
    frame = ax.get_window_extent()
    placed: list[Bbox] = []
    for t in labels:
        base = 12.0 if str(t.get_gid()).startswith("end-label:") else 7.0
        best: tuple[float, tuple[float, float], _HAlign, _VAlign] | None = None
        for radius in _RADII:
            for deg in _DIRECTIONS:
                c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
                off = (base * radius * c, base * radius * s * 0.8)
                ha: _HAlign = "left" if c > 0.3 else "right" if c < -0.3 else "center"
                va: _VAlign = "bottom" if s > 0.3 else "top" if s < -0.3 else "center"
                t.xyann = off
                t.set_horizontalalignment(ha)
                t.set_verticalalignment(va)
                box = t.get_window_extent()
                score = sum(_overlap(box, b) for b in placed) * 4.0
                score += sum(_overlap(box, b) for b in blocked)
                inside = _overlap(box, frame)
                score += 2.0 * (box.width * box.height - inside)
                score += 1e-3 * radius  # nearer is better, all else equal
                if best is None or score < best[0]:
                    best = (score, off, ha, va)
            if best is not None and best[0] < 0.01:
                break
        assert best is not None
        _, off, ha, va = best
        t.xyann = off
        t.set_horizontalalignment(ha)
        t.set_verticalalignment(va)
        placed.append(t.get_window_extent())


# -- the figures -----------------------------------------------------------------------------


def _new_axes(result: RunResult, width: float, extra_height: float) -> Axes:
    x0, x1, y0, y1 = result.world.extent
    height = max(3.5, width * (y1 - y0) / (x1 - x0) * 0.95 + extra_height)
    _, ax = plt.subplots(figsize=(width, height))
    return ax


def plot_run(
    result: RunResult, ax: Axes | None = None, *, title: str | None = None, sensors: bool = True
) -> Axes:
    """Draw the whole run on ``ax`` (a new figure when None); returns the axes.

    ``title`` replaces the default title (scenario, outcome, time, goals, and on a second line
    the number of plans, trades, takeovers and reorders); ``sensors`` draws each working
    robot's field of view at its final pose.
    """
    if ax is None:
        ax = _new_axes(result, 9.0, 1.3)
    # a failed robot is crossed out by its end marker
    drawing = _FrameDrawing(
        result, ax, fontsize=9.0, legend=False, sensors=sensors, cross_failed=False
    )
    drawing.draw(final_frame(result))
    failed = set(result.summary.get("failed_robots", [])) | {
        k for k, v in result.states.items() if v == "failed"
    }
    ends = end_states(result)
    _draw_end_marks(ax, result, ends)
    _draw_amendments(ax, result)
    dropped = _dropped_at(result, result.sim_time)
    unreachable = _unreachable_final(result) - dropped
    reached = {str(g["goal"]) for g in result.summary.get("goals_reached", [])}
    handles = _legend_handles(
        result,
        drawing.colors,
        failed,
        plans=any(result.paths.values()),
        unreachable=bool(unreachable),
        ends=[ends[r.name].kind for r in result.robots],
        to_visit=bool(set(result.goals) - reached - unreachable - dropped),
        amended=bool(_amendments(result)),
    )
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.08),
        ncol=4,
        fontsize=8.5,
        frameon=False,
    )
    s = result.summary
    status = "completed" if result.completed else "not completed"
    goals = f"{len(reached & set(result.goals))}/{len(result.goals)} goals"
    if dropped - reached:
        goals += f" ({len(dropped - reached)} dropped)"
    counts = " · ".join(
        [
            _plural(int(s.get("replans", _count(result, "plan"))), "plan"),
            _plural(_count(result, "trade"), "trade"),
            _plural(_count(result, "takeover"), "takeover"),
            _plural(_count(result, "reorder"), "reorder"),
        ]
        + ([_plural(len(_amendments(result)), "amendment")] if _amendments(result) else [])
    )
    ax.set_title(
        title
        or f"{result.scenario}: {status} at t = {float(s.get('mission_time', 0)):.0f} s, "
        f"{goals}\n{counts}",
        fontsize=11,
    )
    ax.set_xlabel("x (m)", fontsize=10)
    ax.set_ylabel("y (m)", fontsize=10)
    ax.tick_params(labelsize=8)
    arrange_labels(ax)
    return ax


def _frame_title(result: RunResult, frame: Frame) -> str:
    n = len(result.goals)
    k = len(set(frame.reached) & set(result.goals))
    head = f"{result.scenario}   t = {frame.time:.1f} s   goals reached {k}/{n}"
    if _is_final(result, frame):
        head += "   (mission complete)" if result.completed else "   (run ended)"
    return head


def _status_lines(result: RunResult, frame: Frame) -> list[str]:
    if _is_final(result, frame):
        ends = end_states(result)
        return [ends[rec.name].label for rec in result.robots]
    out = []
    for rec in result.robots:
        state = frame.states.get(rec.name, "")
        route = frame.routes.get(rec.name, [])
        if state == "failed":
            line = f"{rec.name}  failed"
        elif state in ("driving", "stopped", "blocked") and route:
            line = f"{rec.name}  {state} → {route[0]}"
        elif state == "at_goal" and route:
            line = f"{rec.name}  at {route[0]}"
        else:
            line = f"{rec.name}  {state.replace('_', ' ')}"
        out.append(line)
    return out


def plot_frame(
    result: RunResult,
    frame: Frame,
    ax: Axes | None = None,
    *,
    legend: bool = True,
    fontsize: float = 10.0,
) -> Axes:
    """Draw one animation frame (the run up to ``frame.time``) on ``ax``; returns the axes.

    The title gives the scenario, the time and the goals reached; with ``legend`` the legend
    (robots by colour and kind, goal states, obstacles, plans) and each robot's state stand to
    the right of the axes. :func:`final_frame` gives the run's end as a frame.
    """
    if ax is None:
        ax = _new_axes(result, 8.0, 0.6)
    _FrameDrawing(result, ax, fontsize=fontsize, legend=legend).draw(frame)
    return ax


def save_figure(result: RunResult, path: str | Path, *, dpi: int = 150) -> Path:
    """Draw the run and save it (PNG, PDF or SVG by the suffix)."""
    ax = plot_run(result)
    fig = ax.get_figure()
    assert isinstance(fig, Figure)
    fig.tight_layout()
    arrange_labels(ax)  # the axes moved: place the labels again
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return Path(path)
