"""Vote vectors: a path planner's advice to a robot's local navigator.

For a robot pose and a fan of candidate steering arcs (curvatures up to the vehicle's limit,
about two vehicle lengths long), each arc gets the *average cost to the goal of the cells it
crosses, weighted by the length of the arc inside each cell* (the paper's definition; cells
are cut exactly where the arc crosses grid lines). Those averages become preferences in
``[-1, 1]``:

* by default, linearly between the best arc (``+1``) and the worst (``-1``) of the fan; all
  equal gives 0 everywhere (no preference);
* with ``scale``, ``1 - 2 (avg - best) / scale`` clipped to ``[-1, 1]``, so that small cost
  differences stay small votes;
* an arc that reaches cells with no path to the goal (average ``inf``) votes ``-1``;
* an arc that runs into an obstacle or off the map is **vetoed: its vote is NaN**
  (``numpy.isnan`` finds them).

A robot standing on an obstacle cell (the map grew around it) is not trapped: the leading
obstacle cells of each arc, up to its first traversable cell, neither veto it nor count in its
average — arcs are judged by where they lead out to. An arc that never leaves the obstacle is
vetoed.

Omnidirectional robots use :func:`heading_votes`: straight segments in several headings.
:func:`arc_votes` takes any fan: each arc with its own starting heading, curvature and length
(a car's arc set, forward arcs and shorter backward ones, voted on and normalised together).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from grammps.paths import _kernels as K
from grammps.paths.dstar import PathPlanner
from grammps.paths.grid import GridMap

__all__ = ["arc_cells", "arc_votes", "curvature_fan", "heading_votes", "votes"]

FArr = npt.NDArray[np.float64]
IArr = npt.NDArray[np.int64]


def curvature_fan(max_curvature: float, count: int = 11) -> FArr:
    """``count`` curvatures evenly from ``-max_curvature`` (right) to ``+max_curvature`` (left)."""
    if not (math.isfinite(max_curvature) and max_curvature >= 0):
        raise ValueError(
            f"curvature_fan: max_curvature must be finite and >= 0, got {max_curvature}"
        )
    if count < 1:
        raise ValueError("curvature_fan: count must be >= 1")
    if count == 1:
        return np.zeros(1)
    return np.linspace(-max_curvature, max_curvature, count)


def _fan_cells(
    x: float, y: float, thetas: FArr, kappas: FArr, length: float, grid: GridMap
) -> tuple[IArr, IArr, FArr, IArr]:
    if not (math.isfinite(length) and length > 0):
        raise ValueError(f"arc length must be finite and > 0, got {length}")
    if not (np.isfinite(thetas).all() and np.isfinite(kappas).all()):
        raise ValueError("headings and curvatures must be finite")
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError("the pose must be finite")
    res = grid.resolution
    ox, oy = grid.origin
    lines = 2 * math.ceil(length / res) + 3
    turns = math.ceil(float(np.abs(kappas).max(initial=0.0)) * length / (2 * math.pi)) + 1
    per_arc = 4 * lines * turns + 4
    buf = np.empty(per_arc)
    total = per_arc * thetas.shape[0]
    out_r = np.empty(total, dtype=np.int64)
    out_c = np.empty(total, dtype=np.int64)
    out_len = np.empty(total)
    starts = np.empty(thetas.shape[0] + 1, dtype=np.int64)
    m = K.arc_fan(x, y, thetas, kappas, length, ox, oy, res, buf, out_r, out_c, out_len, starts)
    if m < 0:  # pragma: no cover - the buffers are sized for the worst case
        raise RuntimeError("arc buffers too small")
    return out_r[:m], out_c[:m], out_len[:m], starts


def arc_cells(
    pose: tuple[float, float, float], curvature: float, length: float, grid: GridMap
) -> tuple[IArr, FArr]:
    """The cells an arc crosses, in order, and the arc's length inside each.

    The arc starts at ``pose = (x, y, heading)`` (heading in radians from the ``x`` axis
    towards ``y``) and turns with ``curvature`` (``> 0``: towards increasing heading). Returns
    ``(cells, lengths)``: an ``(k, 2)`` array of ``(row, col)`` (possibly off the map) and
    their lengths, which add up to ``length``.
    """
    x, y, th = (float(v) for v in pose)
    r, c, ln, _ = _fan_cells(x, y, np.array([th]), np.array([float(curvature)]), length, grid)
    return np.stack([r, c], axis=1), ln


def _fan_cells_lengths(
    x: float, y: float, thetas: FArr, kappas: FArr, lengths: FArr, grid: GridMap
) -> tuple[IArr, IArr, FArr, IArr]:
    """:func:`_fan_cells` with a length per arc: one kernel call per distinct length, the
    arcs' cells put back in the arcs' order."""
    uniq = np.unique(lengths)
    if uniq.shape[0] == 1:
        return _fan_cells(x, y, thetas, kappas, float(uniq[0]), grid)
    n = thetas.shape[0]
    groups = []
    counts = np.zeros(n, dtype=np.int64)
    for length in uniq.tolist():
        idx = np.flatnonzero(lengths == length)
        r, c, ln, st = _fan_cells(x, y, thetas[idx], kappas[idx], length, grid)
        counts[idx] = np.diff(st)
        groups.append((idx, r, c, ln, st))
    starts = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=starts[1:])
    total = int(starts[-1])
    out_r = np.empty(total, dtype=np.int64)
    out_c = np.empty(total, dtype=np.int64)
    out_len = np.empty(total)
    for idx, r, c, ln, st in groups:
        arc = np.repeat(np.arange(idx.shape[0]), np.diff(st))
        dest = starts[idx][arc] + (np.arange(r.shape[0]) - st[arc])
        out_r[dest], out_c[dest], out_len[dest] = r, c, ln
    return out_r, out_c, out_len, starts


def _votes(
    planner: PathPlanner,
    x: float,
    y: float,
    thetas: FArr,
    kappas: FArr,
    length: float | FArr,
    grid: GridMap,
    scale: float | None,
) -> FArr:
    if isinstance(length, np.ndarray):
        rr, cc, ln, starts = _fan_cells_lengths(x, y, thetas, kappas, length, grid)
    else:
        rr, cc, ln, starts = _fan_cells(x, y, thetas, kappas, length, grid)
    n = thetas.shape[0]
    counted = np.zeros(rr.shape, dtype=np.uint8)
    veto_u8 = np.zeros(n, dtype=np.uint8)
    K.fan_mask(rr, cc, starts, grid.costs, counted, veto_u8)
    vetoed = veto_u8.astype(bool)
    g = np.full(rr.shape, math.inf)
    use = counted.astype(bool)
    if use.any():
        flat = rr[use] * grid.cols + cc[use]
        uniq, inverse = np.unique(flat, return_inverse=True)
        cells = np.stack([uniq // grid.cols, uniq % grid.cols], axis=1)
        g[use] = planner.costs_to_goal(cells)[inverse.reshape(-1)]
    avg = np.empty(n)
    K.fan_average(starts, counted, ln, g, avg)
    avg[vetoed] = math.nan
    out = np.full(n, math.nan)
    live = ~vetoed
    out[live & np.isinf(avg)] = -1.0
    fin = live & np.isfinite(avg)
    if fin.any():
        best = float(avg[fin].min())
        if scale is not None:
            if not (math.isfinite(scale) and scale > 0):
                raise ValueError(f"votes: scale must be finite and > 0, got {scale}")
            out[fin] = np.clip(1.0 - 2.0 * (avg[fin] - best) / scale, -1.0, 1.0)
        else:
            worst = float(avg[fin].max())
            out[fin] = 0.0 if worst == best else 1.0 - 2.0 * (avg[fin] - best) / (worst - best)
    return out


def votes(
    planner: PathPlanner,
    pose: tuple[float, float, float],
    curvatures: npt.ArrayLike,
    arc_length: float,
    grid: GridMap,
    *,
    scale: float | None = None,
) -> FArr:
    """One vote in ``[-1, 1]`` per steering arc; NaN marks a vetoed arc.

    Parameters
    ----------
    planner
        The planner of the robot's current goal (any :class:`~grammps.paths.dstar.PathPlanner`
        over ``grid``'s cells).
    pose
        ``(x, y, heading)`` in world units and radians.
    curvatures
        The candidate arcs' curvatures (``> 0`` turns left, towards increasing heading), e.g.
        :func:`curvature_fan` of the vehicle's limit.
    arc_length
        Length of every arc, about two vehicle lengths.
    grid
        The map: its geometry places the arcs, its obstacles veto them (usually the planner's
        own map).
    scale
        Cost difference that spans the whole vote range (see the module docstring); ``None``
        normalises over the fan.
    """
    x, y, th = (float(v) for v in pose)
    kappas = np.atleast_1d(np.asarray(curvatures, dtype=np.float64))
    thetas = np.full(kappas.shape, th)
    return _votes(planner, x, y, thetas, kappas, arc_length, grid, scale)


def heading_votes(
    planner: PathPlanner,
    position: tuple[float, float],
    headings: npt.ArrayLike,
    length: float,
    grid: GridMap,
    *,
    scale: float | None = None,
) -> FArr:
    """:func:`votes` for an omnidirectional robot: one straight segment per heading (radians)."""
    x, y = (float(v) for v in position)
    thetas = np.atleast_1d(np.asarray(headings, dtype=np.float64))
    return _votes(planner, x, y, thetas, np.zeros(thetas.shape), length, grid, scale)


def arc_votes(
    planner: PathPlanner,
    position: tuple[float, float],
    headings: npt.ArrayLike,
    curvatures: npt.ArrayLike,
    lengths: npt.ArrayLike,
    grid: GridMap,
    *,
    scale: float | None = None,
) -> FArr:
    """:func:`votes` for any fan of arcs: arc ``i`` leaves ``position`` in world heading
    ``headings[i]`` (radians), turns with ``curvatures[i]`` and is ``lengths[i]`` long.

    All arcs are normalised together (see the module docstring). A car backing up along
    curvature ``k`` from heading ``h`` traces the arc of heading ``h + pi`` and curvature
    ``-k``.

    >>> from grammps.paths.dstar import DStarLite
    >>> grid = GridMap(np.ones((3, 10)))
    >>> v = arc_votes(DStarLite(grid, (1, 9)), (4.5, 1.5), [0.0, math.pi], [0.0, 0.0],
    ...               [2.0, 1.0], grid)
    >>> v.tolist()
    [1.0, -1.0]
    """
    x, y = (float(v) for v in position)
    thetas = np.atleast_1d(np.asarray(headings, dtype=np.float64))
    kappas = np.atleast_1d(np.asarray(curvatures, dtype=np.float64))
    lens = np.atleast_1d(np.asarray(lengths, dtype=np.float64))
    if not (thetas.shape == kappas.shape == lens.shape) or thetas.ndim != 1:
        raise ValueError("arc_votes: headings, curvatures and lengths must have the same length")
    if thetas.shape[0] == 0:
        return np.zeros(0)
    if not np.isfinite(lens).all() or (lens <= 0).any():
        raise ValueError("arc length must be finite and > 0")
    return _votes(planner, x, y, thetas, kappas, lens, grid, scale)
