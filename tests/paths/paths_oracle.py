"""Test helpers for grammps.paths: the grid graph rebuilt independently, solved by scipy."""

from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from data_dir import DATA_DIR
from grammps.paths._reference import moves
from grammps.paths.grid import Cell, GridMap

#: the shared data directory (see ``tests/data_dir.py``)
DATA = DATA_DIR
MOVINGAI = DATA / "movingai"


def scipy_graph(grid: GridMap) -> sp.csr_matrix:
    """The grid's graph as a sparse matrix, built cell by cell from the reference moves."""
    rows, cols = grid.shape
    src, dst, w = [], [], []
    for r in range(rows):
        for c in range(cols):
            for (tr, tc), cost in moves(grid, (r, c)):
                src.append(r * cols + c)
                dst.append(tr * cols + tc)
                w.append(cost)
    n = rows * cols
    return sp.csr_matrix((w, (src, dst)), shape=(n, n))


def scipy_field(grid: GridMap, goal: Cell) -> np.ndarray:
    """Every cell's cost to ``goal`` (``inf``: unreachable), by scipy's Dijkstra."""
    d = dijkstra(scipy_graph(grid), directed=True, indices=goal[0] * grid.cols + goal[1])
    return np.asarray(d).reshape(grid.shape)


def close(a: float, b: float, rel: float = 1e-9) -> bool:
    """Equal costs: both infinite, or within ``rel`` relative."""
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= rel * max(1.0, abs(b))


def path_cost(grid: GridMap, path: list[Cell]) -> float:
    """The cost of a path, raising AssertionError on a move the grid does not have."""
    total = 0.0
    for a, b in itertools.pairwise(path):
        options = dict(moves(grid, a))
        assert b in options, f"invalid move {a} -> {b}"
        total += options[b]
    return total
