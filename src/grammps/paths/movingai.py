"""Moving AI grid benchmarks: ``.map`` files and ``.scen`` scenario files.

Format (Sturtevant 2012, https://movingai.com/benchmarks/formats.html): a ``.map`` file is a
header ``type octile`` / ``height H`` / ``width W`` / ``map`` and ``H`` lines of ``W``
characters. ``.``, ``G`` and ``S`` (swamp) are passable; ``@``, ``O``, ``T`` (trees) are not;
``W`` (water, which only water may enter) is read as an obstacle. A ``.scen`` file is a
``version 1`` line and one problem a line: ``bucket map width height start_x start_y goal_x
goal_y optimal_length``, with the optimum for 8-connected moves of cost 1 and ``sqrt(2)`` and
no corner cutting — exactly the graph of :class:`~grammps.paths.grid.GridMap` on free cells.
A scenario's ``(x, y)`` is the cell ``(y, x)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from grammps.errors import InputError
from grammps.paths.grid import MAX_CELLS, Cell, GridMap, _regular_file

__all__ = ["MAX_SCEN_BYTES", "ScenProblem", "read_map", "read_scen"]

_PASSABLE = frozenset(".GS")
_BLOCKED = frozenset("@OTW")

#: character code -> 0 passable, 1 obstacle, 2 not a terrain character
_TERRAIN = np.full(256, 2, dtype=np.uint8)
_TERRAIN[[ord(c) for c in _PASSABLE]] = 0
_TERRAIN[[ord(c) for c in _BLOCKED]] = 1

#: the longest header line, scenario line or header value read (longer ones are refused)
_MAX_LINE = 4096


def _read_text(path: str | Path, max_bytes: int) -> str:
    """The file's ASCII text; at most ``max_bytes`` are read (a larger file is refused)."""
    _regular_file(path)
    try:
        with Path(path).open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise InputError(f"{path}: cannot read the file ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise InputError(f"{path}: the file is larger than {max_bytes} bytes: too large to read")
    try:
        return data.decode("ascii")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(
            f"{path}, line {line}: byte 0x{data[exc.start]:02x} is not ASCII text: "
            "not a Moving AI file"
        ) from None


def _header_int(path: str | Path, header: dict[str, tuple[int, str]], key: str) -> int:
    if key not in header:
        raise InputError(f"{path}: the header has no '{key}' line: not a Moving AI map")
    line, value = header[key]
    if not (value.isascii() and value.isdigit() and len(value) <= 9):
        raise InputError(
            f"{path}, line {line}: '{key}' must be a whole number from 1 to {MAX_CELLS}, "
            f"got {value[:20]!r}"
        )
    n = int(value)
    if n < 1:
        raise InputError(f"{path}, line {line}: '{key}' must be at least 1, got {n}")
    return n


def read_map(path: str | Path, *, resolution: float = 1.0, max_cells: int = MAX_CELLS) -> GridMap:
    """Read a Moving AI ``.map`` file; raise :class:`InputError` when it is malformed.

    The map's origin is ``(0, 0)``; line ``y`` of the grid is row ``y``. The header must
    give ``height`` and ``width`` (and, when it has one, ``type octile``) and may declare at
    most ``max_cells`` cells; the file must then hold exactly ``height`` lines of ``width``
    terrain characters (blank lines may follow). Nothing is allocated before the header has
    been checked against the lines that are really there.
    """
    if not (1 <= max_cells <= MAX_CELLS):
        raise ValueError(f"max_cells must be in [1, {MAX_CELLS}], got {max_cells}")
    # a line a row: width + "\r\n" bytes each, a generous header
    text = _read_text(path, 2 * max_cells + 2 * math.isqrt(max_cells) + 64 * _MAX_LINE)
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()  # the final newline ends the last line; it does not start another
    header: dict[str, tuple[int, str]] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(lines[i]) > _MAX_LINE:
            raise InputError(f"{path}, line {i + 1}: a header line of {len(lines[i])} characters")
        if len(parts) == 2:
            key = parts[0].lower()
            if key in header:
                raise InputError(f"{path}, line {i + 1}: '{key}' is given twice")
            header[key] = (i + 1, parts[1])
        elif parts:
            raise InputError(f"{path}, line {i + 1}: expected 'key value' or 'map'")
        i += 1
    if i == len(lines):
        raise InputError(f"{path}: no 'map' line: not a Moving AI map")
    if "type" in header and header["type"][1].lower() != "octile":
        line, value = header["type"]
        raise InputError(f"{path}, line {line}: map type {value[:20]!r}: only 'octile' is read")
    height = _header_int(path, header, "height")
    width = _header_int(path, header, "width")
    if height * width > max_cells:
        raise InputError(
            f"{path}: a {width} x {height} map has {height * width} cells, more than the "
            f"{max_cells} a map may have"
        )
    first = i + 1  # index of the first grid line
    body = [ln.removesuffix("\r") for ln in lines[first : first + height]]
    if len(body) < height:
        raise InputError(
            f"{path}: expected {height} map lines (the header's height), found {len(body)}"
        )
    for y, row in enumerate(body):
        if len(row) != width:
            raise InputError(
                f"{path}, line {first + 1 + y}: expected {width} characters (the header's "
                f"width), found {len(row)}"
            )
    extra = next((n for n in range(first + height, len(lines)) if lines[n].strip()), None)
    if extra is not None:
        raise InputError(
            f"{path}, line {extra + 1}: more map lines than the header's height {height}"
        )
    codes = np.frombuffer("".join(body).encode("ascii"), dtype=np.uint8).reshape(height, width)
    terrain = _TERRAIN[codes]
    if (terrain == 2).any():
        y, x = (int(v) for v in np.argwhere(terrain == 2)[0])
        raise InputError(
            f"{path}, line {first + 1 + y}, column {x + 1}: unknown terrain {body[y][x]!r} "
            "(passable: . G S; obstacles: @ O T W)"
        )
    costs = np.where(terrain == 1, math.inf, 1.0)
    try:
        return GridMap(costs, (0.0, 0.0), resolution)
    except ValueError as exc:
        raise InputError(f"{path}: cannot place the map: {exc}") from None


@dataclass(frozen=True)
class ScenProblem:
    """One problem of a ``.scen`` file.

    ``start`` and ``goal`` are ``(x, y)`` as in the file; :attr:`start_cell` and
    :attr:`goal_cell` are the grid cells ``(y, x)``. ``expected`` is the stated optimum and
    ``expected_text`` its spelling in the file, whose last digit tells its precision;
    ``line`` is the problem's line in the file (1-based; 0 when not read from a file).
    """

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    expected: float
    expected_text: str
    line: int = field(default=0, compare=False)

    @property
    def start_cell(self) -> Cell:
        """The start as a cell ``(row, col) = (y, x)``."""
        return (self.start[1], self.start[0])

    @property
    def goal_cell(self) -> Cell:
        """The goal as a cell ``(row, col) = (y, x)``."""
        return (self.goal[1], self.goal[0])

    @property
    def tolerance(self) -> float:
        """How far the stated optimum may be from the true one.

        Measured on the files (``docs/paths.md``): optima are *truncated*, not rounded, to
        their last printed digit — at least 6 significant digits (``%g`` drops trailing zeros:
        ``2`` means ``2.00000``) — and the 8-decimal ones were summed with ``sqrt(2)`` taken as
        ``1.414213562``, which is off by 4e-10 a diagonal move. So: one unit of the last
        significant digit, or 1e-9 of the value, whichever is larger.
        """
        v = abs(self.expected)
        mant = self.expected_text.lower().split("e")[0].lstrip("+-")
        digits = len(mant.replace(".", "").lstrip("0")) or 1
        if v == 0:
            return 1e-5
        unit = 10.0 ** (math.floor(math.log10(v)) - max(digits, 6) + 1)
        return max(unit, 1e-9 * v)


#: the largest ``.scen`` file read, in bytes
MAX_SCEN_BYTES = 256 * 2**20


def _scen_int(path: str | Path, n: int, what: str, text: str, low: int) -> int:
    if not (text.lstrip("-").isascii() and text.lstrip("-").isdigit() and len(text) <= 18):
        raise InputError(f"{path}, line {n}: {what} must be a whole number, got {text[:20]!r}")
    value = int(text)
    if value < low:
        raise InputError(f"{path}, line {n}: {what} must be at least {low}, got {value}")
    return value


def read_scen(path: str | Path) -> list[ScenProblem]:
    """Read a Moving AI ``.scen`` file (version 1); raise :class:`InputError` when malformed.

    Every problem line has nine fields: whole numbers (bucket and map size at least 0 and 1;
    coordinates are checked against the map by the caller) and an optimum that is a finite
    number ``>= 0``. Errors name the file and the line.
    """
    text = _read_text(path, MAX_SCEN_BYTES)
    out: list[ScenProblem] = []
    for n, line in enumerate(text.splitlines(), start=1):
        if len(line) > _MAX_LINE:
            raise InputError(f"{path}, line {n}: a line of {len(line)} characters")
        if not line.strip() or (n == 1 and line.split()[0].lower() == "version"):
            continue
        parts = line.split("\t") if "\t" in line else line.split()
        parts = [p.strip() for p in parts if p.strip()]
        if len(parts) != 9:
            raise InputError(f"{path}, line {n}: expected 9 fields, found {len(parts)}")
        bucket = _scen_int(path, n, "the bucket", parts[0], 0)
        width, height = (
            _scen_int(path, n, f"the map {w}", parts[i], 1)
            for w, i in (("width", 2), ("height", 3))
        )
        sx, sy, gx, gy = (
            _scen_int(path, n, f"the {what}", parts[i], -(2**62))
            for what, i in (("start x", 4), ("start y", 5), ("goal x", 6), ("goal y", 7))
        )
        try:
            expected = float(parts[8])
        except ValueError:
            expected = math.nan
        if not (math.isfinite(expected) and expected >= 0):
            raise InputError(
                f"{path}, line {n}: the optimal length must be a finite number >= 0, "
                f"got {parts[8][:20]!r}"
            )
        out.append(
            ScenProblem(
                bucket, parts[1], width, height, (sx, sy), (gx, gy), expected, parts[8], line=n
            )
        )
    return out
