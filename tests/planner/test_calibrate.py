"""Calibration of the exact/heuristic crossover: measurement, models, cache file."""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from grammps.planner import _kernels, calibrate
from grammps.planner.calibrate import (
    CALIBRATION_FILE,
    Calibration,
    cache_dir,
    get_calibration,
    load_calibration,
)
from grammps.planner.mtsp import MAX_EXACT_MTSP, solve_mtsp
from grammps.planner.tsp import MAX_EXACT_TSP


@pytest.fixture
def tmp_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    monkeypatch.setenv("GRAMMPS_CACHE_DIR", str(tmp_path / "cache"))
    get_calibration.cache_clear()
    yield tmp_path / "cache"
    get_calibration.cache_clear()


@pytest.fixture(scope="module")
def measured(tmp_path_factory: pytest.TempPathFactory) -> tuple[Calibration, float]:
    _kernels.warmup()
    mp = pytest.MonkeyPatch()
    mp.setenv("GRAMMPS_CACHE_DIR", str(tmp_path_factory.mktemp("cal")))
    tic = time.perf_counter()
    cal = calibrate.calibrate(save=True)
    took = time.perf_counter() - tic
    mp.undo()
    return cal, took


def test_cache_dir_precedence(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("GRAMMPS_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "grammps"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "grammps"
    monkeypatch.setenv("GRAMMPS_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_dir() == tmp_path / "mine"


def test_measurement_is_quick_and_sane(measured: tuple[Calibration, float]) -> None:
    cal, took = measured
    assert took < 5.0  # ~1.5 s on an idle machine; the CI shares its cores
    assert 4 <= cal.tsp_crossover <= MAX_EXACT_TSP
    for m, n in cal.mtsp_crossover + cal.mtsp_weighted_crossover:
        assert m >= 2
        assert 4 <= n <= MAX_EXACT_MTSP
    kinds = {k for k, *_ in cal.exact}
    assert kinds == {"tsp", "lex", "pareto"}
    # the measured exact times grow with n; the heuristic fit is positive
    tsp = sorted((n, t) for k, _, n, t in cal.exact if k == "tsp")
    assert tsp[-1][1] > 10 * tsp[0][1]
    assert cal.heur_a > 0
    # at the crossover exact is predicted no slower than the heuristic, just beyond it slower
    n = cal.tsp_crossover
    if n < MAX_EXACT_TSP:
        assert cal.exact_seconds(n + 1) > cal.heuristic_seconds(n + 1)


def test_decisions_follow_the_crossover_and_the_time_limit(
    measured: tuple[Calibration, float],
) -> None:
    cal, _ = measured
    n = cal.tsp_crossover
    assert cal.use_exact_tsp(n) and not cal.use_exact_tsp(n + 1)
    assert not cal.use_exact_tsp(n, time_limit=1e-9)
    assert cal.use_exact_tsp(1, time_limit=1e-9)  # a single goal is a lookup
    m, nm = cal.mtsp_crossover[1]
    assert cal.use_exact_mtsp(nm, m) and not cal.use_exact_mtsp(nm + 1, m)
    assert cal.crossover(12) >= 4  # robot counts beyond the table come from the models
    rng = np.random.default_rng(0)
    S = rng.random((m, nm))
    D = rng.random((nm, nm))
    assert solve_mtsp(S, D, calibration=cal).method == "exact"
    assert solve_mtsp(S, D, calibration=cal, time_limit=1e-9, max_iterations=2).method == "ils"


def test_saved_file_is_reused(tmp_cache: Path, measured: tuple[Calibration, float]) -> None:
    cal, _ = measured
    calibrate._fit(_as_meas(cal), save=True)
    f = tmp_cache / CALIBRATION_FILE
    assert f.exists()
    loaded = load_calibration()
    assert loaded is not None and loaded.tsp_crossover == cal.tsp_crossover
    tic = time.perf_counter()
    assert get_calibration() == loaded  # no new measurement
    assert time.perf_counter() - tic < 0.5


def _as_meas(cal: Calibration) -> list[tuple[str, int, int, float]]:
    back = {"tsp": "tsp_exact", "lex": "mtsp_exact", "pareto": "mtsp_weighted"}
    rows = [(back[k], m, n, t) for k, m, n, t in cal.exact]
    rows += [("heuristic", m, n, t) for m, n, t in cal.heuristic]
    return rows


def test_stale_or_broken_files_are_ignored(
    tmp_cache: Path, measured: tuple[Calibration, float]
) -> None:
    cal, _ = measured
    tmp_cache.mkdir(parents=True)
    f = tmp_cache / CALIBRATION_FILE
    f.write_text("{not json")
    assert load_calibration() is None
    d = cal.to_json()
    d["fingerprint"]["kernels"] = "0000"  # kernels changed since
    f.write_text(json.dumps(d))
    assert load_calibration() is None
    d = cal.to_json()
    d["version"] = -1
    f.write_text(json.dumps(d))
    assert load_calibration() is None
    f.write_text(json.dumps(cal.to_json()))
    assert load_calibration() is not None


def test_model_interpolates_and_extrapolates() -> None:
    cal = Calibration(
        exact=(
            ("tsp", 1, 10, 1e-3),
            ("tsp", 1, 12, 4e-3),
            ("lex", 2, 10, 2e-3),
            ("lex", 4, 10, 8e-3),
            ("pareto", 2, 10, 4e-3),
        ),
        heuristic=((1, 10, 1e-2),),
        heur_a=1e-2,
        heur_b=0.0,
        heur_m=0.0,
    )
    assert cal.exact_seconds(11) == pytest.approx(2e-3)  # log-linear between 10 and 12
    assert cal.exact_seconds(13) == pytest.approx(8e-3)  # last growth (2x per goal) continues
    assert cal.exact_seconds(8) == pytest.approx(1e-3)  # below the table: the smallest time
    assert cal.exact_seconds(10, 3) == pytest.approx(4e-3)  # between 2 and 4 robots
    assert cal.exact_seconds(10, 7) == pytest.approx(8e-3 * 6 / 3)  # linear in m - 1 beyond
    assert cal.exact_seconds(11, 2, weighted=True) == pytest.approx(12e-3)  # at least 3x / goal
    with_cross = dataclasses.replace(cal, tsp_crossover=calibrate._crossover_of(cal, 1, False))
    assert with_cross.tsp_crossover == 13  # 1e-3 * 2**(n - 10) <= 1e-2 up to n = 13
