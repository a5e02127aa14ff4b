"""Calibration of the exact/heuristic crossover: an explicit input; measurement, models, cache."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from grammps.cli import main
from grammps.errors import InputError
from grammps.mission.parser import parse_mission
from grammps.planner import EuclideanCosts, MissionPlanner, PlannerParams, calibrate, mtsp
from grammps.planner.calibrate import (
    CALIBRATION_ENV,
    CALIBRATION_FILE,
    DEFAULT_CALIBRATION,
    Calibration,
    CalibrationCacheWarning,
    CalibrationError,
    cache_dir,
    get_calibration,
    load_calibration,
    machine_calibration,
    read_calibration,
    store_calibration,
)
from grammps.planner.mtsp import MAX_EXACT_MTSP, solve_mtsp
from grammps.planner.tsp import MAX_EXACT_TSP, solve_tsp


@pytest.fixture
def tmp_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    monkeypatch.setenv("GRAMMPS_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv(CALIBRATION_ENV, raising=False)
    machine_calibration.cache_clear()
    yield tmp_path / "cache"
    machine_calibration.cache_clear()


@pytest.fixture(scope="module")
def measured(tmp_path_factory: pytest.TempPathFactory) -> tuple[Calibration, float]:
    mtsp.warmup()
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
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/dir")  # not absolute: ignored (XDG rule)
    assert cache_dir() == tmp_path / "home" / ".cache" / "grammps"
    monkeypatch.setenv("GRAMMPS_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_dir() == tmp_path / "mine"


def test_no_home_is_an_os_error(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("GRAMMPS_CACHE_DIR", "XDG_CACHE_HOME", "HOME"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(Path, "home", _no_home)
    with pytest.raises(OSError, match="GRAMMPS_CACHE_DIR"):
        cache_dir()


def _no_home() -> Path:
    raise RuntimeError("Could not determine home directory.")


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
    # up to 4 goals exact search is always taken (reproducible whatever the time left)
    assert cal.use_exact_tsp(4, time_limit=1e-9) and cal.use_exact_mtsp(4, 12, time_limit=1e-9)
    assert not cal.use_exact_tsp(5, time_limit=1e-9)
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
    assert machine_calibration() == loaded  # no new measurement
    assert get_calibration("machine") == loaded
    assert time.perf_counter() - tic < 0.5
    # ... but only on request: by default the built-in table decides
    assert get_calibration() is DEFAULT_CALIBRATION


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


# -- the calibration is an explicit input ----------------------------------------------------


def test_default_is_the_documented_built_in_table(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(CALIBRATION_ENV, raising=False)
    cal = get_calibration()
    assert cal is DEFAULT_CALIBRATION and get_calibration("default") is cal
    assert cal.tsp_crossover == 13  # docs/solvers.md
    assert [cal.crossover(m) for m in range(2, 13)] == [12, 11, 10, 10, 10, 9, 9, 9, 9, 9, 9]
    assert [cal.crossover(m, weighted=True) for m in (2, 3, 4, 7)] == [11, 9, 8, 7]
    assert Calibration.from_json(json.loads(json.dumps(cal.to_json()))) == cal


def _permissive(cal: Calibration = DEFAULT_CALIBRATION) -> Calibration:
    """A calibration that solves everything up to the solvers' caps exactly."""
    table = tuple((m, MAX_EXACT_MTSP) for m in range(2, 9))
    return dataclasses.replace(
        cal,
        tsp_crossover=MAX_EXACT_TSP,
        mtsp_crossover=table,
        mtsp_weighted_crossover=table,
        fingerprint=tuple(sorted(calibrate._fingerprint().items())),
    )


def _team_plan(params: PlannerParams | None = None) -> tuple[dict[str, list[str]], bool]:
    """The issue's case: 14 goals, 2 robots."""
    rng = np.random.default_rng(3)
    goals = {f"G{i}": tuple(rng.random(2) * 50) for i in range(14)}
    costs = EuclideanCosts({"R1": (0.0, 0.0), "R2": (50.0, 50.0)}, goals)
    mission = parse_mission(f"(R1 | R2)({' & '.join(goals)})")
    plan = MissionPlanner(mission, ["R1", "R2"], costs, params=params).plan()
    return plan.routes, plan.optimal


def test_the_plan_does_not_depend_on_the_cache_file(tmp_cache: Path) -> None:
    reference = _team_plan(PlannerParams(calibration="default"))
    assert reference[1] is False  # 14 > 12 goals for 2 robots: the heuristic
    # this machine's cache claims exact search pays up to 18 goals; nobody asked for it
    store_calibration(_permissive())
    assert load_calibration() is not None
    assert _team_plan() == reference
    assert _team_plan(PlannerParams(calibration="machine"))[1] is True  # on request it counts


def test_parameter_wins_over_environment_wins_over_default(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    f = store_calibration(_permissive(), tmp_path / "mine.json")
    monkeypatch.delenv(CALIBRATION_ENV, raising=False)
    assert _team_plan()[1] is False
    monkeypatch.setenv(CALIBRATION_ENV, str(f))
    assert get_calibration().tsp_crossover == MAX_EXACT_TSP
    assert _team_plan()[1] is True
    assert _team_plan(PlannerParams(calibration="default"))[1] is False
    assert _team_plan(PlannerParams(calibration=DEFAULT_CALIBRATION))[1] is False
    monkeypatch.setenv(CALIBRATION_ENV, "default")
    assert _team_plan(PlannerParams(calibration=f))[1] is True
    # the solvers follow the same rule
    rng = np.random.default_rng(0)
    S, D = rng.random((2, 14)), rng.random((14, 14))
    assert solve_mtsp(S, D, max_iterations=50).method == "ils"
    assert solve_mtsp(S, D, calibration=str(f)).method == "exact"
    assert solve_tsp(S[0], D, calibration=f, max_iterations=50).method == "exact"
    monkeypatch.setenv(CALIBRATION_ENV, str(f))
    assert solve_mtsp(S, D).method == "exact"
    assert solve_mtsp(S, D, calibration="default", max_iterations=50).method == "ils"


def test_a_calibration_file_from_another_machine_is_used_as_it_is(tmp_path: Path) -> None:
    d = _permissive().to_json()
    d["fingerprint"] = {"machine": "elsewhere"}
    f = tmp_path / "theirs.json"
    f.write_text(json.dumps(d))
    assert read_calibration(f).tsp_crossover == MAX_EXACT_TSP
    # measurements alone are enough: the crossovers are computed from them
    for k in ("tsp_crossover", "mtsp_crossover", "mtsp_weighted_crossover", "fingerprint"):
        del d[k]
    f.write_text(json.dumps(d))
    cal = read_calibration(f)
    assert 4 <= cal.tsp_crossover <= MAX_EXACT_TSP and len(cal.mtsp_crossover) == 7


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (None, "neither 'default', 'machine' nor a readable calibration file"),
        ("{not json", "is not a planner calibration"),
        ('{"exact": []}', "missing field 'heuristic'"),
        ("[1, 2]", "is not a planner calibration"),
        ('{"exact": [["tsp", 1, 6, -1]], "heuristic": [], "heur_a": 1, "heur_b": 1, '
         '"heur_m": 0}', "finite and > 0"),
    ],
)  # fmt: skip
def test_a_bad_calibration_is_bad_input_naming_its_source(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, content: str | None, needle: str
) -> None:
    f = tmp_path / "cal.json"
    if content is not None:
        f.write_text(content)
    for spec, origin in ((str(f), str(f)), (None, CALIBRATION_ENV)):
        monkeypatch.setenv(CALIBRATION_ENV, str(f))
        with pytest.raises(CalibrationError) as e:
            get_calibration(spec)
        assert isinstance(e.value, InputError) and isinstance(e.value, ValueError)
        assert needle in str(e.value) and origin in str(e.value)
    with pytest.raises(CalibrationError):
        MissionPlanner(
            parse_mission("R1(G1 & G2 & G3)"),
            ["R1"],
            EuclideanCosts({"R1": (0, 0)}, {"G1": (1, 0), "G2": (2, 0), "G3": (3, 0)}),
            params=PlannerParams(calibration=f),
        ).plan()


def test_calibration_parameter_is_checked_up_front() -> None:
    for bad in (3, "", "  ", 1.5):
        with pytest.raises(ValueError, match="calibration must be"):
            PlannerParams(calibration=bad)  # type: ignore[arg-type]
    PlannerParams(calibration="machine")
    PlannerParams(calibration=Path("any/file.json"))  # read when planning


def _cache_broken_by_a_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "afile").write_text("x")
    monkeypatch.setenv("GRAMMPS_CACHE_DIR", str(tmp_path / "afile" / "grammps"))


def _xdg_is_a_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "xdg").write_text("x")
    monkeypatch.delenv("GRAMMPS_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))


def _no_home_at_all(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("GRAMMPS_CACHE_DIR", "XDG_CACHE_HOME", "HOME"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(Path, "home", _no_home)


def _read_only_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    if os.access(d, os.W_OK):  # root ignores the mode: make the path itself impossible
        d = tmp_path / ("x" * 300)
    monkeypatch.setenv("GRAMMPS_CACHE_DIR", str(d / "grammps"))


@pytest.mark.parametrize("breakage", [_cache_broken_by_a_file, _xdg_is_a_file, _no_home_at_all,
                                      _read_only_dir])  # fmt: skip
def test_a_cache_that_cannot_be_written_is_reported(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    measured: tuple[Calibration, float],
    breakage: object,
) -> None:
    breakage(tmp_path, monkeypatch)  # type: ignore[operator]
    cal, _ = measured
    with pytest.warns(CalibrationCacheWarning, match="cannot be stored") as w:
        got = calibrate._fit(_as_meas(cal), save=True)
    assert got.tsp_crossover == cal.tsp_crossover  # still measured and used
    assert "GRAMMPS_CACHE_DIR" in str(w[0].message)
    assert load_calibration() is None  # unreadable too: no traceback
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mtsp.warmup()  # its lock file goes where it can, silently


def test_machine_preset_measures_once_and_reports_a_broken_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _cache_broken_by_a_file(tmp_path, monkeypatch)
    machine_calibration.cache_clear()
    try:
        with pytest.warns(CalibrationCacheWarning):
            first = get_calibration("machine")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert get_calibration("machine") is first  # not measured (or warned) again
    finally:
        machine_calibration.cache_clear()


def test_cli_plan_takes_a_calibration(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = store_calibration(_permissive(), tmp_path / "c.json")
    assert main(["plan", "--calibration", str(f), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["optimal"] is True
    assert main(["plan", "--calibration", "default", "--json"]) == 0
    capsys.readouterr()
    assert main(["plan", "--calibration", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err
    assert "missing.json" in err and "Traceback" not in err


def test_tests_never_touch_the_user_cache(user_cache: Any) -> None:
    """conftest points the cache elsewhere; whatever writes a cache writes there."""
    real = user_cache.path
    assert os.environ[CALIBRATION_ENV] == "default"
    assert real is None or cache_dir().resolve() != real.resolve()
    machine_calibration.cache_clear()
    try:
        store_calibration(_permissive())  # the cache's own location
        assert get_calibration("machine").tsp_crossover == MAX_EXACT_TSP
    finally:
        machine_calibration.cache_clear()
    mtsp.warmup()
    assert (cache_dir() / CALIBRATION_FILE).exists()
    assert user_cache.now() == user_cache.at_start
    assert math.isfinite(_team_plan()[1] or 0.0)
