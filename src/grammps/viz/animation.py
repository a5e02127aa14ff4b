"""An animated GIF of a run, frame by frame from the recorded snapshots."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from grammps.sim.result import RunResult  # noqa: E402
from grammps.viz.figures import plot_frame  # noqa: E402

__all__ = ["save_animation"]


def save_animation(result: RunResult, path: str | Path, *, max_frames: int = 90, fps: float = 8.0,
                   width: float = 6.4, dpi: int = 72) -> Path:  # fmt: skip
    """Write the run as an animated GIF (at most ``max_frames`` frames; the last one holds)."""
    frames = result.frames
    if not frames:
        raise ValueError("the run recorded no frames (run it with record_frames=True)")
    step = max(1, -(-len(frames) // max_frames))
    chosen = frames[::step]
    if chosen[-1] is not frames[-1]:
        chosen.append(frames[-1])
    x0, x1, y0, y1 = result.world.extent
    height = max(3.0, width * (y1 - y0) / (x1 - x0) + 0.5)
    fig, ax = plt.subplots(figsize=(width, height), dpi=dpi)
    images: list[Image.Image] = []
    for fr in chosen:
        ax.clear()
        plot_frame(result, fr, ax)
        fig.tight_layout()
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        images.append(Image.fromarray(rgba[..., :3]).convert("P", palette=Image.Palette.ADAPTIVE))
    plt.close(fig)
    durations = [int(1000 / fps)] * len(images)
    durations[-1] = 2500
    images[0].save(path, save_all=True, append_images=images[1:], duration=durations, loop=0,
                   optimize=False)  # fmt: skip
    return Path(path)
