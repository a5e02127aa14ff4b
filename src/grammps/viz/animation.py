"""An animated GIF of a run, frame by frame from the recorded snapshots.

Snapshots are taken every ``sim.frame_period`` seconds, so the run usually ends between two of
them: the last frame of the GIF is the run's end (:func:`~grammps.viz.figures.final_frame`),
held for three seconds. Every frame is drawn as :func:`~grammps.viz.figures.plot_frame` draws it, on
the same axes (legend, robot states, axis labels in metres, a title with the scenario and the sim
time) and mapped to one palette built once, so a colour has the same index in every frame
and the file has a single colour table.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from PIL import Image

from grammps.sim.result import Frame, RunResult
from grammps.viz import figures as F

__all__ = ["animation_figure", "animation_frames", "save_animation"]

U8Arr = npt.NDArray[np.uint8]

#: inches: left margin (y label), gap, legend column, bottom and top margins
_LEFT, _GAP, _LEGEND, _BOTTOM, _TOP = 0.75, 0.25, 2.55, 0.6, 0.45
#: points per line of the legend and status text, per point of font size
_LINE = 1.55


def animation_frames(result: RunResult, max_frames: int = 60) -> list[Frame]:
    """The frames of the animation: evenly spaced recorded snapshots from the first one, at
    most ``max_frames`` in all, the last one the run's end (:func:`final_frame`)."""
    if max_frames < 2:
        raise ValueError(f"max_frames must be at least 2, not {max_frames}")
    end = F.final_frame(result)
    recorded = [f for f in result.frames if f.time < end.time - 1e-9]
    step = max(1, -(-len(recorded) // (max_frames - 1)))
    return [*recorded[::step], end]


def animation_figure(
    result: RunResult, *, width: float = 9.0, dpi: int = 90, fontsize: float = 10.0
) -> tuple[Figure, Axes]:
    """A figure ``width`` inches wide for the frames of ``result``: the map on the left, a
    column for the legend and the robot states on the right. The axes stay where they are
    (no layout engine), so every frame has the same geometry."""
    x0, x1, y0, y1 = result.world.extent
    aspect = (y1 - y0) / (x1 - x0)
    map_w = max(2.0, width - _LEFT - _GAP - _LEGEND)
    map_h = map_w * aspect
    if map_h > 1.3 * map_w:  # a tall world: keep the frame no taller than wide
        map_h = 1.3 * map_w
        map_w = map_h / aspect
    lines = 2 * len(result.robots) + 10
    column = lines * _LINE * fontsize / 72
    height = max(map_h + _BOTTOM + _TOP, column + _BOTTOM + _TOP)
    fig = plt.figure(figsize=(width, height), dpi=dpi)
    bottom = _BOTTOM + (height - _BOTTOM - _TOP - map_h) / 2
    ax = fig.add_axes((_LEFT / width, bottom / height, map_w / width, map_h / height))
    return fig, ax


def _render(fig: Figure, drawing: F._FrameDrawing, frame: Frame) -> U8Arr:
    drawing.draw(frame)
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
    return np.ascontiguousarray(rgba[..., :3])


def _fixed_colors(result: RunResult) -> list[tuple[int, int, int]]:
    """The colours drawn flat: kept exactly (the robots', the goals', the obstacles', text),
    with the robots' sensor tints over the backgrounds."""

    def rgb(c: str | tuple[float, float, float]) -> tuple[int, int, int]:
        r, g, b = to_rgb(c)
        return (round(255 * r), round(255 * g), round(255 * b))

    robots = [F._color(i) for i in range(len(result.robots))]
    flat = ["#ffffff", "#000000", F._KNOWN, F._UNSEEN, F._GOLD, F._UNREACHABLE, "0.3"]
    out = [rgb(c) for c in [*flat, *robots]]
    for c in robots:
        for under in ("#ffffff", F._UNSEEN, F._KNOWN):
            a = F._SENSOR_ALPHA
            mix = tuple(a * x + (1 - a) * y for x, y in zip(to_rgb(c), to_rgb(under), strict=True))
            out.append(rgb((mix[0], mix[1], mix[2])))
    return list(dict.fromkeys(out))


def _palette(result: RunResult, samples: list[U8Arr]) -> Image.Image:
    """One 256-colour palette for every frame: the fixed colours, then the most common others
    of ``samples`` (antialiased edges, blends)."""
    fixed = _fixed_colors(result)
    sample = Image.fromarray(np.concatenate(samples, axis=0))
    adaptive = sample.quantize(colors=256 - len(fixed), method=Image.Quantize.MEDIANCUT)
    flat = adaptive.getpalette() or []
    used = {i for i, n in enumerate(adaptive.histogram()) if n}
    colors = list(fixed)
    for i in sorted(used):
        c = (flat[3 * i], flat[3 * i + 1], flat[3 * i + 2])
        if c not in colors:
            colors.append(c)
    filler = 0
    while len(colors) < 256:  # distinct unused entries: no two indices with one colour
        c = (filler % 7, filler // 7 % 7, 1 + filler // 49)
        filler += 1
        if c not in colors:
            colors.append(c)
    pal = Image.new("P", (1, 1))
    pal.putpalette([v for c in colors[:256] for v in c])
    return pal


def save_animation(
    result: RunResult,
    path: str | Path,
    *,
    max_frames: int = 60,
    fps: float = 6.0,
    width: float = 9.0,
    dpi: int = 90,
) -> Path:
    """Write the run as an animated GIF.

    Parameters
    ----------
    result
        A run recorded with frames (``Simulation(record_frames=True)``).
    path
        Where to write the GIF.
    max_frames
        At most this many frames (at least 2); the last one is the run's end, held 3 s.
    fps
        Frames per second.
    width, dpi
        The frame's width in inches and its resolution (the default: 810 pixels wide, text
        10 points).
    """
    if not result.frames:
        raise ValueError("the run recorded no frames (run it with record_frames=True)")
    if not fps > 0:
        raise ValueError(f"fps must be positive, not {fps}")
    frames = animation_frames(result, max_frames)
    fontsize = 10.0
    fig, ax = animation_figure(result, width=width, dpi=dpi, fontsize=fontsize)
    try:
        drawing = F._FrameDrawing(result, ax, fontsize=fontsize)
        first = _render(fig, drawing, frames[0])
        last = _render(fig, drawing, frames[-1])
        palette = _palette(result, [first, last])
        images: list[Image.Image] = []
        for i, fr in enumerate(frames):
            rgb = first if i == 0 else last if i == len(frames) - 1 else None
            if rgb is None:
                rgb = _render(fig, drawing, fr)
            images.append(Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE))
    finally:
        plt.close(fig)
    durations = [round(1000 / fps)] * len(images)
    durations[-1] = 3000
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=durations,
        loop=0,
        palette=palette.getpalette(),  # one global colour table, no local ones
    )
    return Path(path)
