"""Simulation scenario files: validation with clear errors, shipped scenarios."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from grammps.errors import InputError
from grammps.sim.scenario import SimScenario, resolve_scenario, shipped_scenarios

BASE = {
    "name": "t",
    "world": {"size": [20, 10]},
    "robots": [{"name": "R1", "position": [2, 2]}],
    "goals": [{"name": "G1", "position": [15, 5]}],
    "mission": "R1(G1)",
}


def _write(tmp_path: Path, data: dict[str, object]) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _with(**changes: object) -> dict[str, object]:
    d = dict(BASE)
    d.update(changes)
    return d


def test_defaults(tmp_path: Path) -> None:
    sc = SimScenario.load(_write(tmp_path, BASE))
    r = sc.robots[0]
    assert r.kind == "car" and r.body == (2.0, 4.0)
    assert r.sensor_range == 8.0 and r.sensor_fov == 120.0  # the paper's cars
    omni = SimScenario.load(
        _write(tmp_path, _with(robots=[{"name": "R1", "position": [2, 2], "kind": "omni"}]))
    )
    assert omni.robots[0].sensor_fov == 360.0
    assert sc.prior_spec.known == "none"
    assert sc.base_dir == str(tmp_path.resolve())


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"robots": [{"name": "R1", "position": [2, 2], "kind": "tank"}]}, "robots.0.kind"),
        ({"robots": [{"name": "R1", "position": [30, 2]}]}, "outside the world"),
        ({"world": {"obstacles": []}}, "size"),
        (
            {"world": {"size": [20, 10], "obstacles": [{"type": "circle", "center": [1, 1]}]}},
            "radius",
        ),
        ({"world": {"size": [20, 10], "obstacles": [{"type": "blob"}]}}, "world.obstacles.0"),
        ({"events": [{"type": "fail", "robot": "R9", "at": 3}]}, "unknown robot"),
        ({"events": [{"type": "fail", "robot": "R1", "at": 3, "on_goal": "G1"}]}, "exactly one"),
        ({"events": [{"type": "fail", "robot": "R1", "on_goal": "G7"}]}, "unknown goal"),
        ({"sim": {"map_resolution": 0.3}}, "whole multiple"),
        ({"sim": {"dt": 1.0, "path_period": 0.5}}, "rates must be ordered"),
        ({"mission": None}, "needs a 'mission'"),
        (
            {
                "prior": {
                    "known": "none",
                    "obstacles": [{"type": "circle", "center": [1, 1], "radius": 1}],
                }
            },
            "known: shapes",
        ),
    ],
)
def test_bad_scenarios_name_the_field(
    tmp_path: Path, changes: dict[str, object], message: str
) -> None:
    with pytest.raises(InputError) as exc:
        SimScenario.load(_write(tmp_path, _with(**changes)))
    assert message in str(exc.value)
    assert "s.yaml" in str(exc.value)


def test_shipped_scenarios_load_and_resolve() -> None:
    shipped = shipped_scenarios()
    assert {"one-car", "two-cars", "five-omni", "takeover", "walled-goal"} <= set(shipped)
    for name, path in shipped.items():
        sc = SimScenario.load(path)
        assert sc.name == name and sc.description
        assert resolve_scenario(name) == path
    with pytest.raises(InputError, match="shipped"):
        resolve_scenario("no-such-scenario")
    with pytest.raises(InputError, match="no scenario file"):
        resolve_scenario("missing.yaml")


def test_a_folder_named_like_a_scenario_does_not_hide_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "takeover").mkdir()
    assert resolve_scenario("takeover") == shipped_scenarios()["takeover"]


def test_with_seed_and_sim() -> None:
    sc = SimScenario.load(shipped_scenarios()["one-car"])
    assert sc.with_seed(7).seed == 7
    assert sc.with_sim(dt=0.25).sim.dt == 0.25


@pytest.mark.parametrize("short", ["none", "world"])
def test_prior_short_forms_are_prior_specs(tmp_path: Path, short: str) -> None:
    sc = SimScenario.load(_write(tmp_path, _with(prior=short)))
    assert sc.prior_spec.known == short and sc.prior_spec == sc.prior
    # a copy made without validation still reads as a PriorSpec
    assert sc.model_copy(update={"prior": short}).prior_spec.known == short


def test_unknown_fields_are_refused_not_ignored(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"robots\.0\.sensr: unknown field; did you mean 'sensor'"):
        SimScenario.load(
            _write(tmp_path, _with(robots=[{"name": "R1", "position": [2, 2], "sensr": {}}]))
        )


def test_problems_across_fields_are_all_listed(tmp_path: Path) -> None:
    with pytest.raises(InputError) as exc:
        SimScenario.load(
            _write(
                tmp_path,
                _with(
                    robots=[{"name": "R1", "position": [30, 2]}],
                    events=[{"type": "fail", "robot": "R9", "at": 3}],
                ),
            )
        )
    msg = str(exc.value)
    assert "(2 problems)" in msg
    assert "events.0.robot: unknown robot 'R9'" in msg and "robots.0.position: " in msg
