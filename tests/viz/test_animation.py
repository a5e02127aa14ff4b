"""The animated GIF: the last frame is the end of the run, one palette, a legend."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image
from scipy import ndimage
from viz_fixtures import tiny_result

from grammps.viz import animation_frames, plot_frame, save_animation
from grammps.viz.animation import animation_figure
from grammps.viz.figures import ROBOT_COLORS


def _color_tables(data: bytes) -> tuple[bytes | None, list[bytes | None]]:
    """The global colour table and each image's local one (None: none) of a GIF file."""
    assert data[:6] in (b"GIF87a", b"GIF89a")
    flags, pos = data[10], 13
    glob = None
    if flags & 0x80:
        n = 3 * 2 ** ((flags & 7) + 1)
        glob, pos = data[pos : pos + n], pos + n
    local: list[bytes | None] = []
    while (block := data[pos]) != 0x3B:
        pos += 1
        if block == 0x21:  # extension: label, then sub-blocks
            pos += 1
        else:
            assert block == 0x2C
            f, pos = data[pos + 8], pos + 9
            table = None
            if f & 0x80:
                n = 3 * 2 ** ((f & 7) + 1)
                table, pos = data[pos : pos + n], pos + n
            local.append(table)
            pos += 1  # LZW minimum code size
        while data[pos]:
            pos += data[pos] + 1
        pos += 1
    return glob, local


def _frames(path: Path) -> list[np.ndarray]:
    out = []
    with Image.open(path) as im:
        for i in range(im.n_frames):
            im.seek(i)
            out.append(np.asarray(im.convert("RGB"), dtype=np.int32))
    return out


def _gold_stars(rgb: np.ndarray) -> int:
    """How many separate blobs of the reached-goal gold (#ffd700, some tolerance) there are."""
    gold = np.abs(rgb - np.array([255, 215, 0])).sum(axis=-1) < 60
    return int(ndimage.label(gold)[1])


def test_last_frame_shows_the_end_of_the_run(tmp_path: Path) -> None:
    res = tiny_result()
    reached = {str(g["goal"]) for g in res.summary["goals_reached"]}
    assert res.completed and reached == set(res.goals)
    # the case the fix is for: the run ended between two snapshots
    assert res.frames[-1].time < res.sim_time and res.frames[-1].reached != reached
    p = save_animation(res, tmp_path / "run.gif", max_frames=8, dpi=40)
    frames = _frames(p)
    assert 2 <= len(frames) <= 9
    # the first frame (nothing reached yet) shows only the legend's stars
    assert _gold_stars(frames[-1]) - _gold_stars(frames[0]) == len(reached)


def test_one_palette_for_every_frame(tmp_path: Path) -> None:
    res = tiny_result()
    p = save_animation(res, tmp_path / "run.gif", max_frames=8, dpi=40)
    glob, local = _color_tables(p.read_bytes())
    assert glob is not None and len(local) >= 2
    assert all(t is None or t == glob for t in local)
    palette = [tuple(glob[i : i + 3]) for i in range(0, len(glob), 3)]
    for i, _ in enumerate(res.robots):
        rgb = tuple(round(255 * c) for c in to_rgb(ROBOT_COLORS[i]))
        assert palette.count(rgb) == 1  # one index, the exact colour
        for frame in _frames(p):
            assert (frame == np.array(rgb)).all(axis=-1).sum() >= 10


def test_frames_have_legend_axis_labels_and_readable_text() -> None:
    res = tiny_result()
    dpi = 90
    fig, ax = animation_figure(res, dpi=dpi)
    plot_frame(res, res.frames[len(res.frames) // 2], ax=ax)
    legend = ax.get_legend()
    assert legend is not None
    labels = [t.get_text() for t in legend.get_texts()]
    assert "R1 (car)" in labels and any(x.startswith("R2 (omni") for x in labels)
    assert {"goal to visit", "goal reached"} <= set(labels)
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    title = ax.get_title()
    assert "tiny" in title and "t =" in title
    fig.canvas.draw()
    texts = [*legend.get_texts(), ax.title, ax.xaxis.label, *ax.get_xticklabels(), *ax.texts]
    assert all(t.get_fontsize() * dpi / 72 >= 11 for t in texts if t.get_text())


def test_frames_are_spaced_and_end_with_the_end() -> None:
    res = tiny_result()
    frames = animation_frames(res, 5)
    assert len(frames) <= 5 and frames[0] is res.frames[0]
    assert [f.time for f in frames] == sorted({f.time for f in frames})
    end = frames[-1]
    assert end.time == res.sim_time and end.poses == res.final_poses
    assert end.reached == {str(g["goal"]) for g in res.summary["goals_reached"]}
    with pytest.raises(ValueError, match="max_frames"):
        animation_frames(res, 1)
