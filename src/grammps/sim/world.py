"""The true world: obstacle shapes, rasterized on a fine grid that sensors and collisions use.

The raster's cell ``(row, col)`` covers ``origin + [col, col + 1) * resolution`` in ``x`` and
``origin + [row, row + 1) * resolution`` in ``y`` (the convention of
:class:`grammps.paths.grid.GridMap`). Shapes are kept as polygons (circles as 32-gons) for the
figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from grammps.errors import InputError
from grammps.paths.grid import GridMap
from grammps.sim.scenario import (
    CircleSpec,
    ClutterSpec,
    MapFileSpec,
    PolygonSpec,
    RectSpec,
    SimScenario,
)

__all__ = ["World", "build_prior", "build_world", "rasterize", "shape_polygon"]

BArr = npt.NDArray[np.bool_]
FArr = npt.NDArray[np.float64]

Shape = CircleSpec | RectSpec | PolygonSpec


def shape_polygon(shape: Shape) -> list[tuple[float, float]]:
    """The outline of a shape as a polygon (a circle as a 32-gon)."""
    if isinstance(shape, CircleSpec):
        (cx, cy), r = shape.center, shape.radius
        return [
            (cx + r * math.cos(2 * math.pi * k / 32), cy + r * math.sin(2 * math.pi * k / 32))
            for k in range(32)
        ]
    if isinstance(shape, RectSpec):
        return shape.corners()
    return list(shape.points)


def _points_in_polygon(px: FArr, py: FArr, poly: FArr) -> BArr:
    """Even-odd rule over arrays of points."""
    inside = np.zeros(px.shape, dtype=bool)
    n = poly.shape[0]
    for i in range(n):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % n]
        if y1 == y2:
            continue
        crosses = (py >= min(y1, y2)) & (py < max(y1, y2))
        xint = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (px < xint)
    return inside


def rasterize(shape: Shape, occ: BArr, origin: tuple[float, float], resolution: float) -> None:
    """Mark the raster cells whose centre lies in ``shape`` (in place)."""
    rows, cols = occ.shape
    ox, oy = origin
    if isinstance(shape, CircleSpec):
        (cx, cy), r = shape.center, shape.radius
        x0, x1, y0, y1 = cx - r, cx + r, cy - r, cy + r
    else:
        pts = np.array(shape_polygon(shape))
        x0, y0 = pts.min(axis=0)
        x1, y1 = pts.max(axis=0)
    c0 = max(0, math.floor((x0 - ox) / resolution))
    c1 = min(cols, math.ceil((x1 - ox) / resolution) + 1)
    r0 = max(0, math.floor((y0 - oy) / resolution))
    r1 = min(rows, math.ceil((y1 - oy) / resolution) + 1)
    if c0 >= c1 or r0 >= r1:
        return
    xs = ox + (np.arange(c0, c1) + 0.5) * resolution
    ys = oy + (np.arange(r0, r1) + 0.5) * resolution
    px, py = np.meshgrid(xs, ys)
    if isinstance(shape, CircleSpec):
        mask = (px - cx) ** 2 + (py - cy) ** 2 <= r * r
    else:
        mask = _points_in_polygon(px, py, pts)
    occ[r0:r1, c0:c1] |= mask


@dataclass
class World:
    """The truth: a fine occupancy raster plus the outlines of its obstacles.

    Parameters
    ----------
    occupancy
        ``(rows, cols)`` booleans, ``True`` = obstacle (the border cells are walls).
    origin, resolution
        Placement of the raster (see the module docstring).
    polygons
        Outlines of the obstacles given as shapes (drawn by the figures).
    from_map
        Cells that came from a map file (drawn as cells, not outlines), or None.
    """

    occupancy: BArr
    origin: tuple[float, float]
    resolution: float
    polygons: list[list[tuple[float, float]]] = field(default_factory=list)
    from_map: BArr | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the raster."""
        return (int(self.occupancy.shape[0]), int(self.occupancy.shape[1]))

    @property
    def size(self) -> tuple[float, float]:
        """``(width, height)`` in metres."""
        return (self.shape[1] * self.resolution, self.shape[0] * self.resolution)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)``."""
        w, h = self.size
        return (self.origin[0], self.origin[0] + w, self.origin[1], self.origin[1] + h)

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """The raster cell containing a point."""
        return (
            math.floor((y - self.origin[1]) / self.resolution),
            math.floor((x - self.origin[0]) / self.resolution),
        )

    def blocked(self, x: float, y: float) -> bool:
        """Whether the point is in an obstacle or off the world."""
        r, c = self.cell(x, y)
        rows, cols = self.shape
        return not (0 <= r < rows and 0 <= c < cols) or bool(self.occupancy[r, c])

    def add(self, shape: Shape) -> BArr:
        """Add an obstacle; returns the mask of the cells it newly covers."""
        before = self.occupancy.copy()
        rasterize(shape, self.occupancy, self.origin, self.resolution)
        self.polygons.append(shape_polygon(shape))
        return self.occupancy & ~before


def _map_layer(
    spec: MapFileSpec,
    scenario: SimScenario,
    shape: tuple[int, int],
    origin: tuple[float, float],
    resolution: float,
) -> BArr:
    """A map file resampled onto the raster (each raster cell takes the map cell at its centre)."""
    path = scenario.resolve(spec.file)
    suffix = path.suffix.lower()
    if suffix == ".map":
        grid = GridMap.from_movingai(path, resolution=spec.resolution)
        grid = GridMap(grid.costs, spec.origin, spec.resolution)
    elif suffix in (".png", ".bmp", ".gif", ".jpg", ".jpeg", ".pgm", ".pbm"):
        grid = GridMap.from_png(path, resolution=spec.resolution, origin=spec.origin)
    else:
        raise InputError(f"{path}: a map file must be a Moving AI .map or an image (.png)")
    rows, cols = shape
    xs = origin[0] + (np.arange(cols) + 0.5) * resolution
    ys = origin[1] + (np.arange(rows) + 0.5) * resolution
    mc = np.floor((xs - grid.origin[0]) / grid.resolution).astype(np.int64)
    mr = np.floor((ys - grid.origin[1]) / grid.resolution).astype(np.int64)
    inside_c = (mc >= 0) & (mc < grid.cols)
    inside_r = (mr >= 0) & (mr < grid.rows)
    obst = grid.obstacles
    out = np.zeros(shape, dtype=bool)
    rr, cc = np.meshgrid(
        np.clip(mr, 0, grid.rows - 1), np.clip(mc, 0, grid.cols - 1), indexing="ij"
    )
    out[:] = obst[rr, cc]
    out &= inside_r[:, None] & inside_c[None, :]
    return out


def _rock(rng: np.random.Generator, cx: float, cy: float, r: float) -> PolygonSpec:
    k = int(rng.integers(6, 10))
    angles = np.sort(rng.uniform(0, 2 * math.pi, k))
    radii = r * rng.uniform(0.65, 1.0, k)
    pts = [
        (cx + float(a) * math.cos(t), cy + float(a) * math.sin(t))
        for t, a in zip(angles, radii, strict=True)
    ]
    return PolygonSpec(type="polygon", points=pts)


def _clutter(
    spec: ClutterSpec, scenario: SimScenario, extent: tuple[float, float, float, float]
) -> list[PolygonSpec]:
    seed = scenario.seed if spec.seed is None else spec.seed
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = extent
    if spec.region is not None:
        x0, y0, x1, y1 = spec.region
    else:
        x0, x1, y0, y1 = x0 + 1, x1 - 1, y0 + 1, y1 - 1
    keep = [r.position for r in scenario.robots] + [g.position for g in scenario.goals]
    keep += [g.position for a in scenario.amendments for g in a.goals]  # goals to come
    rocks: list[PolygonSpec] = []
    tries = 0
    while len(rocks) < spec.count and tries < 50 * max(1, spec.count):
        tries += 1
        r = float(rng.uniform(*spec.radius))
        cx, cy = float(rng.uniform(x0 + r, x1 - r)), float(rng.uniform(y0 + r, y1 - r))
        if any(math.dist((cx, cy), p) < spec.clearance + r for p in keep):
            continue
        rocks.append(_rock(rng, cx, cy, r))
    return rocks


def build_world(scenario: SimScenario) -> World:
    """The true world of a scenario (shapes, map file and random clutter, border walls)."""
    ws = scenario.world
    res = ws.resolution
    map_grid = None
    if ws.size is not None:
        width, height = ws.size
        origin = ws.origin
    else:
        assert ws.map is not None
        path = scenario.resolve(ws.map.file)
        if path.suffix.lower() == ".map":
            map_grid = GridMap.from_movingai(path, resolution=ws.map.resolution)
        else:
            map_grid = GridMap.from_png(path, resolution=ws.map.resolution)
        width = map_grid.cols * ws.map.resolution
        height = map_grid.rows * ws.map.resolution
        origin = ws.map.origin
    cols, rows = max(1, round(width / res)), max(1, round(height / res))
    occ = np.zeros((rows, cols), dtype=bool)
    world = World(occ, (float(origin[0]), float(origin[1])), res)
    from_map = None
    if ws.map is not None:
        from_map = _map_layer(ws.map, scenario, occ.shape, world.origin, res)
        occ |= from_map
    for s in ws.obstacles:
        world.add(s)
    if ws.clutter is not None:
        for rock in _clutter(ws.clutter, scenario, world.extent):
            world.add(rock)
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    world.from_map = from_map
    for kind, items in (("robot", scenario.robots), ("goal", scenario.goals)):
        for it in items:
            if world.blocked(*it.position):
                raise InputError(
                    f"{scenario.name}: {kind} {it.name} at {list(it.position)} "
                    "is inside an obstacle"
                )
    return world


def build_prior(scenario: SimScenario, world: World) -> BArr:
    """The obstacle cells the robots know at the start, on the world's raster."""
    prior = scenario.prior_spec
    if prior.known == "world":
        return world.occupancy.copy()
    out = np.zeros(world.shape, dtype=bool)
    if prior.known == "shapes":
        for s in prior.obstacles:
            rasterize(s, out, world.origin, world.resolution)
        if prior.map is not None:
            out |= _map_layer(prior.map, scenario, world.shape, world.origin, world.resolution)
    return out
