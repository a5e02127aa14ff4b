"""Where exact search stops paying: the exact/heuristic crossover, an explicit input.

The spec asks the planner to switch a component from exhaustive search to annealing "at the size
where both cost the same time (measured, not guessed)". A :class:`Calibration` holds such a
measurement: exact-search times, the default heuristic's times, and the crossover sizes derived
from them (the largest ``n`` whose predicted exact time is still below the heuristic's).

Which calibration decides is an explicit, reproducible input, never a side effect:

1. an explicit ``calibration=`` argument (:class:`~grammps.planner.PlannerParams`,
   :func:`~grammps.planner.tsp.solve_tsp`, :func:`~grammps.planner.mtsp.solve_mtsp`,
   ``grammps plan --calibration``) wins; else
2. the environment variable ``GRAMMPS_CALIBRATION``; else
3. the built-in table :data:`DEFAULT_CALIBRATION` (measured on the development machine).

Each of the first two is a :class:`Calibration`, or ``"default"`` (the built-in table),
``"machine"`` (this machine's own measurement: the cache file if it matches this machine, the
library versions and the kernels' source, else measured now, about 1.5 s, and stored), or the
path of a JSON file (as written by :meth:`Calibration.to_json`; used as it is, whatever machine
wrote it). So the same mission, seed and calibration give the same plan on every machine; only
``"machine"`` reads or writes the user's cache, and a cache that cannot be written is reported
(a :class:`CalibrationCacheWarning`), the measurement still being used for the process.

:func:`calibrate` times, on random Euclidean instances, the exact TSP (Held–Karp) and the exact
MTSP (per-robot Held–Karp + partition DP; lexicographic for min-max/min-sum, Pareto for a
weighted metric) for growing ``n``, and the default heuristic (iterated local search with its
automatic iteration budget and patience) on the same sizes. Exact times are predicted from the
measured curves (log-linear between sizes; beyond them the last measured growth per goal, at
least the asymptotic 2x for Held–Karp and 3x for the partition; between the measured 2 and 4
robots by interpolation, beyond them linearly in ``m - 1``), the heuristic's by a power law in
``n`` and ``m``. Up to 4 goals ``"auto"`` is always exact.

Cache directory: ``$GRAMMPS_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/grammps`` (an absolute
path), else ``~/.cache/grammps``; file ``planner-calibration.json``.

A time limit also caps exact search: :meth:`Calibration.use_exact_tsp` and
:meth:`Calibration.use_exact_mtsp` refuse exact search when twice its predicted time exceeds it
(the dynamic programs cannot be interrupted once started).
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
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TypeAlias

import numba
import numpy as np

from grammps.errors import InputError
from grammps.planner import _kernels as K

__all__ = [
    "CALIBRATION_ENV",
    "CALIBRATION_FILE",
    "CALIBRATION_VERSION",
    "DEFAULT_CALIBRATION",
    "EXACT_SAFETY",
    "PRESETS",
    "Calibration",
    "CalibrationCacheWarning",
    "CalibrationError",
    "CalibrationSpec",
    "cache_dir",
    "calibrate",
    "check_spec",
    "get_calibration",
    "load_calibration",
    "machine_calibration",
    "read_calibration",
    "store_calibration",
]

CALIBRATION_VERSION = 1
CALIBRATION_FILE = "planner-calibration.json"
#: The environment variable that names the calibration when no argument does.
CALIBRATION_ENV = "GRAMMPS_CALIBRATION"
#: Named calibrations: the built-in table, and this machine's own (cached) measurement.
PRESETS = ("default", "machine")
#: An exact search runs under a time limit only if this many times its predicted time fits.
EXACT_SAFETY = 2.0
#: Robot counts for which the MTSP crossover is tabulated (larger ``m`` use the last one's model).
_M_TABLE = tuple(range(2, 9))
#: Up to this many goals ``"auto"`` is always exact (sub-millisecond for any metric and m <= 8).
_ALWAYS_EXACT = 4


class CalibrationError(InputError, ValueError):
    """A calibration that cannot be used: an unknown name, an unreadable or malformed file.

    Both bad input (exit status 2 on the command line) and a ``ValueError``.
    """


class CalibrationCacheWarning(UserWarning):
    """The calibration cache could not be read from or written to (the reason is the message)."""


def cache_dir() -> Path:
    """``$GRAMMPS_CACHE_DIR``, else ``$XDG_CACHE_HOME/grammps``, else ``~/.cache/grammps``.

    A relative ``XDG_CACHE_HOME`` is ignored (the XDG rule). Raises :class:`OSError` when no
    location can be determined (no ``HOME`` and no password-database entry).
    """
    env = os.environ.get("GRAMMPS_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and os.path.isabs(xdg):
        return Path(xdg) / "grammps"
    try:
        home = Path.home()
    except (RuntimeError, KeyError) as e:
        raise OSError(
            f"no cache directory: HOME is not set and the user has no home ({e}); "
            "set GRAMMPS_CACHE_DIR"
        ) from None
    return home / ".cache" / "grammps"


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
        weighted metrics); robot counts beyond the table take the smaller of the last entry
        and what the models give.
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
        try:
            return t_last * growth ** (n - n_last)
        except OverflowError:
            return math.inf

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
        if m in table:
            return table[m]
        model = _crossover_of(self, m, weighted)
        below = [mm for mm in table if mm < m]
        # more robots never make exact search cheaper: at most the last tabulated entry
        return min(model, table[max(below)]) if below else model

    def use_exact_tsp(self, n: int, time_limit: float | None = None) -> bool:
        """Whether ``"auto"`` solves a TSP of ``n`` goals exactly (within ``time_limit``)."""
        return self._use(n, 1, False, time_limit)

    def use_exact_mtsp(
        self, n: int, m: int, weighted: bool = False, time_limit: float | None = None
    ) -> bool:
        """Whether ``"auto"`` solves an MTSP exactly (weighted: both metric weights > 0)."""
        return self._use(n, m, weighted, time_limit)

    def _use(self, n: int, m: int, weighted: bool, time_limit: float | None) -> bool:
        if n <= _ALWAYS_EXACT:
            return True  # well under a millisecond, whatever the time left
        if n > self.crossover(m, weighted):
            return False
        return time_limit is None or EXACT_SAFETY * self.exact_seconds(n, m, weighted) <= time_limit

    # -- persistence --------------------------------------------------------------------------

    def to_json(self) -> dict[str, Any]:
        """Plain data for a calibration file."""
        d = asdict(self)
        d["fingerprint"] = dict(self.fingerprint)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Calibration:
        """Inverse of :meth:`to_json` (raises ``KeyError``/``TypeError``/``ValueError``).

        ``fingerprint`` and ``version`` may be left out; so may the crossover tables, which are
        then computed from the measurements.
        """
        if not isinstance(d, dict):
            raise TypeError("a calibration is a JSON object")
        exact = tuple((str(k), int(m), int(n), float(t)) for k, m, n, t in d["exact"])
        heur = tuple((int(m), int(n), float(t)) for m, n, t in d["heuristic"])
        fit = (float(d["heur_a"]), float(d["heur_b"]), float(d["heur_m"]))
        for k, m, n, t in exact:
            if k not in ("tsp", "lex", "pareto") or m < 1 or n < 1:
                raise ValueError(f"bad exact row {[k, m, n, t]}")
        times = [t for *_, t in exact] + [t for *_, t in heur] + [fit[0]]
        if not all(math.isfinite(t) and t > 0 for t in times):
            raise ValueError("times must be finite and > 0 seconds")
        if not all(math.isfinite(x) for x in fit):
            raise ValueError("heur_a, heur_b and heur_m must be finite")
        cal = cls(
            exact=exact,
            heuristic=heur,
            heur_a=fit[0],
            heur_b=fit[1],
            heur_m=fit[2],
            fingerprint=tuple(
                sorted((str(k), str(v)) for k, v in dict(d.get("fingerprint", {})).items())
            ),
            version=int(d.get("version", CALIBRATION_VERSION)),
        )
        if "tsp_crossover" not in d:
            return _with_crossovers(cal)
        cal = dataclasses.replace(
            cal,
            tsp_crossover=int(d["tsp_crossover"]),
            mtsp_crossover=tuple((int(a), int(b)) for a, b in d["mtsp_crossover"]),
            mtsp_weighted_crossover=tuple(
                (int(a), int(b)) for a, b in d["mtsp_weighted_crossover"]
            ),
        )
        sizes = [cal.tsp_crossover] + [b for _, b in cal.mtsp_crossover]
        sizes += [b for _, b in cal.mtsp_weighted_crossover]
        if any(b < 0 for b in sizes):
            raise ValueError("crossover sizes must be >= 0")
        return cal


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


def _with_crossovers(cal: Calibration) -> Calibration:
    return dataclasses.replace(
        cal,
        tsp_crossover=_crossover_of(cal, 1, False),
        mtsp_crossover=tuple((m, _crossover_of(cal, m, False)) for m in _M_TABLE),
        mtsp_weighted_crossover=tuple((m, _crossover_of(cal, m, True)) for m in _M_TABLE),
    )


#: Exact-search times of the built-in calibration, in milliseconds, for n = 6, 7, ...
_DEFAULT_EXACT_MS: dict[tuple[str, int], tuple[float, ...]] = {
    ("tsp", 1): (0.09, 0.1, 0.15, 0.21, 0.37, 0.79, 1.6, 3.6, 7.7, 17, 38, 81, 320),
    ("lex", 2): (0.26, 0.25, 0.36, 0.68, 1.0, 2.2, 4.4, 8.4, 19, 43, 96),
    ("lex", 4): (0.31, 0.37, 0.68, 1.3, 2.3, 4.3, 11, 27, 66),
    ("pareto", 2): (0.17, 0.21, 0.31, 0.6, 1.1, 2.3, 5.0, 12, 26, 49),
    ("pareto", 4): (0.54, 1.1, 3.4, 9.0, 35, 87),
}
#: The default heuristic's times of the built-in calibration: ``(m, n, milliseconds)``.
_DEFAULT_HEURISTIC_MS = (
    (1, 8, 12), (1, 12, 26), (1, 16, 34), (1, 24, 37), (2, 8, 14), (2, 12, 32), (2, 16, 41),
    (2, 24, 42), (3, 8, 14), (3, 12, 36), (3, 16, 60),
)  # fmt: skip

#: The built-in calibration: used unless an argument or ``$GRAMMPS_CALIBRATION`` names another.
#: Times measured on the development machine (2 shared x86-64 cores, numba 0.68); crossovers
#: TSP 13 goals; min-max / min-sum MTSP 12 goals for 2 robots, 11 for 3, 10 for 4-6, 9 for 7-8
#: (and beyond); weighted MTSP 11 / 9 / 8 / 7.
DEFAULT_CALIBRATION = Calibration(
    exact=tuple(
        (kind, m, 6 + i, t / 1e3)
        for (kind, m), times in _DEFAULT_EXACT_MS.items()
        for i, t in enumerate(times)
    ),
    heuristic=tuple((m, n, t / 1e3) for m, n, t in _DEFAULT_HEURISTIC_MS),
    heur_a=0.0012,
    heur_b=1.163,
    heur_m=0.351,
    tsp_crossover=13,
    mtsp_crossover=((2, 12), (3, 11), (4, 10), (5, 10), (6, 10), (7, 9), (8, 9)),
    mtsp_weighted_crossover=((2, 11), (3, 9), (4, 8), (5, 8), (6, 8), (7, 7), (8, 7)),
    fingerprint=(("source", "built-in"),),
)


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
        Store the result as this machine's cached calibration (:func:`store_calibration`);
        when that fails a :class:`CalibrationCacheWarning` says why, and the measurement is
        still returned.
    budget
        Rough wall-time budget in seconds for the measurements (compilation excluded).
    """
    from grammps.planner.mtsp import solve_mtsp, warmup
    from grammps.planner.tsp import solve_tsp

    warmup()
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

    # every solve below names its method: the measurement never consults a calibration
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
    exact = tuple((names[k], m, n, max(t, 1e-9)) for k, m, n, t in meas if k in names)
    heur = tuple((m, n, max(t, 1e-9)) for k, m, n, t in meas if k == "heuristic")
    X = np.array([[1.0, math.log(n), math.log(m)] for m, n, _ in heur])
    y = np.array([math.log(max(t, 1e-6)) for _, _, t in heur])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    cal = _with_crossovers(
        Calibration(
            exact=exact,
            heuristic=heur,
            heur_a=float(math.exp(coef[0])),
            heur_b=float(coef[1]),
            heur_m=float(coef[2]),
            fingerprint=tuple(sorted(_fingerprint().items())),
        )
    )
    if save:
        try:
            store_calibration(cal)
        except OSError as e:
            warnings.warn(
                CalibrationCacheWarning(
                    f"the planner calibration was measured but cannot be stored ({e}); "
                    "it is used for this process only. Set GRAMMPS_CACHE_DIR to a writable "
                    "directory, or use the built-in calibration (GRAMMPS_CALIBRATION=default)"
                ),
                stacklevel=2,
            )
    return cal


def store_calibration(cal: Calibration, path: Path | None = None) -> Path:
    """Write ``cal`` as JSON (default: the cache file); return the path. Raises ``OSError``."""
    p = path if path is not None else cache_dir() / CALIBRATION_FILE
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + f".{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(cal.to_json(), indent=1))
        tmp.replace(p)
    finally:
        if tmp.exists():
            tmp.unlink()
    return p


def load_calibration(path: Path | None = None) -> Calibration | None:
    """The cached calibration if it exists and matches this machine and these kernels."""
    try:
        p = path if path is not None else cache_dir() / CALIBRATION_FILE
        d = json.loads(p.read_text())
        cal = Calibration.from_json(d)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if cal.version != CALIBRATION_VERSION or dict(cal.fingerprint) != _fingerprint():
        return None
    return cal


def read_calibration(path: str | os.PathLike[str]) -> Calibration:
    """A calibration file given by the user, used as it is (any machine's).

    Raises :class:`CalibrationError` naming the file when it cannot be read or is
    not a calibration of this version.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise CalibrationError(f"calibration file {str(p)!r} cannot be read: {e}") from None
    try:
        cal = Calibration.from_json(json.loads(text))
    except (ValueError, KeyError, TypeError) as e:
        what = f"missing field {e}" if isinstance(e, KeyError) else str(e)
        raise CalibrationError(
            f"calibration file {str(p)!r} is not a planner calibration ({what}); write one with "
            "grammps.planner.calibrate.calibrate() and store_calibration(), or use 'default'"
        ) from None
    if cal.version != CALIBRATION_VERSION:
        raise CalibrationError(
            f"calibration file {str(p)!r} has version {cal.version}, "
            f"this library reads version {CALIBRATION_VERSION}"
        )
    return cal


@functools.cache
def machine_calibration() -> Calibration:
    """This machine's calibration: the cache file if it is this machine's, else measured now
    (and stored; see :func:`calibrate`). Measured at most once per process."""
    cal = load_calibration()
    return cal if cal is not None else calibrate(save=True)


#: What names a calibration: the object itself, a preset name, or a JSON file's path.
CalibrationSpec: TypeAlias = "Calibration | str | os.PathLike[str] | None"


@functools.lru_cache(maxsize=16)
def _read_cached(path: str, mtime_ns: int, size: int) -> Calibration:
    return read_calibration(path)


def _named(spec: str | os.PathLike[str], origin: str) -> Calibration:
    if isinstance(spec, str):
        name = spec.strip()
        if name == "default":
            return DEFAULT_CALIBRATION
        if name == "machine":
            return machine_calibration()
        if not name:
            raise CalibrationError(
                f"{origin} is empty: expected 'default', 'machine' or a file path"
            )
        spec = name
    p = Path(spec)
    try:
        st = p.stat()
    except OSError as e:
        raise CalibrationError(
            f"{origin} {str(p)!r} is neither 'default', 'machine' nor a readable calibration "
            f"file ({e.strerror or e})"
        ) from None
    return _read_cached(str(p), st.st_mtime_ns, st.st_size)


def get_calibration(spec: CalibrationSpec = None) -> Calibration:
    """The calibration that decides: ``spec``, else ``$GRAMMPS_CALIBRATION``, else the default.

    Parameters
    ----------
    spec
        A :class:`Calibration`, ``"default"``, ``"machine"``, or a calibration file's path;
        ``None`` defers to the environment variable and then to :data:`DEFAULT_CALIBRATION`.

    Raises
    ------
    CalibrationError
        When the name is neither a preset nor a readable calibration file.
    """
    if isinstance(spec, Calibration):
        return spec
    if spec is not None:
        return _named(spec, "calibration")
    env = os.environ.get(CALIBRATION_ENV)
    if env:
        try:
            return _named(env, f"${CALIBRATION_ENV}")
        except CalibrationError as e:
            if f"${CALIBRATION_ENV}" in str(e):
                raise
            raise CalibrationError(f"${CALIBRATION_ENV}: {e}") from None
    return DEFAULT_CALIBRATION


def check_spec(spec: object) -> None:
    """Raise :class:`CalibrationError` unless ``spec`` can name a calibration (no file is
    read)."""
    if spec is None or isinstance(spec, Calibration | os.PathLike):
        return
    if isinstance(spec, str) and spec.strip():
        return
    raise CalibrationError(
        "calibration must be a Calibration, 'default', 'machine' or a calibration file path, "
        f"not {spec!r}"
    )
