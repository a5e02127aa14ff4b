"""Figures and animations of a (small) run."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from PIL import Image

from grammps.sim.loop import Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario
from grammps.viz import plot_frame, plot_run, save_animation, save_figure


@cache
def _result() -> RunResult:
    sc = SimScenario.model_validate(
        {
            "name": "tiny",
            "world": {
                "size": [30, 20],
                "obstacles": [{"type": "rect", "center": [15, 10], "size": [2, 10]}],
            },
            "robots": [
                {"name": "R1", "position": [3, 10], "kind": "car", "speed": 2.0},
                {"name": "R2", "position": [3, 3], "kind": "omni", "speed": 1.5},
            ],
            "goals": [{"name": "G1", "position": [26, 10]}, {"name": "G2", "position": [26, 3]}],
            "mission": "(R1 | R2)(G1 & G2)",
            "events": [{"type": "fail", "robot": "R2", "at": 6.0}],
            "sim": {"frame_period": 1.0},
        }
    )
    return Simulation(sc).run()


def test_plot_run_on_given_axes() -> None:
    fig, ax = plt.subplots()
    out = plot_run(_result(), ax=ax)
    assert out is ax
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("R1 (car)" in x for x in labels) and any("failed" in x for x in labels)
    assert "tiny" in ax.get_title()
    texts = {t.get_text() for t in ax.texts}
    assert {"G1", "G2"} <= texts
    plt.close(fig)


def test_save_figure_and_frame(tmp_path: Path) -> None:
    res = _result()
    p = save_figure(res, tmp_path / "final.png", dpi=60)
    with Image.open(p) as im:
        assert im.size[0] > 300 and im.size[1] > 200
    fig, ax = plt.subplots()
    plot_frame(res, res.frames[len(res.frames) // 2], ax=ax)
    assert "t =" in ax.get_title()
    plt.close(fig)


def test_animation(tmp_path: Path) -> None:
    res = _result()
    p = save_animation(res, tmp_path / "run.gif", max_frames=8, dpi=40)
    with Image.open(p) as im:
        assert 2 <= im.n_frames <= 9
