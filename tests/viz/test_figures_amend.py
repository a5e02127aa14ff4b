"""The figure of a run with an amendment shows it: the robots' places at its time, a note
with its text, the new goal outlined and the dropped goal greyed out (the shipped scenario)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.colors import to_hex
from matplotlib.lines import Line2D
from matplotlib.text import Text

from grammps.sim.loop import Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario, shipped_scenarios
from grammps.viz import plot_frame, plot_run, save_figure


@cache
def _result() -> RunResult:
    sc = SimScenario.load(shipped_scenarios()["walled-amendment"])
    return Simulation(sc).run()


def _by_gid(ax: plt.Axes) -> dict[str, object]:
    return {str(a.get_gid()): a for a in ax.get_children() if a.get_gid()}


def test_the_run_figure_shows_the_amendment(tmp_path: Path) -> None:
    res = _result()
    assert res.completed
    fig, ax = plt.subplots()
    plot_run(res, ax=ax)
    arts = _by_gid(ax)
    note = arts["amendments"]
    assert isinstance(note, Text)
    assert note.get_text() == "amended at t = 130 s: (R1 | R2)(G5) (dropped G3; added G5)"
    for robot in ("R1", "R2"):  # where each robot was at the amendment
        mark = arts[f"amendment:0:{robot}"]
        assert isinstance(mark, Line2D) and mark.get_marker() == "D"
    new, dropped, old = arts["goal:G5"], arts["goal:G3"], arts["goal:G1"]
    assert isinstance(new, Line2D) and isinstance(dropped, Line2D) and isinstance(old, Line2D)
    assert to_hex(new.get_markeredgecolor()) != to_hex(old.get_markeredgecolor())
    assert dropped.get_marker() == "X" and to_hex(dropped.get_markerfacecolor()) == "#9e9e9e"
    label = arts["goal-label:G5"]
    assert isinstance(label, Text) and label.get_text() == "G5 (new at 130 s)"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {
        "goal added by an amendment",
        "goal dropped by an amendment",
        "robots at an amendment",
    } <= set(labels)
    assert "1 amendment" in ax.get_title() and "(1 dropped)" in ax.get_title()
    plt.close(fig)
    assert save_figure(res, tmp_path / "final.png").stat().st_size > 0


def test_a_frame_before_the_amendment_has_no_new_goal_yet() -> None:
    res = _result()
    early = next(f for f in res.frames if 100 < f.time < 130)
    fig, ax = plt.subplots()
    plot_frame(res, early, ax=ax)
    arts = _by_gid(ax)
    new, walled = arts["goal:G5"], arts["goal:G3"]
    assert isinstance(new, Line2D) and not new.get_visible()
    assert isinstance(walled, Line2D) and walled.get_marker() == "X"  # unreachable, not dropped
    assert to_hex(walled.get_markerfacecolor()) != "#9e9e9e"
    plt.close(fig)
    late = next(f for f in res.frames if f.time > 131)
    fig, ax = plt.subplots()
    plot_frame(res, late, ax=ax)
    arts = _by_gid(ax)
    assert arts["goal:G5"].get_visible()  # type: ignore[attr-defined]
    assert to_hex(arts["goal:G3"].get_markerfacecolor()) == "#9e9e9e"  # type: ignore[attr-defined]
    labels = {t.get_text() for t in ax.get_legend().get_texts()}
    assert "goal added by an amendment" in labels
    assert "robots at an amendment" not in labels  # a frame does not mark them
    plt.close(fig)
