"""Map processing as the paper's Intercom does it: perception in, change list out.

A robot's perception is a fine local grid. Before it can travel to the other robots it is

1. reduced to the planning resolution (:func:`reduce_resolution`: a planning cell is an
   obstacle when any of its sub-cells is, else it takes their highest cost);
2. grown by the vehicle's size (:func:`grow_obstacles`), so that planning for the vehicle's
   centre keeps its body clear;
3. given a caution zone (:func:`add_caution`): cells near obstacles cost more, so paths keep
   a margin where they can;
4. compared with the map already known (:func:`diff`): only the cells that changed, with
   their new costs, travel (:class:`~grammps.paths.grid.Changes`).

:func:`process_perception` runs the whole pipeline on the window a perception covers.
Distances are between cell centres, in world units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from grammps.paths.grid import Changes, GridMap

__all__ = [
    "ProcessingParams",
    "add_caution",
    "diff",
    "grow_obstacles",
    "process_perception",
    "reduce_resolution",
]

FArr = npt.NDArray[np.float64]
BArr = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class ProcessingParams:
    """How perception becomes planning costs.

    Parameters
    ----------
    grow_radius
        Obstacles grow by this distance (world units, ``>= 0``): every cell whose centre is
        within it of an obstacle cell's centre becomes an obstacle.
    caution_width
        Width of the caution zone beyond the grown obstacles (world units, ``>= 0``).
    caution_cost
        Cost of a caution cell (``>= 1``; a cell keeps its own cost when that is higher).
    """

    grow_radius: float
    caution_width: float
    caution_cost: float = 3.0

    def __post_init__(self) -> None:
        for name in ("grow_radius", "caution_width"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"ProcessingParams: {name} must be finite and >= 0, got {v}")
        if not (math.isfinite(self.caution_cost) and self.caution_cost >= 1):
            raise ValueError(
                f"ProcessingParams: caution_cost must be finite and >= 1, got {self.caution_cost}"
            )

    @classmethod
    def for_vehicle(cls, width: float, caution_cost: float = 3.0) -> ProcessingParams:
        """The paper's choice: grow obstacles by the vehicle's width, then a caution zone of
        one more width."""
        return cls(grow_radius=width, caution_width=width, caution_cost=caution_cost)


def reduce_resolution(fine: GridMap, factor: int) -> GridMap:
    """Merge ``factor x factor`` blocks of cells into one (resolution times ``factor``).

    A coarse cell is an obstacle when any of its sub-cells is, else it takes their highest
    cost. The origin stays; when the shape is not a multiple of ``factor`` the last row and
    column of blocks are partial (the missing sub-cells count as free).
    """
    if int(factor) != factor or factor < 1:
        raise ValueError(f"reduce_resolution: factor must be a positive integer, got {factor}")
    f = int(factor)
    rows, cols = fine.shape
    rr, cc = -(-rows // f), -(-cols // f)
    pad = np.ones((rr * f, cc * f))
    pad[:rows, :cols] = fine.costs
    coarse = pad.reshape(rr, f, cc, f).max(axis=(1, 3))
    return GridMap._trusted(coarse, fine.origin, fine.resolution * f)


def _disc(radius_cells: float) -> list[tuple[int, int]]:
    k = math.floor(radius_cells + 1e-9)
    lim = radius_cells * radius_cells + 1e-9
    return [
        (dr, dc) for dr in range(-k, k + 1) for dc in range(-k, k + 1) if dr * dr + dc * dc <= lim
    ]


def _dilate(mask: BArr, radius_cells: float) -> BArr:
    """Cells whose centre lies within ``radius_cells`` of a ``True`` cell's centre."""
    out = mask.copy()
    rows, cols = mask.shape
    for dr, dc in _disc(radius_cells):
        if (dr == 0 and dc == 0) or abs(dr) >= rows or abs(dc) >= cols:
            continue
        src = mask[max(0, -dr) : rows - max(0, dr), max(0, -dc) : cols - max(0, dc)]
        out[max(0, dr) : rows - max(0, -dr), max(0, dc) : cols - max(0, -dc)] |= src
    return out


def grow_obstacles(grid: GridMap, radius: float) -> GridMap:
    """Every cell within ``radius`` (world units, centre to centre) of an obstacle becomes one."""
    if not (math.isfinite(radius) and radius >= 0):
        raise ValueError(f"grow_obstacles: radius must be finite and >= 0, got {radius}")
    grown = _dilate(np.isinf(grid.costs), radius / grid.resolution)
    return GridMap._trusted(np.where(grown, math.inf, grid.costs), grid.origin, grid.resolution)


def add_caution(grid: GridMap, width: float, cost: float) -> GridMap:
    """Cells within ``width`` of an obstacle (world units) cost at least ``cost``."""
    if not (math.isfinite(width) and width >= 0):
        raise ValueError(f"add_caution: width must be finite and >= 0, got {width}")
    if not (math.isfinite(cost) and cost >= 1):
        raise ValueError(f"add_caution: cost must be finite and >= 1, got {cost}")
    obst = np.isinf(grid.costs)
    zone = _dilate(obst, width / grid.resolution) & ~obst
    return GridMap._trusted(
        np.where(zone, np.maximum(grid.costs, cost), grid.costs), grid.origin, grid.resolution
    )


def diff(old: GridMap, new: GridMap) -> Changes:
    """The change list that turns ``old`` into ``new`` (same geometry required)."""
    if not old.same_geometry(new):
        raise ValueError("diff: the maps differ in shape, origin or resolution")
    cells = np.argwhere(old.costs != new.costs)
    return Changes(cells, new.costs[cells[:, 0], cells[:, 1]])


def process_perception(
    perception: GridMap,
    known: GridMap,
    params: ProcessingParams,
    observed: npt.ArrayLike | None = None,
) -> Changes:
    """The change list a perception brings to the known planning map.

    Parameters
    ----------
    perception
        What the robot sensed, at a resolution at least as fine as ``known``'s, anywhere on
        (or partly off) the known map: cost 1 free, ``> 1`` rough, ``inf`` obstacle.
    known
        The planning map as known so far (already processed).
    params
        Growth and caution (:class:`ProcessingParams`).
    observed
        Boolean mask over ``perception``: which of its cells were actually sensed (default:
        all). Unsensed cells bring nothing.

    Each sensed cell falls into the planning cell holding its centre; a planning cell takes the
    highest cost sensed in it (any obstacle makes it one). The sensed patch is grown and given
    its caution zone, and each planning cell of the window takes the higher of its known cost
    and the processed one — so perception adds obstacles and caution, never removes them (the
    terrain is static; to clear cells, build the new map and :func:`diff` it). Returns the
    cells whose cost changes.
    """
    if perception.resolution > known.resolution * (1 + 1e-9):
        raise ValueError("process_perception: the perception must be at least as fine as the map")
    mask = (
        np.ones(perception.shape, dtype=bool)
        if observed is None
        else np.asarray(observed, dtype=bool)
    )
    if mask.shape != perception.shape:
        raise ValueError(
            f"process_perception: observed has shape {mask.shape}, not {perception.shape}"
        )
    fr, fc = np.nonzero(mask)
    if fr.size == 0:
        return Changes.empty()
    centres = perception.cells_to_world(np.stack([fr, fc], axis=1))
    cells = known.world_to_cells(centres)
    on = (
        (cells[:, 0] >= 0)
        & (cells[:, 0] < known.rows)
        & (cells[:, 1] >= 0)
        & (cells[:, 1] < known.cols)
    )
    if not on.any():
        return Changes.empty()
    cells = cells[on]
    values = perception.costs[fr[on], fc[on]]
    margin = math.ceil((params.grow_radius + params.caution_width) / known.resolution) + 1
    r0 = max(0, int(cells[:, 0].min()) - margin)
    r1 = min(known.rows, int(cells[:, 0].max()) + margin + 1)
    c0 = max(0, int(cells[:, 1].min()) - margin)
    c1 = min(known.cols, int(cells[:, 1].max()) + margin + 1)
    raw = np.ones((r1 - r0, c1 - c0))
    np.maximum.at(raw, (cells[:, 0] - r0, cells[:, 1] - c0), values)
    patch = GridMap._trusted(raw, known.origin, known.resolution)
    patch = add_caution(
        grow_obstacles(patch, params.grow_radius), params.caution_width, params.caution_cost
    )
    before = known.costs[r0:r1, c0:c1]
    after = np.maximum(before, patch.costs)
    changed = np.argwhere(after != before)
    return Changes(changed + np.array([r0, c0]), after[changed[:, 0], changed[:, 1]])
