"""Compile the path planners' numba kernels ahead of the first real query."""

from __future__ import annotations

import math

import numpy as np

from grammps.paths.dstar import DStarLite
from grammps.paths.grid import Changes, GridMap
from grammps.paths.votes import curvature_fan, heading_votes, votes

__all__ = ["warmup"]


def warmup() -> None:
    """Run every kernel once on a tiny grid, so that later calls do not wait for numba.

    The kernels are compiled with ``cache=True``: the first process compiles and stores them
    (seconds), later ones load them (a fraction of a second). Call this once at start-up (the
    simulator, the command line); it is never needed for correctness.
    """
    grid = GridMap(np.ones((4, 5)), (0.0, 0.0), 1.0)
    change = Changes.of({(1, 2): math.inf, (2, 2): 2.0})
    full = DStarLite(grid, (0, 0), full_field=True)
    full.field()
    full.update(change)
    full.field()
    focused = DStarLite(grid, (0, 0))
    focused.set_focus([(3, 4)], 1.0)
    focused.path_from((3, 4))
    focused.update(change)
    focused.move_goal((0, 1))
    focused.set_focus([(3, 3)])
    focused.costs_to_goal(np.array([[3, 4], [3, 3]]))
    g2 = grid.apply(change)
    votes(focused, (4.5, 3.5, math.pi), curvature_fan(0.5, 3), 2.0, g2)
    heading_votes(focused, (4.5, 3.5), [0.0, math.pi], 2.0, g2)
