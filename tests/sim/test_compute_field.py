"""The per-robot ``compute`` capacity of a simulation scenario: a finite number in (0, 1e6]."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from grammps.errors import InputError
from grammps.sim.scenario import SimScenario

BASE: dict[str, object] = {
    "name": "t",
    "world": {"size": [20, 10]},
    "robots": [{"name": "R1", "position": [2, 2]}, {"name": "R2", "position": [8, 2]}],
    "goals": [{"name": "G1", "position": [15, 5]}],
    "mission": "(R1 | R2)(G1)",
}


def _load(tmp_path: Path, compute: object) -> SimScenario:
    data = dict(BASE)
    data["robots"] = [
        {"name": "R1", "position": [2, 2]},
        {"name": "R2", "position": [8, 2], "compute": compute},
    ]
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return SimScenario.load(p)


def test_compute_defaults_to_one(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(BASE), encoding="utf-8")
    sc = SimScenario.load(p)
    assert [r.compute for r in sc.robots] == [1.0, 1.0]


@pytest.mark.parametrize("value", [0.25, 1, 3, 1e6])
def test_good_compute_values_are_kept(tmp_path: Path, value: float) -> None:
    assert _load(tmp_path, value).robots[1].compute == float(value)


@pytest.mark.parametrize(
    "value, reason",
    [
        (0, "must be in (0, 1e6]"),
        (-2, "must be in (0, 1e6]"),
        (1e6 + 1, "must be in (0, 1e6]"),
        (1e300, "must be in (0, 1e6]"),
        (float("nan"), "finite"),
        (float("inf"), "finite"),
        (True, "not true"),
        (False, "not false"),
        ("lots", "robots.1.compute"),
        ([1], "robots.1.compute"),
        (None, "robots.1.compute"),
    ],
)
def test_bad_compute_values_name_the_field(tmp_path: Path, value: object, reason: str) -> None:
    with pytest.raises(InputError) as exc:
        _load(tmp_path, value)
    text = str(exc.value)
    assert "robots.1.compute" in text and reason in text and "s.yaml" in text


def test_a_misspelt_compute_is_refused(tmp_path: Path) -> None:
    data = dict(BASE)
    data["robots"] = [{"name": "R1", "position": [2, 2], "comptue": 2}]
    data["mission"] = "R1(G1)"
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(
        InputError, match=r"robots\.0\.comptue: unknown field; did you mean 'compute'"
    ):
        SimScenario.load(p)
