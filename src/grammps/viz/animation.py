"""An animated GIF of a run, frame by frame from the recorded snapshots.

The static parts (the true world) are drawn once; each frame updates the discovered obstacles,
the driven paths, the plans, the goals and the robots.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from grammps.sim.result import RunResult
from grammps.viz.figures import (
    _color,
    _draw_goals,
    _draw_world,
    _plan_lines,
    _robot_patch,
    _sensor_wedge,
)

__all__ = ["save_animation"]


def save_animation(
    result: RunResult,
    path: str | Path,
    *,
    max_frames: int = 60,
    fps: float = 6.0,
    width: float = 8.0,
    dpi: int = 75,
) -> Path:
    """Write the run as an animated GIF (at most ``max_frames`` frames; the last one holds)."""
    frames = result.frames
    if not frames:
        raise ValueError("the run recorded no frames (run it with record_frames=True)")
    step = max(1, -(-len(frames) // max_frames))
    chosen = frames[::step]
    if chosen[-1] is not frames[-1]:
        chosen.append(frames[-1])
    x0, x1, y0, y1 = result.world.extent
    height = max(3.0, width * (y1 - y0) / (x1 - x0) + 0.3)
    fig, ax = plt.subplots(figsize=(width, height), dpi=dpi)
    from grammps.viz.figures import _layers, _polygon_cells

    cells = _polygon_cells(result)
    seen_img = _draw_world(ax, result, np.zeros_like(result.world.truth), cells)
    ax.tick_params(labelsize=7)
    colors = {r.name: _color(i) for i, r in enumerate(result.robots)}
    tracks = {
        name: ax.plot([], [], color=colors[name], linewidth=1.8, zorder=3)[0]
        for name in result.tracks
    }
    fig.tight_layout()
    unreach_ev = [
        (float(e.get("time", 0)), str(e["goal"]), e["event"])
        for e in result.events
        if e.get("event") in ("unreachable", "reachable_again")
    ]
    images: list[Image.Image] = []
    transient: list[Any] = []
    for fr in chosen:
        for a in transient:
            a.remove()
        transient = []
        seen_img.set_data(_layers(result, fr.known, cells))
        for name, line in tracks.items():
            tr = result.tracks[name]
            part = tr[tr[:, 0] <= fr.time + 1e-9]
            line.set_data(part[:, 1], part[:, 2])
        transient += _plan_lines(ax, fr.routes, fr.paths, result.goals, colors)
        unreachable: set[str] = set()
        for t, g, kind in unreach_ev:
            if t <= fr.time:
                if kind == "unreachable":
                    unreachable.add(g)
                else:
                    unreachable.discard(g)
        transient += _draw_goals(ax, result.goals, set(fr.reached), unreachable, 1.0)
        for rec in result.robots:
            pose = fr.poses[rec.name]
            failed = fr.states.get(rec.name) == "failed"
            if not failed:
                transient.append(_sensor_wedge(rec, pose, colors[rec.name], ax))
            transient += _robot_patch(rec, pose, colors[rec.name], failed, ax)
        ax.set_title(
            f"{result.scenario}   t = {fr.time:4.0f} s   goals reached: {len(fr.reached)}",
            fontsize=10,
        )
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        images.append(
            Image.fromarray(rgba[..., :3]).quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        )
    plt.close(fig)
    durations = [int(1000 / fps)] * len(images)
    durations[-1] = 3000
    images[0].save(path, save_all=True, append_images=images[1:], duration=durations, loop=0)
    return Path(path)
