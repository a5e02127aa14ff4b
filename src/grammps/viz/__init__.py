"""Figures and animations of runs (the only part of grammps that imports matplotlib)."""

from grammps.viz.animation import animation_frames as animation_frames
from grammps.viz.animation import save_animation as save_animation
from grammps.viz.figures import EndState as EndState
from grammps.viz.figures import end_states as end_states
from grammps.viz.figures import final_frame as final_frame
from grammps.viz.figures import plot_frame as plot_frame
from grammps.viz.figures import plot_run as plot_run
from grammps.viz.figures import save_figure as save_figure

__all__ = [
    "EndState",
    "animation_frames",
    "end_states",
    "final_frame",
    "plot_frame",
    "plot_run",
    "save_animation",
    "save_figure",
]
