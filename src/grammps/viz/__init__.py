"""Figures and animations of runs (the only part of grammps that imports matplotlib)."""

from grammps.viz.animation import save_animation as save_animation
from grammps.viz.figures import plot_frame as plot_frame
from grammps.viz.figures import plot_run as plot_run
from grammps.viz.figures import save_figure as save_figure

__all__ = ["plot_frame", "plot_run", "save_animation", "save_figure"]
