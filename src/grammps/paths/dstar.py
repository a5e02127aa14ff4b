"""D* Lite, one planner per goal, searching backwards from the goal over a changing grid.

A :class:`DStarLite` answers *cost to the goal* and *best path to the goal* for any cell, and
stays exact while the map changes: :meth:`DStarLite.update` takes a change list and only
re-queues the cells whose moves changed; the repair happens at the next query and goes exactly
as far as that query needs (Koenig & Likhachev 2002, with the ``km`` key modifier).

Focused or full field
---------------------
By default (``full_field=False``) a query settles only what it needs: the search is an A*
from the goal towards the *focus* (a set of anchor cells, each with a radius, that the
heuristic points at; :meth:`DStarLite.set_focus`) and stops once every queried cell is
settled. Any cell may be queried, focused on or not — costs are exact either way; the focus only
decides how little has to be expanded. With ``full_field=True`` the planner keeps the whole
cost field settled (a Dijkstra, repaired everywhere after each change) and every query is a
look-up. ``docs/paths.md`` has the measurements behind the default: driving through unknown
terrain, focused repairs took 80 x fewer expansions and 5 x less time than full-field ones,
whose worst replan was slower than a full scipy recomputation; for the cost provider's queries
(robots and goals all over the map) focused planners were slightly faster too.

A query cell ``q`` is *settled* when ``g(q) == rhs(q)`` and its key is not above the queue's
smallest key; then ``g(q)`` is its exact cost (LPA*'s invariant), and following the cheapest
move from a settled cell only visits settled cells, so :meth:`DStarLite.path_from` has exactly
that cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from grammps.paths import _kernels as K
from grammps.paths.grid import Cell, Changes, GridMap
from grammps.paths.planner import PathPlanner

__all__ = ["DStarLite", "PathPlanner", "PlannerStats"]  # PathPlanner: grammps.paths.planner

FArr = npt.NDArray[np.float64]
IArr = npt.NDArray[np.int64]

#: the heuristic is scaled down by this much so that rounding never makes it inconsistent
_H_SHRINK = 1e-12
#: re-key the whole queue (instead of raising ``km``) only when that is this cheap: raising
#: ``km`` is D* Lite's own way, and measured faster on the navigation benchmark
_REKEY_WORK = 1 << 10
_INITIAL_HEAP = 1024
#: "no per-anchor radii" (one radius for all anchors) for the focus kernel
_NO_RADII: FArr = np.zeros(0)


#: the arrays every D* Lite kernel takes first (cost, g, rhs, heap nodes and keys, heap
#: positions, int and float state, directions, focus anchors and radii)
_SearchState = tuple[
    K.FArr, K.FArr, K.FArr, K.I32Arr, K.FArr, K.FArr, K.I32Arr, K.IArr, K.FArr,
    K.IArr, K.IArr, K.IArr, K.FArr, K.IArr, K.FArr,
]  # fmt: skip


@dataclass(frozen=True)
class PlannerStats:
    """Counters of a :class:`DStarLite` since it was made (all cumulative).

    ``expansions``: cells expanded (made consistent or raised); ``heap_pops``: queue tops
    looked at (expansions plus re-queued stale keys); ``updates``: change lists applied;
    ``changed_cells``: entries in them; ``searches``: queries that had to search.
    """

    expansions: int
    heap_pops: int
    updates: int
    changed_cells: int
    searches: int


class DStarLite:
    """D* Lite from one goal over a grid (see the module docstring): a
    :class:`~grammps.paths.planner.PathPlanner`.

    Parameters
    ----------
    grid
        The map; the planner keeps its own copy of the costs, changed by :meth:`update`.
    goal
        The goal cell ``(row, col)``; a goal on an obstacle is reachable from nowhere else.
    full_field
        Keep the whole cost field settled (every query a look-up) instead of searching only as
        far as the queries need.

    Examples
    --------
    >>> grid = GridMap.from_array(np.ones((4, 4)))
    >>> p = DStarLite(grid, (0, 0))
    >>> round(p.cost_to_goal((3, 3)), 6)  # three diagonal moves
    4.242641
    >>> p.update(Changes.of({(1, 1): math.inf, (2, 2): math.inf}))
    >>> round(p.cost_to_goal((3, 3)), 6)  # round the blocked diagonal: 4 + sqrt(2)
    5.414214
    >>> p.path_from((3, 3))
    [(3, 3), (2, 3), (1, 3), (0, 2), (0, 1), (0, 0)]
    """

    def __init__(self, grid: GridMap, goal: Cell, *, full_field: bool = False) -> None:
        rows, cols = grid.shape
        self._rows = rows
        self._cols = cols
        self._w = cols + 2
        self._n = (rows + 2) * (cols + 2)
        self._origin = grid.origin
        self._resolution = grid.resolution
        self._full = bool(full_field)
        cost = np.full((rows + 2, cols + 2), math.inf)
        cost[1:-1, 1:-1] = grid.costs
        self._cost: FArr = cost.reshape(-1)
        self._g: FArr = np.full(self._n, math.inf)
        self._rhs: FArr = np.full(self._n, math.inf)
        self._pos = np.full(self._n, -1, dtype=np.int32)
        cap = min(self._n, _INITIAL_HEAP)
        self._hn = np.zeros(cap, dtype=np.int32)
        self._hk1 = np.zeros(cap)
        self._hk2 = np.zeros(cap)
        self._ist = np.zeros(K.IST_LEN, dtype=np.int64)
        self._ist[K.I_W] = self._w
        self._fst = np.array([0.0, grid.resolution * (1.0 - _H_SHRINK)])
        self._off, self._offr, self._offc, self._wst = K.directions(self._w, grid.resolution)
        self._anc: IArr = np.zeros((0, 2), dtype=np.int64)
        self._arad: FArr = np.zeros(0)
        self._focused = False
        self._focus: tuple[IArr, FArr] = (self._anc, self._arad)
        self._scratch = np.zeros(self._n, dtype=np.uint8)
        self._query = np.zeros(1, dtype=np.int64)  # a one-cell query, reused
        #: a cell the last search left settled, the planner unchanged since (-1: none)
        self._settled = -1
        self._state: _SearchState = self._search_state()
        self._pristine = True  # nothing searched yet: every g is inf
        self._updates = 0
        self._changed = 0
        self._searches = 0
        g = self._flat(goal)
        self._ist[K.I_GOAL] = g
        self._rhs[g] = 0.0
        self._hn[0] = g
        self._hk1[0] = 0.0
        self._hk2[0] = 0.0
        self._pos[g] = 0
        self._ist[K.I_SIZE] = 1

    # ------------------------------------------------------------------ cells

    def _flat(self, cell: Cell) -> int:
        r, c = int(cell[0]), int(cell[1])
        if not (0 <= r < self._rows and 0 <= c < self._cols):
            raise ValueError(f"cell {(r, c)} is off the {self._rows} x {self._cols} map")
        return (r + 1) * self._w + c + 1

    def _flats(self, cells: npt.ArrayLike) -> IArr:
        a = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        r, c = a[:, 0], a[:, 1]
        bad = (r < 0) | (r >= self._rows) | (c < 0) | (c >= self._cols)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(
                f"cell {tuple(a[i].tolist())} is off the {self._rows} x {self._cols} map"
            )
        out: IArr = (r + 1) * self._w + c + 1
        return out

    def _cell(self, flat: int) -> Cell:
        r, c = divmod(int(flat), self._w)
        return (r - 1, c - 1)

    # ------------------------------------------------------------------ properties

    @property
    def goal(self) -> Cell:
        """The goal cell."""
        return self._cell(int(self._ist[K.I_GOAL]))

    @property
    def shape(self) -> tuple[int, int]:
        """The map's ``(rows, cols)``."""
        return (self._rows, self._cols)

    @property
    def full_field(self) -> bool:
        """Whether the planner keeps the whole field settled."""
        return self._full

    @property
    def grid(self) -> GridMap:
        """A snapshot of the map as the planner currently knows it."""
        costs = self._cost.reshape(self._rows + 2, self._w)[1:-1, 1:-1].copy()
        return GridMap._trusted(costs, self._origin, self._resolution)

    @property
    def focus(self) -> list[tuple[Cell, float]]:
        """The focus anchors, as ``(cell, radius)``."""
        anc, rad = self._focus
        return [((int(a[0]) - 1, int(a[1]) - 1), float(r)) for a, r in zip(anc, rad, strict=True)]

    @property
    def stats(self) -> PlannerStats:
        """Work counters (see :class:`PlannerStats`)."""
        return PlannerStats(
            expansions=int(self._ist[K.I_EXPANSIONS]),
            heap_pops=int(self._ist[K.I_POPS]),
            updates=self._updates,
            changed_cells=self._changed,
            searches=self._searches,
        )

    @property
    def expansions(self) -> int:
        """Cells expanded so far (cumulative)."""
        return int(self._ist[K.I_EXPANSIONS])

    @property
    def queued(self) -> int:
        """Cells waiting in the queue (inconsistent, or not yet proven consistent)."""
        return int(self._ist[K.I_SIZE])

    @property
    def nbytes(self) -> int:
        """Memory held by the planner's arrays, in bytes."""
        arrays = (self._cost, self._g, self._rhs, self._pos, self._hn, self._hk1, self._hk2)
        return sum(a.nbytes for a in arrays) + self._scratch.nbytes + self._anc.nbytes

    # ------------------------------------------------------------------ kernel calls

    def _room(self, extra: int) -> None:
        need = int(self._ist[K.I_SIZE]) + extra + 9
        cap = self._hn.shape[0]
        if need <= cap or cap >= self._n:
            return
        new = min(self._n, max(2 * cap, need))
        size = int(self._ist[K.I_SIZE])
        for name in ("_hn", "_hk1", "_hk2"):
            old = getattr(self, name)
            arr = np.zeros(new, dtype=old.dtype)
            arr[:size] = old[:size]
            setattr(self, name, arr)
        self._state = self._search_state()

    def _run(self, queries: IArr, exhaust: bool) -> None:
        self._settled = -1
        if self._ist[K.I_SIZE] == 0:
            return
        self._searches += 1
        if self._pristine and (exhaust or (len(self._anc) == 0 and self._fst[0] == 0.0)):
            self._fresh_search(queries, exhaust)
            return
        self._pristine = False
        while (
            K.compute(
                *self._state,
                queries,
                self._scratch,
                exhaust,
            )
            == K.NEED_ROOM
        ):
            self._room(self._hn.shape[0])

    def _search_state(self) -> _SearchState:
        """The arrays every D* Lite kernel call takes first, in the kernels' order.

        Kept in ``_state``, rebuilt when ``_room`` replaces the heap arrays or
        :meth:`set_focus` the anchors.
        """
        return (
            self._cost,
            self._g,
            self._rhs,
            self._hn,
            self._hk1,
            self._hk2,
            self._pos,
            self._ist,
            self._fst,
            self._off,
            self._offr,
            self._offc,
            self._wst,
            self._anc,
            self._arad,
        )

    def _fresh_search(self, queries: IArr, exhaust: bool) -> None:
        """The first search without a heuristic, by the one-key Dijkstra kernel (the same
        state as D* Lite's own loop would leave, at a plain Dijkstra's speed)."""
        size = int(self._ist[K.I_SIZE])
        self._pos[self._hn[:size]] = -1
        self._ist[K.I_SIZE] = 0
        self._g.fill(math.inf)
        cells = self._rows * self._cols
        hn = np.empty(cells, dtype=np.int32)
        hk = np.empty(cells)
        expansions, queued = K.fresh_search(
            self._cost,
            self._g,
            self._rhs,
            self._pos,
            hn,
            hk,
            self._off,
            self._offr,
            self._offc,
            self._wst,
            int(self._ist[K.I_GOAL]),
            queries,
            self._scratch,
            exhaust,
        )
        self._ist[K.I_EXPANSIONS] += expansions
        self._room(queued)
        K.adopt_queue(hn, hk, queued, self._hn, self._hk1, self._hk2, self._ist)
        self._pristine = False

    def _settle(self, flats: IArr) -> None:
        if self._full:
            self._run(flats[:0], True)
            return
        if not self._focused and flats.size:
            self.set_focus([self._cell(int(f)) for f in np.unique(flats)[:64]])
        self._run(flats, False)

    def _settle_one(self, f: int) -> None:
        """:meth:`_settle` one cell; nothing to do when it is settled and nothing has changed
        since (a path asked for right after the cost: no second kernel call)."""
        if f != self._settled:
            self._query[0] = f
            self._settle(self._query)
            self._settled = f

    # ------------------------------------------------------------------ queries

    def cost_to_goal(self, cell: Cell) -> float:
        """Exact cost of the cheapest path from ``cell`` to the goal; ``inf`` when none.

        Searches only as far as needed (see the module docstring). If the planner has no focus
        yet, the first query's cells become its focus.
        """
        f = self._flat(cell)
        self._settle_one(f)
        return float(self._g[f])

    def costs_to_goal(self, cells: npt.ArrayLike) -> FArr:
        """:meth:`cost_to_goal` of an ``(k, 2)`` array of cells, settled in one search."""
        flats = self._flats(cells)
        self._settle(flats)
        out: FArr = self._g[flats]
        return out

    def path_from(self, cell: Cell, max_cells: int | None = None) -> list[Cell]:
        """A cheapest path ``[cell, ..., goal]`` (8-connected moves), ``[]`` when none.

        Its cost is exactly :meth:`cost_to_goal` of ``cell``. With ``max_cells`` only the
        path's first cells (a robot needs its next move, not the whole way).
        """
        limit = self._rows * self._cols
        if max_cells is not None:
            if max_cells < 1:
                raise ValueError(f"max_cells must be >= 1, got {max_cells}")
            limit = min(limit, int(max_cells))
        f = self._flat(cell)
        self._settle_one(f)
        if self._g[f] == math.inf:
            return []
        n, out = K.trace_path(
            self._cost,
            self._g,
            self._off,
            self._offr,
            self._offc,
            self._wst,
            self._w,
            f,
            int(self._ist[K.I_GOAL]),
            limit,
        )
        if n == 0:  # pragma: no cover - would mean the settled invariant is broken
            raise RuntimeError("D* Lite: no descent from a settled cell")
        return [(r, c) for r, c in out[:n].tolist()]

    def compute(self, cells: npt.ArrayLike | None = None) -> None:
        """Settle ``cells`` now (``None``: the whole field), instead of at the next query."""
        if cells is None:
            self._run(np.zeros(0, dtype=np.int64), True)
        else:
            self._settle(self._flats(cells))

    def field(self) -> FArr:
        """The whole cost field, ``(rows, cols)`` (settles every cell first)."""
        self._run(np.zeros(0, dtype=np.int64), True)
        return self._g.reshape(self._rows + 2, self._w)[1:-1, 1:-1].copy()

    # ------------------------------------------------------------------ changes

    def update(self, changes: Changes) -> None:
        """Take a change list into account (cells off the map raise :class:`ValueError`).

        Only the cells whose moves changed are re-queued; the repair itself happens at the next
        query, and only as far as the query needs.
        """
        k = len(changes)
        if k == 0:
            return
        self._settled = -1
        self._room(9 * k)
        bad = K.apply_changes(*self._state, changes.cells, changes.costs, self._scratch)
        if bad >= 0:
            cell = tuple(changes.cells[bad].tolist())
            raise ValueError(f"cell {cell} is off the {self._rows} x {self._cols} map")
        self._updates += 1
        self._changed += k

    def move_goal(self, goal: Cell) -> None:
        """Move the goal to another cell; costs are repaired lazily like after a change."""
        f = self._flat(goal)
        self._settled = -1
        self._room(2)
        K.set_goal(*self._state, f)

    def set_focus(self, cells: npt.ArrayLike, radius: float | npt.ArrayLike = 0.0) -> None:
        """Point the search at these cells (the robots, the other goals...).

        ``radius`` (world units, one for all or one per cell) widens an anchor to every cell
        within that octile distance, e.g. the cells a robot's steering arcs cross. Call it when
        the robots move; it only affects how much work queries take, never their answers. In
        full-field mode the focus is recorded but not used.
        """
        a = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        if not a.flags.c_contiguous:
            a = np.ascontiguousarray(a)
        k = a.shape[0]
        if isinstance(radius, (float, int)):
            scalar, radii = float(radius), _NO_RADII
        else:
            scalar = 0.0
            radii = np.broadcast_to(np.asarray(radius, dtype=np.float64), (k,)).copy()
        anc: IArr = np.empty((k, 2), dtype=np.int64)
        rad: FArr = np.empty(k)
        status = K.set_focus(
            self._g,
            self._rhs,
            self._hn,
            self._hk1,
            self._hk2,
            self._pos,
            self._ist,
            self._fst,
            self._anc,
            self._arad,
            a,
            scalar,
            radii,
            anc,
            rad,
            not self._full,
            _REKEY_WORK,
        )
        if status >= 0:
            cell = tuple(a[status].tolist())
            raise ValueError(f"cell {cell} is off the {self._rows} x {self._cols} map")
        if status == K.FOCUS_BAD_RADIUS:
            raise ValueError("focus radii must be finite and >= 0")
        self._focused = True
        self._focus = (anc, rad)
        if not self._full and status == K.FOCUS_MOVED:
            self._settled = -1
            self._anc, self._arad = anc, rad
            self._state = self._search_state()
