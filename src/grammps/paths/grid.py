"""Grid maps: an 8-connected grid of traversal costs, and change lists between two of them.

Coordinates
-----------
A cell is ``(row, col)``. World ``x`` grows with ``col`` and world ``y`` grows with ``row``:
cell ``(r, c)`` covers ``origin + [c, c + 1) * resolution`` in ``x`` and
``origin + [r, r + 1) * resolution`` in ``y``. Drawn with ``y`` up (``imshow(costs,
origin="lower", extent=grid.extent)``), row 0 is at the bottom. Moving AI maps keep their
numbers: file line ``y`` is row ``y`` and character ``x`` is column ``x``, so a scenario's
``(x, y)`` is the cell ``(y, x)`` (those maps look flipped when drawn with ``y`` up; PNG images
are flipped on loading so that they do not).

The graph
---------
Cell costs are ``1`` (free), ``> 1`` (caution: dearer to cross) or ``inf`` (obstacle). The move
between 8-neighbours ``s`` and ``t`` costs ``step * resolution * (cost[s] + cost[t]) / 2`` with
``step`` 1 (orthogonal) or ``sqrt(2)`` (diagonal); it does not exist when either cell is an
obstacle, and a diagonal move also needs both cells beside it traversable (no corner cutting,
as the Moving AI benchmarks assume). Moves are symmetric. :func:`grid_edges` lists them.
"""

from __future__ import annotations

import math
import os
import stat
import tokenize
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from grammps.errors import InputError

#: what ``np.load`` may raise on a hostile ``.npy`` file (its header is parsed as Python)
_NPY_ERRORS = (
    OSError,
    ValueError,
    EOFError,
    SyntaxError,
    tokenize.TokenError,
    RecursionError,
    TypeError,
    MemoryError,
    OverflowError,
)

__all__ = [
    "MAX_CELLS",
    "MAX_COORDINATE",
    "MAX_COST",
    "MAX_RESOLUTION",
    "MIN_RESOLUTION",
    "Cell",
    "Changes",
    "GridMap",
    "Point",
    "grid_edges",
]

#: The most cells a map read from a file may have (``4096 x 4096``): the loaders refuse
#: larger ones before allocating anything (D* Lite needs about 60 bytes a cell).
MAX_CELLS = 4096 * 4096
#: The largest finite cell cost the loaders accept: a path across ``MAX_CELLS`` cells at
#: this cost stays far from floating-point overflow.
MAX_COST = 1e12
#: Bounds of a map's cell size (world units).
MIN_RESOLUTION = 1e-9
MAX_RESOLUTION = 1e9
#: Bound of every world coordinate of a map's corners.
MAX_COORDINATE = 1e15
#: A cell is at least this fraction of the map's largest corner coordinate, so that nearby
#: world points still fall into distinct cells (thousands of doubles across each cell).
_MIN_RELATIVE_CELL = 1e-12

#: a grid cell, ``(row, col)``
Cell: TypeAlias = tuple[int, int]
#: a point in the world, ``(x, y)``
Point: TypeAlias = tuple[float, float]

FArr: TypeAlias = npt.NDArray[np.float64]
IArr: TypeAlias = npt.NDArray[np.int64]


def _check_costs(costs: FArr, what: str) -> None:
    if np.isnan(costs).any():
        raise ValueError(f"{what}: costs must not be NaN")
    if costs.size and float(costs.min()) < 1.0:
        raise ValueError(f"{what}: costs must be >= 1 (1 = free, inf = obstacle)")


def _check_placement(rows: int, cols: int, origin: tuple[float, float], res: float) -> None:
    """Raise :class:`ValueError` unless a ``rows x cols`` map at ``origin`` with cells of
    ``res`` has well-defined world coordinates (finite, bounded, cells distinguishable)."""
    ox, oy = origin
    if not (math.isfinite(ox) and math.isfinite(oy)):
        raise ValueError(f"GridMap: origin must be finite, got ({ox}, {oy})")
    if not (math.isfinite(res) and MIN_RESOLUTION <= res <= MAX_RESOLUTION):
        raise ValueError(
            f"GridMap: resolution must be a number from {MIN_RESOLUTION:g} to "
            f"{MAX_RESOLUTION:g}, got {res}"
        )
    far = max(abs(ox), abs(oy), abs(ox + cols * res), abs(oy + rows * res))
    if not far <= MAX_COORDINATE:
        raise ValueError(
            f"GridMap: the map reaches coordinate {far:g}, beyond +-{MAX_COORDINATE:g}"
        )
    if res < _MIN_RELATIVE_CELL * far:
        raise ValueError(
            f"GridMap: cells of {res:g} are too small to tell apart at coordinate {far:g} "
            f"(at least {_MIN_RELATIVE_CELL:g} of it)"
        )


def _regular_file(path: str | Path) -> None:
    """Raise :class:`InputError` unless ``path`` is a regular file (a FIFO or a device would
    block or never end)."""
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise InputError(f"{path}: cannot read the file ({exc.strerror or exc})") from None
    except ValueError as exc:  # a NUL in the name
        raise InputError(f"{path!r}: cannot read the file ({exc})") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file"
        raise InputError(f"{path}: cannot read the file ({kind})")


def _readonly(a: npt.NDArray[Any]) -> npt.NDArray[Any]:
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class Changes:
    """A change list: new costs for some cells — what robots send each other about the map.

    Parameters
    ----------
    cells
        ``(k, 2)`` int array of ``(row, col)``.
    costs
        ``(k,)`` float array of the cells' new costs (``>= 1`` or ``inf``).

    When a cell appears more than once, the last entry wins. Both arrays are read-only copies.
    :meth:`to_dict` gives plain JSON (``inf`` as ``null``) and :meth:`from_dict` reads it back.

    Examples
    --------
    >>> ch = Changes.from_dict({"cells": [[1, 2]], "costs": [None]})
    >>> ch.to_dict()
    {'cells': [[1, 2]], 'costs': [None]}
    """

    cells: IArr
    costs: FArr

    def __post_init__(self) -> None:
        cells = np.array(self.cells, dtype=np.int64, order="C").reshape(-1, 2)
        costs = np.array(self.costs, dtype=np.float64).reshape(-1)
        if cells.shape[0] != costs.shape[0]:
            raise ValueError(f"Changes: {cells.shape[0]} cells but {costs.shape[0]} costs")
        _check_costs(costs, "Changes")
        object.__setattr__(self, "cells", _readonly(cells))
        object.__setattr__(self, "costs", _readonly(costs))

    @classmethod
    def empty(cls) -> Changes:
        """A change list that changes nothing."""
        return cls(np.zeros((0, 2), dtype=np.int64), np.zeros(0))

    @classmethod
    def of(cls, items: Mapping[Cell, float] | Iterable[tuple[Cell, float]]) -> Changes:
        """From ``{cell: cost}`` or ``[(cell, cost), ...]``."""
        pairs = list(items.items() if isinstance(items, Mapping) else items)
        if not pairs:
            return cls.empty()
        return cls(np.array([c for c, _ in pairs]), np.array([v for _, v in pairs], dtype=float))

    def __len__(self) -> int:
        return int(self.costs.shape[0])

    @property
    def rows(self) -> IArr:
        """The cells' rows."""
        return self.cells[:, 0]

    @property
    def cols(self) -> IArr:
        """The cells' columns."""
        return self.cells[:, 1]

    def merge(self, later: Changes) -> Changes:
        """This change list followed by ``later`` (``later`` wins on shared cells)."""
        return Changes(
            np.vstack([self.cells, later.cells]), np.concatenate([self.costs, later.costs])
        )

    def to_dict(self) -> dict[str, list[Any]]:
        """``{"cells": [[row, col], ...], "costs": [cost or None (inf), ...]}``: plain JSON."""
        return {
            "cells": self.cells.tolist(),
            "costs": [None if math.isinf(v) else float(v) for v in self.costs.tolist()],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Changes:
        """Read :meth:`to_dict`'s form; raise :class:`ValueError` when it is malformed."""
        try:
            cells = data["cells"]
            costs = [math.inf if v is None else float(v) for v in data["costs"]]
            arr = np.array(cells, dtype=np.int64)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"malformed change list: {exc}") from None
        if arr.size == 0 and not costs:
            return cls.empty()
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError("malformed change list: cells must be [[row, col], ...]")
        return cls(arr, np.array(costs, dtype=np.float64))


@dataclass(frozen=True, eq=False)
class GridMap:
    """An 8-connected grid of traversal costs, placed in the world.

    Parameters
    ----------
    costs
        ``(rows, cols)`` float64 costs: ``1`` free, ``> 1`` caution, ``inf`` obstacle (never
        NaN, never below 1). Stored as a read-only copy.
    origin
        World ``(x, y)`` of the corner of cell ``(0, 0)`` (its low-``x``, low-``y`` corner).
    resolution
        Side of a cell in world units, ``> 0``.

    The map is immutable: :meth:`apply` returns a new map. See the module docstring for the
    coordinate convention (``x`` with column, ``y`` with row) and the move costs.

    Examples
    --------
    >>> grid = GridMap.from_array(np.ones((3, 4)), resolution=0.5, origin=(10.0, 0.0))
    >>> grid.world_to_cell((11.2, 0.7))
    (1, 2)
    >>> grid.cell_to_world((1, 2))
    (11.25, 0.75)
    """

    costs: FArr
    origin: tuple[float, float] = (0.0, 0.0)
    resolution: float = 1.0

    def __post_init__(self) -> None:
        costs = np.array(self.costs, dtype=np.float64)
        if costs.ndim != 2 or costs.shape[0] < 1 or costs.shape[1] < 1:
            raise ValueError(f"GridMap: costs must be a non-empty 2-D array, got {costs.shape}")
        _check_costs(costs, "GridMap")
        ox, oy = (float(v) for v in self.origin)
        res = float(self.resolution)
        _check_placement(costs.shape[0], costs.shape[1], (ox, oy), res)
        object.__setattr__(self, "costs", _readonly(costs))
        object.__setattr__(self, "origin", (ox, oy))
        object.__setattr__(self, "resolution", res)

    @classmethod
    def _trusted(cls, costs: FArr, origin: tuple[float, float], resolution: float) -> GridMap:
        """A map over an already valid array that nobody else holds (no copy, no checks)."""
        grid = object.__new__(cls)
        object.__setattr__(grid, "costs", _readonly(costs))
        object.__setattr__(grid, "origin", origin)
        object.__setattr__(grid, "resolution", resolution)
        return grid

    # ------------------------------------------------------------------ shape and geometry

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (int(self.costs.shape[0]), int(self.costs.shape[1]))

    @property
    def rows(self) -> int:
        """Number of rows (cells along ``y``)."""
        return int(self.costs.shape[0])

    @property
    def cols(self) -> int:
        """Number of columns (cells along ``x``)."""
        return int(self.costs.shape[1])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the whole map (matplotlib's ``extent``)."""
        ox, oy = self.origin
        return (ox, ox + self.cols * self.resolution, oy, oy + self.rows * self.resolution)

    @property
    def obstacles(self) -> npt.NDArray[np.bool_]:
        """Boolean mask of obstacle cells."""
        return np.isinf(self.costs)

    def world_to_cell(self, point: Point) -> Cell:
        """The cell containing a world point (maybe outside the map: see :meth:`in_bounds`)."""
        x, y = point
        ox, oy = self.origin
        return (
            math.floor((float(y) - oy) / self.resolution),
            math.floor((float(x) - ox) / self.resolution),
        )

    def cell_to_world(self, cell: Cell) -> Point:
        """The world point at the centre of a cell."""
        r, c = cell
        ox, oy = self.origin
        return (ox + (c + 0.5) * self.resolution, oy + (r + 0.5) * self.resolution)

    def world_to_cells(self, points: npt.ArrayLike) -> IArr:
        """:meth:`world_to_cell` for an ``(k, 2)`` array of points; an ``(k, 2)`` array."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        ox, oy = self.origin
        out = np.empty(p.shape, dtype=np.int64)
        out[:, 0] = np.floor((p[:, 1] - oy) / self.resolution)
        out[:, 1] = np.floor((p[:, 0] - ox) / self.resolution)
        return out

    def cells_to_world(self, cells: npt.ArrayLike) -> FArr:
        """:meth:`cell_to_world` for an ``(k, 2)`` array of cells; an ``(k, 2)`` array."""
        c = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        ox, oy = self.origin
        out = np.empty(c.shape)
        out[:, 0] = ox + (c[:, 1] + 0.5) * self.resolution
        out[:, 1] = oy + (c[:, 0] + 0.5) * self.resolution
        return out

    def in_bounds(self, cell: Cell) -> bool:
        """Whether the cell lies on the map."""
        r, c = cell
        return 0 <= r < self.rows and 0 <= c < self.cols

    def contains(self, point: Point) -> bool:
        """Whether the world point lies on the map (any float: NaN or ``1e308`` is off it)."""
        x, y = point
        ox, oy = self.origin
        qx, qy = (float(x) - ox) / self.resolution, (float(y) - oy) / self.resolution
        return 0 <= qx < self.cols and 0 <= qy < self.rows

    def cost(self, cell: Cell) -> float:
        """The cost of one cell."""
        return float(self.costs[cell])

    def traversable(self, cell: Cell) -> bool:
        """Whether the cell is on the map and not an obstacle."""
        return self.in_bounds(cell) and math.isfinite(self.costs[cell])

    def same_geometry(self, other: GridMap) -> bool:
        """Same shape, origin and resolution (the cells mean the same places)."""
        return (
            self.shape == other.shape
            and self.origin == other.origin
            and self.resolution == other.resolution
        )

    # ------------------------------------------------------------------ new maps

    def copy(self) -> GridMap:
        """An independent copy."""
        return GridMap._trusted(self.costs.copy(), self.origin, self.resolution)

    def with_costs(self, costs: npt.ArrayLike) -> GridMap:
        """A map with the same geometry and other costs."""
        new = GridMap(np.asarray(costs, dtype=np.float64), self.origin, self.resolution)
        if new.shape != self.shape:
            raise ValueError(f"with_costs: shape {new.shape} is not the map's {self.shape}")
        return new

    def apply(self, changes: Changes) -> GridMap:
        """A new map with the change list applied (raises :class:`ValueError` off the map)."""
        self.check_changes(changes)
        costs = self.costs.copy()
        costs[changes.rows, changes.cols] = changes.costs
        return GridMap._trusted(costs, self.origin, self.resolution)

    def check_changes(self, changes: Changes) -> None:
        """Raise :class:`ValueError` when a change lies off the map."""
        if len(changes):
            r, c = changes.rows, changes.cols
            bad = (r < 0) | (r >= self.rows) | (c < 0) | (c >= self.cols)
            if bad.any():
                i = int(np.argmax(bad))
                raise ValueError(
                    f"change of cell {tuple(changes.cells[i].tolist())} is off the map"
                )

    # ------------------------------------------------------------------ loaders

    @classmethod
    def from_array(
        cls,
        array: npt.ArrayLike,
        *,
        resolution: float = 1.0,
        origin: tuple[float, float] = (0.0, 0.0),
        obstacle_cost: float = math.inf,
    ) -> GridMap:
        """From a numpy array: a boolean array marks obstacles (``True``); numbers are costs.

        ``obstacle_cost`` is what a ``True`` becomes (``inf`` by default). Row 0 of the array
        is row 0 of the map (lowest ``y``). Only booleans, integers and real floats are
        costs; finite costs above :data:`MAX_COST` are refused. Raises :class:`ValueError`
        (or :class:`TypeError` for other kinds of array).
        """
        a = np.asarray(array)
        if a.dtype == np.bool_:
            costs = np.where(a, obstacle_cost, 1.0)
        elif a.dtype.kind in "iuf":
            costs = a.astype(np.float64)
        else:
            raise TypeError(f"costs must be booleans or real numbers, not {a.dtype} values")
        if costs.ndim == 2 and bool((np.isfinite(costs) & (costs > MAX_COST)).any()):
            raise ValueError(f"finite costs must be at most {MAX_COST:g} (inf is an obstacle)")
        return cls(costs, origin, resolution)

    @classmethod
    def from_npy(
        cls,
        path: str | Path,
        *,
        resolution: float = 1.0,
        origin: tuple[float, float] = (0.0, 0.0),
        max_cells: int = MAX_CELLS,
    ) -> GridMap:
        """Read a ``.npy`` array (see :meth:`from_array`); raise :class:`InputError` when the
        file is not a 2-D cost array of at most ``max_cells`` cells.

        The header is checked (shape, kind of values, file size) before the data is read:
        a header that declares a huge array allocates nothing.
        """
        _regular_file(path)
        try:
            array = np.load(path, mmap_mode="r", allow_pickle=False)
        except _NPY_ERRORS as exc:
            # numpy parses the header with ast.literal_eval: a hostile header can raise any
            # of the parser's errors (SyntaxError, tokenize's TokenError, RecursionError, ...)
            reason = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
            raise InputError(f"{path}: cannot read the numpy array ({reason})") from None
        if not isinstance(array, np.ndarray):
            raise InputError(f"{path}: not a single numpy array (an .npz archive?)")
        if array.ndim != 2 or array.size == 0:
            raise InputError(
                f"{path}: not a cost map: expected a non-empty 2-D array, got shape {array.shape}"
            )
        if array.size > max_cells:
            raise InputError(
                f"{path}: a {array.shape[0]} x {array.shape[1]} array has {array.size} cells, "
                f"more than the {max_cells} a map may have"
            )
        try:
            _check_placement(array.shape[0], array.shape[1], origin, resolution)
        except ValueError as exc:
            raise InputError(f"{path}: cannot place the map: {exc}") from None
        try:
            return cls.from_array(np.array(array), resolution=resolution, origin=origin)
        except (ValueError, TypeError) as exc:
            raise InputError(f"{path}: not a cost map: {exc}") from None

    @classmethod
    def from_movingai(cls, path: str | Path, *, resolution: float = 1.0) -> GridMap:
        """Read a Moving AI ``.map`` file (see :func:`grammps.paths.movingai.read_map`)."""
        from grammps.paths.movingai import read_map

        return read_map(path, resolution=resolution)

    @classmethod
    def from_png(
        cls,
        path: str | Path,
        *,
        resolution: float = 1.0,
        origin: tuple[float, float] = (0.0, 0.0),
        threshold: float = 0.5,
        max_cells: int = MAX_CELLS,
    ) -> GridMap:
        """Read an occupancy image: dark pixels are obstacles, one pixel a cell.

        A pixel is an obstacle when its occupancy ``1 - luminance / 255`` exceeds
        ``threshold``. The image's top row becomes the map's last row (highest ``y``), so the
        map looks like the image when drawn with ``y`` up. Raises :class:`InputError` when the
        file cannot be read as an image, or has more than ``max_cells`` pixels (checked from
        the image's header, before anything is decoded: a decompression bomb is refused).
        """
        import warnings

        from PIL import Image

        _regular_file(path)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", Image.DecompressionBombWarning)
                with Image.open(path) as img:
                    width, height = img.size
                    if width * height > max_cells:
                        raise InputError(
                            f"{path}: a {width} x {height} image has {width * height} "
                            f"pixels, more than the {max_cells} cells a map may have"
                        )
                    if width * height == 0:
                        raise InputError(f"{path}: the image has no pixels")
                    try:
                        _check_placement(height, width, origin, resolution)
                    except ValueError as exc:
                        raise InputError(f"{path}: cannot place the map: {exc}") from None
                    lum = np.asarray(img.convert("L"), dtype=np.float64)
        except InputError:
            raise
        except _image_errors() as exc:
            reason = str(exc) or type(exc).__name__
            raise InputError(f"{path}: cannot read the image ({reason})") from None
        if lum.shape != (height, width):
            raise InputError(
                f"{path}: cannot read the image (decoded {lum.shape}, not {height} x {width})"
            )
        occupancy = 1.0 - lum / 255.0
        return cls(np.where(occupancy[::-1] > threshold, math.inf, 1.0), origin, resolution)


def _image_errors() -> tuple[type[BaseException], ...]:
    """What decoding a broken or hostile image may raise (Pillow, zlib, struct)."""
    import struct
    import zlib

    from PIL import Image

    return (
        OSError,  # UnidentifiedImageError, truncated files
        ValueError,
        SyntaxError,  # Pillow's "not a PNG file" and similar
        EOFError,
        IndexError,
        KeyError,
        TypeError,
        struct.error,
        zlib.error,
        MemoryError,
        Image.DecompressionBombError,
        Image.DecompressionBombWarning,
    )


def grid_edges(grid: GridMap) -> tuple[IArr, IArr, FArr]:
    """Every move of the grid's graph: ``(source, target, cost)`` over row-major cell indexes.

    Both directions of each move are listed. For building a ``scipy.sparse`` graph::

        src, dst, w = grid_edges(grid)
        graph = scipy.sparse.csr_matrix((w, (src, dst)), shape=(grid.costs.size,) * 2)
    """
    c = grid.costs
    rows, cols = grid.shape
    fin = np.isfinite(c)
    idx = np.arange(rows * cols, dtype=np.int64).reshape(rows, cols)
    srcs: list[IArr] = [np.zeros(0, dtype=np.int64)]
    dsts: list[IArr] = [np.zeros(0, dtype=np.int64)]
    ws: list[FArr] = [np.zeros(0)]
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)):
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        if r0 >= r1 or c0 >= c1:
            continue
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        ok = fin[a] & fin[b]
        step = 1.0
        if dr and dc:
            step = math.sqrt(2.0)
            ok &= fin[(slice(r0 + dr, r1 + dr), slice(c0, c1))]
            ok &= fin[(slice(r0, r1), slice(c0 + dc, c1 + dc))]
        srcs.append(idx[a][ok])
        dsts.append(idx[b][ok])
        ws.append((step * grid.resolution * 0.5) * (c[a][ok] + c[b][ok]))
    return np.concatenate(srcs), np.concatenate(dsts), np.concatenate(ws)
