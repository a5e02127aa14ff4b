"""Where exact search stops paying: the exact/heuristic crossover, measured on this machine.

The spec asks the planner to switch a component from exhaustive search to annealing "at the size
where both cost the same time (measured, not guessed)". :func:`calibrate` times, on random
Euclidean instances,

* the exact TSP (Held–Karp) and the exact MTSP (per-robot Held–Karp + partition DP; lexicographic
  for min-max/min-sum, Pareto for a weighted metric) for growing ``n``, and
* the default heuristic (iterated local search with its automatic iteration budget and patience)
  on the same sizes,

predicts exact times from the measured curves (log-linear between sizes; beyond them the last
measured growth per goal, at least the asymptotic 2x for Held–Karp and 3x for the partition;
between the measured 2 and 4 robots by interpolation, beyond them linearly in ``m - 1``), fits
a power law in ``n`` and ``m`` to the heuristic's times, and stores the crossover sizes (the
largest ``n`` whose predicted exact time is still below the heuristic's) in a JSON file under
the user cache directory. Later runs reuse the file while the machine, the library versions
and the kernels' source are unchanged. The measurement takes about 1.5 s once the kernels are
compiled; up to 4 goals ``"auto"`` is always exact.

Cache directory: ``$GRAMMPS_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/grammps``, else
``~/.cache/grammps``; file ``planner-calibration.json``.

A time limit also caps exact search: :meth:`Calibration.use_exact_tsp` and
:meth:`Calibration.use_exact_mtsp` refuse exact search when its predicted time exceeds it.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import os
import platform
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np

from grammps.planner import _kernels as K

__all__ = [
    "CALIBRATION_FILE",
    "CALIBRATION_VERSION",
    "Calibration",
    "cache_dir",
    "calibrate",
    "get_calibration",
    "load_calibration",
]

CALIBRATION_VERSION = 1
CALIBRATION_FILE = "planner-calibration.json"
#: Robot counts for which the MTSP crossover is tabulated (larger ``m`` use the last one's model).
_M_TABLE = tuple(range(2, 9))
#: Up to this many goals ``"auto"`` is always exact (sub-millisecond for any metric and m <= 8).
_ALWAYS_EXACT = 4


def cache_dir() -> Path:
    """``$GRAMMPS_CACHE_DIR``, else ``$XDG_CACHE_HOME/grammps``, else ``~/.cache/grammps``."""
    env = os.environ.get("GRAMMPS_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "grammps"


def _fingerprint() -> dict[str, str]:
    src = Path(K.__file__).read_bytes()
    return {
        "machine": f"{platform.node()}|{platform.machine()}|{os.cpu_count()}",
        "python": sys.version.split()[0],
        "numba": numba.__version__,
        "numpy": np.__version__,
        "kernels": hashlib.sha256(src).hexdigest()[:16],
    }


@dataclass(frozen=True)
class Calibration:
    """Measured exact and heuristic times and the crossover sizes derived from them.

    Attributes
    ----------
    exact
        Measured exact-search times ``(kind, m, n, seconds)``; ``kind`` is ``"tsp"``,
        ``"lex"`` (min-max / min-sum MTSP) or ``"pareto"`` (weighted MTSP).
    heuristic
        Measured default-heuristic times ``(m, n, seconds)``.
    heur_a, heur_b, heur_m
        Their fit: ``heur_a * n**heur_b * m**heur_m`` seconds.
    tsp_crossover
        Largest ``n`` the TSP's ``"auto"`` solves exactly.
    mtsp_crossover, mtsp_weighted_crossover
        ``(m, n)``: largest ``n`` solved exactly for ``m`` robots (min-max / min-sum, and
        weighted metrics); other ``m`` are computed from the same models.
    fingerprint
        Machine, library versions and kernel-source hash the measurement belongs to.
    """

    exact: tuple[tuple[str, int, int, float], ...]
    heuristic: tuple[tuple[int, int, float], ...]
    heur_a: float
    heur_b: float
    heur_m: float
    tsp_crossover: int = 0
    mtsp_crossover: tuple[tuple[int, int], ...] = ()
    mtsp_weighted_crossover: tuple[tuple[int, int], ...] = ()
    fingerprint: tuple[tuple[str, str], ...] = ()
    version: int = CALIBRATION_VERSION

    # -- models -------------------------------------------------------------------------------

    def _curve(self, kind: str, m: int, n: int) -> float:
        rows = sorted((nn, t) for k, mm, nn, t in self.exact if k == kind and mm == m)
        if not rows:
            return math.inf
        base = 2.0 if kind == "tsp" else 3.0
        if n <= rows[0][0]:
            return rows[0][1]
        for (n0, t0), (n1, t1) in itertools.pairwise(rows):
            if n0 <= n <= n1:
                w = (n - n0) / (n1 - n0)
                return math.exp((1 - w) * math.log(max(t0, 1e-9)) + w * math.log(max(t1, 1e-9)))
        n_last, t_last = rows[-1]
        growth = base
        if len(rows) >= 2 and rows[-2][1] > 0:
            n_prev, t_prev = rows[-2]
            growth = max(base, (t_last / t_prev) ** (1.0 / (n_last - n_prev)))
        return t_last * growth ** (n - n_last)

    def exact_seconds(self, n: int, m: int = 1, weighted: bool = False) -> float:
        """Predicted time of the exact search for ``n`` goals and ``m`` robots."""
        if m <= 1:
            return self._curve("tsp", 1, n)
        kind = "pareto" if weighted else "lex"
        ms = sorted({mm for k, mm, _, _ in self.exact if k == kind})
        if not ms:
            return math.inf
        if m in ms:
            return self._curve(kind, m, n)
        below = [mm for mm in ms if mm < m]
        above = [mm for mm in ms if mm > m]
        if below and above:
            lo, hi = below[-1], above[0]
            w = (m - lo) / (hi - lo)
            t_lo = max(self._curve(kind, lo, n), 1e-9)
            t_hi = max(self._curve(kind, hi, n), 1e-9)
            return math.exp((1 - w) * math.log(t_lo) + w * math.log(t_hi))
        ref = ms[-1] if below else ms[0]
        # beyond the measured robot counts: linear in the robots after the first
        return self._curve(kind, ref, n) * max(m - 1, 1) / max(ref - 1, 1)

    def heuristic_seconds(self, n: int, m: int = 1) -> float:
        """Predicted time of the default heuristic (no time limit) for ``n`` goals."""
        return float(self.heur_a * max(n, 1) ** self.heur_b * max(m, 1) ** self.heur_m)

    def crossover(self, m: int, weighted: bool = False) -> int:
        """Largest ``n`` for which exact search is predicted no slower than the heuristic."""
        if m <= 1:
            return self.tsp_crossover
        table = dict(self.mtsp_weighted_crossover if weighted else self.mtsp_crossover)
        return table[m] if m in table else _crossover_of(self, m, weighted)

    def use_exact_tsp(self, n: int, time_limit: float | None = None) -> bool:
        """Whether ``"auto"`` solves a TSP of ``n`` goals exactly (within ``time_limit``)."""
        return self._use(n, 1, False, time_limit)

    def use_exact_mtsp(
        self, n: int, m: int, weighted: bool = False, time_limit: float | None = None
    ) -> bool:
        """Whether ``"auto"`` solves an MTSP exactly (weighted: both metric weights > 0)."""
        return self._use(n, m, weighted, time_limit)

    def _use(self, n: int, m: int, weighted: bool, time_limit: float | None) -> bool:
        if n <= 1:
            return True
        if n > self.crossover(m, weighted):
            return False
        return time_limit is None or self.exact_seconds(n, m, weighted) <= time_limit

    # -- persistence --------------------------------------------------------------------------

    def to_json(self) -> dict[str, Any]:
        """Plain data for the cache file."""
        d = asdict(self)
        d["fingerprint"] = dict(self.fingerprint)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Calibration:
        """Inverse of :meth:`to_json` (raises ``KeyError``/``TypeError``/``ValueError``)."""
        return cls(
            exact=tuple((str(k), int(m), int(n), float(t)) for k, m, n, t in d["exact"]),
            heuristic=tuple((int(m), int(n), float(t)) for m, n, t in d["heuristic"]),
            heur_a=float(d["heur_a"]),
            heur_b=float(d["heur_b"]),
            heur_m=float(d["heur_m"]),
            tsp_crossover=int(d["tsp_crossover"]),
            mtsp_crossover=tuple((int(a), int(b)) for a, b in d["mtsp_crossover"]),
            mtsp_weighted_crossover=tuple(
                (int(a), int(b)) for a, b in d["mtsp_weighted_crossover"]
            ),
            fingerprint=tuple(sorted((str(k), str(v)) for k, v in d["fingerprint"].items())),
            version=int(d["version"]),
        )


def _crossover_of(cal: Calibration, m: int, weighted: bool) -> int:
    from grammps.planner.mtsp import MAX_EXACT_MTSP
    from grammps.planner.tsp import MAX_EXACT_TSP

    top = MAX_EXACT_TSP if m <= 1 else MAX_EXACT_MTSP
    # below _ALWAYS_EXACT goals exact search costs well under a millisecond: always worth it
    best = _ALWAYS_EXACT
    for n in range(_ALWAYS_EXACT + 1, top + 1):
        if cal.exact_seconds(n, m, weighted) <= cal.heuristic_seconds(n, m):
            best = n
    return best


def _instance(n: int, m: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pts = rng.random((n + m, 2)) * 100.0
    D = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    return D[:m, m:].copy(), D[m:, m:].copy()


def _best_time(f: Any, reps: int = 3) -> float:
    best = math.inf
    for _ in range(reps):
        tic = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - tic)
    return best


def calibrate(*, save: bool = True, budget: float = 1.5) -> Calibration:
    """Measure the exact and heuristic solvers on this machine; optionally store the result.

    Parameters
    ----------
    save
        Write the result to ``cache_dir() / CALIBRATION_FILE`` (errors writing are ignored:
        the calibration is still returned).
    budget
        Rough wall-time budget in seconds for the measurements (compilation excluded).
    """
    from grammps.planner.mtsp import solve_mtsp
    from grammps.planner.tsp import solve_tsp

    K.warmup()
    meas: list[tuple[str, int, int, float]] = []

    def sweep(kind: str, m: int, sizes: range | tuple[int, ...], share: float, f: Any) -> None:
        # time f(n) for growing n until one run exceeds a third of this sweep's share
        stop = time.perf_counter() + share * budget
        for n in sizes:
            first = time.perf_counter()
            f(n)
            t = time.perf_counter() - first
            if t < 0.01:
                t = min(t, _best_time(lambda n=n: f(n), 2))
            meas.append((kind, m, n, t))
            if t > share * budget / 3 or time.perf_counter() > stop:
                break

    def tsp_exact(n: int) -> None:
        S, D = _instance(n, 1, n)
        solve_tsp(S[0], D, method="exact")

    sweep("tsp_exact", 1, range(6, 21), 0.25, tsp_exact)
    for kind, beta, share in (("mtsp_exact", 0.0, 0.12), ("mtsp_weighted", 1.0, 0.08)):
        for m in (2, 4):

            def mtsp_exact(n: int, m: int = m, beta: float = beta) -> None:
                S, D = _instance(n, m, 100 + n)
                solve_mtsp(S, D, method="exact", beta=beta)

            sweep(kind, m, range(6, 17), share, mtsp_exact)
    for m in (1, 2, 3):

        def heuristic(n: int, m: int = m) -> None:
            S, D = _instance(n, m, 200 + n)
            if m == 1:
                solve_tsp(S[0], D, method="ils")
            else:
                solve_mtsp(S, D, method="ils")

        sweep("heuristic", m, (8, 12, 16, 24), 0.1, heuristic)
    return _fit(meas, save)


def _fit(meas: list[tuple[str, int, int, float]], save: bool) -> Calibration:
    names = {"tsp_exact": "tsp", "mtsp_exact": "lex", "mtsp_weighted": "pareto"}
    exact = tuple((names[k], m, n, t) for k, m, n, t in meas if k in names)
    heur = tuple((m, n, t) for k, m, n, t in meas if k == "heuristic")
    X = np.array([[1.0, math.log(n), math.log(m)] for m, n, _ in heur])
    y = np.array([math.log(max(t, 1e-6)) for _, _, t in heur])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    cal = Calibration(
        exact=exact,
        heuristic=heur,
        heur_a=float(math.exp(coef[0])),
        heur_b=float(coef[1]),
        heur_m=float(coef[2]),
        fingerprint=tuple(sorted(_fingerprint().items())),
    )
    cal = dataclasses.replace(
        cal,
        tsp_crossover=_crossover_of(cal, 1, False),
        mtsp_crossover=tuple((m, _crossover_of(cal, m, False)) for m in _M_TABLE),
        mtsp_weighted_crossover=tuple((m, _crossover_of(cal, m, True)) for m in _M_TABLE),
    )
    if save:
        try:
            d = cache_dir()
            d.mkdir(parents=True, exist_ok=True)
            tmp = d / (CALIBRATION_FILE + f".{os.getpid()}.tmp")
            tmp.write_text(json.dumps(cal.to_json(), indent=1))
            tmp.replace(d / CALIBRATION_FILE)
        except OSError:
            pass
    return cal


def load_calibration(path: Path | None = None) -> Calibration | None:
    """The stored calibration if it exists and matches this machine and these kernels."""
    p = path if path is not None else cache_dir() / CALIBRATION_FILE
    try:
        d = json.loads(p.read_text())
        cal = Calibration.from_json(d)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if cal.version != CALIBRATION_VERSION or dict(cal.fingerprint) != _fingerprint():
        return None
    return cal


@functools.cache
def get_calibration() -> Calibration:
    """This machine's calibration: loaded from the cache, else measured (and stored) once."""
    cal = load_calibration()
    return cal if cal is not None else calibrate(save=True)
