"""The figure of a run, in the style of the paper's figures.

Discovered obstacles dark, the true ones faint; the paths driven, solid, one colour per robot;
the current plans dashed (the path planner's path to the next goal, then straight legs through
the rest of the route); goals labelled (reached: filled, unreachable: crossed out); robots drawn
by kind (cars as boxes with a nose, omni robots as discs) at their final heading, failed robots
crossed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon, Wedge

from grammps.sim.result import Frame, RobotRecord, RunResult

__all__ = ["ROBOT_COLORS", "plot_frame", "plot_run", "save_figure"]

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

_TRUTH = "#dedede"
_FOUND = "#9a9a9a"
_SEEN = "#1e1e1e"


def _color(i: int) -> str:
    return ROBOT_COLORS[i % len(ROBOT_COLORS)]


def _polygon_cells(result: RunResult) -> list[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]]:
    """For each obstacle outline, the raster cells inside it (rows, cols)."""
    w = result.world
    rows, cols = w.truth.shape
    ox, oy = w.origin
    res = w.resolution
    out = []
    for poly in w.polygons:
        pts = np.asarray(poly, dtype=np.float64)
        (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
        c0, c1 = max(0, int((x0 - ox) / res)), min(cols, int((x1 - ox) / res) + 2)
        r0, r1 = max(0, int((y0 - oy) / res)), min(rows, int((y1 - oy) / res) + 2)
        rr, cc = np.mgrid[r0:r1, c0:c1]
        px, py = ox + (cc + 0.5) * res, oy + (rr + 0.5) * res
        inside = np.zeros(px.shape, dtype=bool)
        n = len(pts)
        for i in range(n):
            (xa, ya), (xb, yb) = pts[i], pts[(i + 1) % n]
            if ya == yb:
                continue
            cross = (py >= min(ya, yb)) & (py < max(ya, yb))
            inside ^= cross & (px < xa + (py - ya) * (xb - xa) / (yb - ya))
        inside &= w.truth[r0:r1, c0:c1]
        out.append((rr[inside], cc[inside]))
    return out


def _found(
    result: RunResult,
    discovered: np.ndarray[Any, Any],
    cells: list[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]],
) -> np.ndarray[Any, Any]:
    """The true obstacles some part of which has been seen (whole shapes)."""
    found = np.zeros_like(discovered)
    for rr, cc in cells:
        if rr.size and discovered[rr, cc].any():
            found[rr, cc] = True
    return found


def _layers(
    result: RunResult,
    discovered: np.ndarray[Any, Any],
    cells: list[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]] | None = None,
) -> np.ndarray[Any, Any]:
    """0 free, 1 undiscovered, 2 found (the shape of a seen obstacle), 3 seen surface; the
    world's border wall is left out."""
    w = result.world
    cells = _polygon_cells(result) if cells is None else cells
    layer = np.where(w.truth, 1.0, np.nan)
    layer[_found(result, discovered, cells)] = 2.0
    layer[discovered & w.truth] = 3.0
    layer[0, :] = layer[-1, :] = np.nan
    layer[:, 0] = layer[:, -1] = np.nan
    return layer


def _draw_world(
    ax: Axes,
    result: RunResult,
    discovered: np.ndarray[Any, Any],
    cells: list[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]] | None = None,
) -> Any:
    w = result.world
    ext = w.extent
    img = ax.imshow(
        _layers(result, discovered, cells),
        origin="lower",
        extent=ext,
        cmap=_LAYER_CMAP,
        vmin=0.5,
        vmax=3.5,
        interpolation="nearest",
        zorder=0,
    )
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_aspect("equal")
    return img


def _single(color: str) -> Any:
    from matplotlib.colors import ListedColormap

    return ListedColormap([color])


def _layer_cmap() -> Any:
    from matplotlib.colors import ListedColormap

    return ListedColormap([_TRUTH, _FOUND, _SEEN])


_LAYER_CMAP = _layer_cmap()


def _robot_patch(
    rec: RobotRecord,
    pose: tuple[float, float, float],
    color: str,
    failed: bool,
    ax: Axes,
    zorder: int = 6,
) -> list[Any]:
    x, y, h = pose
    artists: list[Any] = []
    c, s = math.cos(h), math.sin(h)
    if rec.kind == "car":
        hl, hw = rec.length / 2, rec.width / 2
        body = [(-hl, -hw), (hl * 0.55, -hw), (hl, 0.0), (hl * 0.55, hw), (-hl, hw)]
        pts = [(x + c * dx - s * dy, y + s * dx + c * dy) for dx, dy in body]
        artists.append(
            ax.add_patch(
                Polygon(
                    pts,
                    closed=True,
                    facecolor=color,
                    edgecolor="black",
                    linewidth=0.8,
                    zorder=zorder,
                )
            )
        )
    else:
        r = max(rec.length, rec.width) / 2
        artists.append(
            ax.add_patch(
                Circle((x, y), r, facecolor=color, edgecolor="black", linewidth=0.8, zorder=zorder)
            )
        )
        artists.append(
            ax.plot(
                [x, x + 1.4 * r * c],
                [y, y + 1.4 * r * s],
                color="black",
                linewidth=1.0,
                zorder=zorder + 1,
            )[0]
        )
    if failed:
        r = max(rec.length, rec.width) * 0.7
        for a in (math.pi / 4, -math.pi / 4):
            dx, dy = r * math.cos(a), r * math.sin(a)
            artists.append(
                ax.plot(
                    [x - dx, x + dx],
                    [y - dy, y + dy],
                    color="black",
                    linewidth=2.0,
                    zorder=zorder + 2,
                )[0]
            )
    return artists


def _sensor_wedge(rec: RobotRecord, pose: tuple[float, float, float], color: str, ax: Axes) -> Any:
    x, y, h = pose
    patch: Any
    if rec.sensor_fov >= 359.9:
        patch = Circle((x, y), rec.sensor_range, facecolor=color, alpha=0.06, edgecolor="none")
    else:
        d = math.degrees(h)
        patch = Wedge(
            (x, y),
            rec.sensor_range,
            d - rec.sensor_fov / 2,
            d + rec.sensor_fov / 2,
            facecolor=color,
            alpha=0.10,
            edgecolor="none",
        )
    patch.set_zorder(2)
    return ax.add_patch(patch)


def _goal_status(
    result: RunResult, reached: frozenset[str] | None = None
) -> tuple[set[str], set[str]]:
    if reached is None:
        reached = frozenset(str(g["goal"]) for g in result.summary.get("goals_reached", []))
    unreachable = set(result.summary.get("unreachable", [])) if True else set()
    return set(reached), unreachable


def _draw_goals(
    ax: Axes,
    goals: Mapping[str, tuple[float, float]],
    reached: set[str],
    unreachable: set[str],
    size: float,
) -> list[Any]:
    artists: list[Any] = []
    for name, (x, y) in goals.items():
        if name in unreachable:
            artists.append(
                ax.plot(
                    x,
                    y,
                    marker="X",
                    markersize=10,
                    color="#d62728",
                    markeredgecolor="black",
                    zorder=7,
                    linestyle="none",
                )[0]
            )
        else:
            face = "#ffd700" if name in reached else "white"
            artists.append(
                ax.plot(
                    x,
                    y,
                    marker="*",
                    markersize=15,
                    markerfacecolor=face,
                    markeredgecolor="black",
                    zorder=7,
                    linestyle="none",
                )[0]
            )
        artists.append(
            ax.annotate(
                name,
                (x, y),
                xytext=(5, 5),
                textcoords="offset points",
                fontsize=9,
                fontweight="bold",
                zorder=8,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7},
            )
        )
    return artists


def _plan_lines(
    ax: Axes,
    routes: Mapping[str, Sequence[str]],
    paths: Mapping[str, Sequence[tuple[float, float]]],
    goals: Mapping[str, tuple[float, float]],
    colors: Mapping[str, str],
) -> list[Any]:
    artists: list[Any] = []
    for r, route in routes.items():
        col = colors.get(r, "black")
        path = list(paths.get(r, []))
        if path:
            xs, ys = zip(*path, strict=True)
            artists.append(
                ax.plot(
                    xs, ys, linestyle=(0, (4, 2)), color=col, linewidth=1.4, alpha=0.9, zorder=4
                )[0]
            )
        rest = [goals[g] for g in route if g in goals]
        if len(rest) >= 2:
            xs, ys = zip(*rest, strict=True)
            artists.append(
                ax.plot(
                    xs, ys, linestyle=(0, (1, 2)), color=col, linewidth=1.2, alpha=0.8, zorder=4
                )[0]
            )
    return artists


def plot_run(
    result: RunResult, ax: Axes | None = None, *, title: str | None = None, sensors: bool = True
) -> Axes:
    """Draw the whole run on ``ax`` (a new figure when None); returns the axes."""
    if ax is None:
        w, h = (
            result.world.extent[1] - result.world.extent[0],
            result.world.extent[3] - result.world.extent[2],
        )
        width = 9.0
        _, ax = plt.subplots(figsize=(width, max(3.5, width * h / w * 0.95 + 0.9)))
    colors = {r.name: _color(i) for i, r in enumerate(result.robots)}
    _draw_world(ax, result, result.world.discovered)
    for name, tr in result.tracks.items():
        if len(tr):
            ax.plot(
                tr[:, 1],
                tr[:, 2],
                color=colors[name],
                linewidth=2.0,
                zorder=3,
                solid_capstyle="round",
            )
            ax.plot(
                tr[0, 1],
                tr[0, 2],
                marker="o",
                markersize=6,
                color=colors[name],
                markeredgecolor="black",
                zorder=5,
            )
    _plan_lines(ax, result.routes, result.paths, result.goals, colors)
    reached, unreachable = _goal_status(result)
    _draw_goals(ax, result.goals, reached, unreachable, 1.0)
    failed = set(result.summary.get("failed_robots", []))
    for rec in result.robots:
        pose = result.final_poses[rec.name]
        if sensors and rec.name not in failed:
            _sensor_wedge(rec, pose, colors[rec.name], ax)
        _robot_patch(rec, pose, colors[rec.name], rec.name in failed, ax)
        if rec.name in failed:
            when = next(
                (
                    e["time"]
                    for e in result.events
                    if e.get("event") == "robot_failed" and e.get("robot") == rec.name
                ),
                None,
            )
            label = f"{rec.name} failed" + ("" if when is None else f" at t = {float(when):.0f} s")
            ax.annotate(
                label,
                pose[:2],
                xytext=(0, -34),
                textcoords="offset points",
                ha="center",
                fontsize=8,
                color="black",
                zorder=9,
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.6", "alpha": 0.85},
            )
    handles = [
        Line2D(
            [],
            [],
            color=colors[r.name],
            linewidth=2.0,
            label=f"{r.name} ({r.kind}{', failed' if r.name in failed else ''})",
        )
        for r in result.robots
    ]
    handles += [
        Line2D([], [], marker="s", color=_SEEN, linestyle="none", label="obstacle seen"),
        Line2D([], [], marker="s", color=_FOUND, linestyle="none", label="obstacle found"),
        Line2D([], [], marker="s", color=_TRUTH, linestyle="none", label="undiscovered obstacle"),
        Line2D(
            [],
            [],
            marker="*",
            markersize=12,
            markerfacecolor="#ffd700",
            markeredgecolor="black",
            linestyle="none",
            label="goal reached",
        ),
    ]
    if any(result.paths.values()):
        handles.append(Line2D([], [], color="gray", linestyle=(0, (4, 2)), label="current plan"))
    if unreachable:
        handles.append(
            Line2D(
                [],
                [],
                marker="X",
                color="#d62728",
                markeredgecolor="black",
                linestyle="none",
                label="unreachable goal",
            )
        )
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.08),
        ncol=4,
        fontsize=8,
        frameon=False,
    )
    s = result.summary
    n_goals = len(s.get("goals_reached", []))
    status = "completed" if s.get("completed") else "not completed"
    ax.set_title(
        title
        or f"{result.scenario}: {status} at t = {s.get('mission_time', 0):.0f} s, "
        f"{n_goals} visits, {s.get('replans', 0)} plans",
        fontsize=11,
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.tick_params(labelsize=8)
    return ax


def plot_frame(result: RunResult, frame: Frame, ax: Axes | None = None) -> Axes:
    """Draw one animation frame (the run up to ``frame.time``) on ``ax``."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 6))
    colors = {r.name: _color(i) for i, r in enumerate(result.robots)}
    _draw_world(ax, result, frame.known)
    for name, tr in result.tracks.items():
        part = tr[tr[:, 0] <= frame.time + 1e-9]
        if len(part):
            ax.plot(part[:, 1], part[:, 2], color=colors[name], linewidth=1.8, zorder=3)
    _plan_lines(ax, frame.routes, frame.paths, result.goals, colors)
    unreachable = {
        str(e["goal"])
        for e in result.events
        if e.get("event") == "unreachable" and float(e.get("time", 0)) <= frame.time
    }
    back = {
        str(e["goal"])
        for e in result.events
        if e.get("event") == "reachable_again" and float(e.get("time", 0)) <= frame.time
    }
    _draw_goals(ax, result.goals, set(frame.reached), unreachable - back, 1.0)
    for rec in result.robots:
        pose = frame.poses[rec.name]
        failed = frame.states.get(rec.name) == "failed"
        if not failed:
            _sensor_wedge(rec, pose, colors[rec.name], ax)
        _robot_patch(rec, pose, colors[rec.name], failed, ax)
    ax.set_title(
        f"{result.scenario}   t = {frame.time:5.0f} s   goals reached: {len(frame.reached)}",
        fontsize=10,
    )
    ax.tick_params(labelsize=7)
    return ax


def save_figure(result: RunResult, path: str | Path, *, dpi: int = 150) -> Path:
    """Draw the run and save it (PNG, PDF or SVG by the suffix)."""
    ax = plot_run(result)
    fig = ax.get_figure()
    assert isinstance(fig, Figure)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return Path(path)
