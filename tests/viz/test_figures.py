"""Figures and animations of a (small) run."""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import patheffects
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.text import Text
from PIL import Image
from viz_fixtures import synthetic_result, tiny_result

from grammps.viz import plot_frame, plot_run, save_figure


def test_plot_run_on_given_axes() -> None:
    fig, ax = plt.subplots()
    out = plot_run(tiny_result(), ax=ax)
    assert out is ax
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("R1 (car)" in x for x in labels) and any("failed" in x for x in labels)
    assert "tiny" in ax.get_title()
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    texts = {t.get_text() for t in ax.texts}
    assert {"G1", "G2"} <= texts
    plt.close(fig)


def test_save_figure_and_frame(tmp_path: Path) -> None:
    res = tiny_result()
    p = save_figure(res, tmp_path / "final.png", dpi=60)
    with Image.open(p) as im:
        assert im.size[0] > 300 and im.size[1] > 200
    fig, ax = plt.subplots()
    plot_frame(res, res.frames[len(res.frames) // 2], ax=ax)
    assert "t =" in ax.get_title()
    plt.close(fig)


def _obstacle_rgba(ax: plt.Axes) -> np.ndarray:
    (img,) = [a for a in ax.get_images() if isinstance(a, AxesImage)]
    return np.asarray(img.to_rgba(img.get_array()), dtype=np.float64)


def test_obstacles_drawn_are_the_cells_seen() -> None:
    """Only the cells some robot saw are drawn dark; the rest of a rock stays faint."""
    res = synthetic_result()
    fig, ax = plt.subplots()
    plot_run(res, ax=ax)
    rgba = _obstacle_rgba(ax)
    lum = rgba[..., :3].mean(axis=-1)
    drawn = rgba[..., 3] > 0
    inner = np.zeros_like(drawn)
    inner[1:-1, 1:-1] = True
    truth, seen = res.world.truth & inner, res.world.discovered & inner
    dark = drawn & (lum < 0.4)
    faint = drawn & (lum > 0.75)
    assert np.array_equal(dark, seen)
    assert np.array_equal(faint, truth & ~seen)
    assert not (drawn & ~dark & ~faint).any()  # nothing in between ("found" shapes)
    assert not (drawn & ~inner).any()  # the border wall is left out
    plt.close(fig)


def test_caption_counts_plans_and_trades() -> None:
    events = [
        {"event": "trade", "time": 3.0, "goal": "G1", "from": "R1", "to": "R2"},
        {"event": "trade", "time": 4.0, "goal": "G2", "from": "R2", "to": "R1"},
        {"event": "takeover", "time": 5.0, "goal": "G1", "from": "R2", "to": "R1"},
    ]
    res = synthetic_result(events=events, replans=5)
    fig, ax = plt.subplots()
    plot_run(res, ax=ax)
    words = " ".join([ax.get_title(), *(t.get_text() for t in fig.texts)])
    assert "5 plans" in words and "2 trades" in words and "1 takeover" in words
    plt.close(fig)


def _end_marks(ax: plt.Axes, robot: str) -> tuple[Line2D, Text]:
    (mark,) = [ln for ln in ax.get_lines() if ln.get_gid() == f"end:{robot}"]
    (label,) = [t for t in ax.texts if t.get_gid() == f"end-label:{robot}"]
    return mark, label


def test_end_markers_say_where_and_why_each_robot_ended() -> None:
    res = tiny_result()
    assert res.completed and res.states["R2"] == "failed"
    fig, ax = plt.subplots()
    plot_run(res, ax=ax)
    for name, word in (("R1", "done"), ("R2", "failed at t = 6 s")):
        mark, label = _end_marks(ax, name)
        x, y, _ = res.final_poses[name]
        assert np.allclose(np.asarray(mark.get_xydata())[0], (x, y))
        assert name in label.get_text() and word in label.get_text()
    assert _end_marks(ax, "R2")[0].get_marker() != _end_marks(ax, "R1")[0].get_marker()
    plt.close(fig)


def test_end_markers_of_an_unfinished_run() -> None:
    res = synthetic_result(
        completed=False,
        states={"R1": "idle", "R2": "failed"},
        failed=("R2",),
        events=[{"event": "robot_failed", "time": 7.0, "robot": "R2"}],
        unreachable=("G2",),
    )
    fig, ax = plt.subplots()
    plot_run(res, ax=ax)
    assert "idle" in _end_marks(ax, "R1")[1].get_text()
    assert "failed at t = 7 s" in _end_marks(ax, "R2")[1].get_text()
    assert "not completed" in ax.get_title()
    plt.close(fig)


def test_labels_do_not_overlap_and_stand_out() -> None:
    """Two goals 0.2 m apart next to a robot: no two labels overlap, each has an outline."""
    goals = {"G1": (5.6, 1.9), "G2": (5.8, 1.9), "G3": (3.0, 4.0)}
    res = synthetic_result(goals=goals, completed=True)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    plot_run(res, ax=ax)
    fig.canvas.draw()
    labels = [t for t in ax.texts if t.get_text()]
    assert {"G1", "G2", "G3"} <= {t.get_text() for t in labels}
    boxes = [t.get_window_extent() for t in labels]
    for (a, ta), (b, tb) in combinations(zip(boxes, labels, strict=True), 2):
        assert not a.overlaps(b), (ta.get_text(), tb.get_text())
    for t in labels:
        assert any(isinstance(e, patheffects.Stroke) for e in t.get_path_effects())
    plt.close(fig)
