"""``grammps path``, run in-process."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from data_dir import DATA_DIR
from grammps.cli import main

MOVINGAI = DATA_DIR / "movingai"
DEN = str(MOVINGAI / "den520d.map")


def test_one_query_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["path", "--map", DEN, "--from", "10,139", "--to", "10,141"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "cost 2.000000"
    assert out[1] == "path 3 cells: (10.5,139.5) (10.5,140.5) (10.5,141.5)"


def test_one_query_json_on_numpy_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a = np.zeros((3, 4), dtype=bool)
    a[1, 1:3] = True
    np.save(tmp_path / "m.npy", a)
    args = ["path", "--map", str(tmp_path / "m.npy"), "--resolution", "0.5", "--origin", "1,1"]
    assert main([*args, "--from", "1.2,1.7", "--to", "2.9,1.7", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["start"] == [1.2, 1.7] and got["goal"] == [2.9, 1.7]
    assert got["cells"][0] == [1, 0] and got["cells"][-1] == [1, 3]
    assert got["cost"] == pytest.approx(0.5 * 5)  # round the wall: no corner cutting
    assert got["path"][0] == [1.25, 1.75]


def test_no_path_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a = np.ones((1, 3))
    a[0, 1] = np.inf
    np.save(tmp_path / "m.npy", a)
    assert main(["path", "--map", str(tmp_path / "m.npy"), "--from", "0,0", "--to", "2,0"]) == 1
    assert "no path" in capsys.readouterr().out
    args = ["path", "--map", str(tmp_path / "m.npy"), "--from", "0,0", "--to", "2,0", "--json"]
    assert main(args) == 1
    assert json.loads(capsys.readouterr().out)["cost"] is None


def test_scenario_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    scen = str(MOVINGAI / "den520d.map.scen")
    assert main(["path", "--map", DEN, "--scen", scen, "--limit", "12"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 14 and out[0].split()[:3] == ["#", "bucket", "start"]
    assert out[-1].startswith("12 problems, 12 optimal to the file's precision, 0 mismatches")
    assert main(["path", "--map", DEN, "--scen", scen, "--limit", "3", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(rows) == 3
    for r in rows:
        assert {"start", "goal", "cost", "expected"} <= r.keys()
        assert abs(r["cost"] - r["expected"]) <= r["tolerance"] and r["match"]
    assert rows[1]["start"] == [100, 163] and rows[1]["goal"] == [98, 165]


def test_scenario_mismatch_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "s.scen").write_text("version 1\n0\tden520d.map\t256\t257\t10\t139\t10\t141\t3\n")
    assert main(["path", "--map", DEN, "--scen", str(tmp_path / "s.scen")]) == 1
    assert "MISMATCH" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--from", "1,1"], "give --from X,Y and --to X,Y"),
        (["--from", "1,1", "--to", "2,2", "--scen", "x.scen"], "either --scen or --from/--to"),
        (["--from=-1,1", "--to", "2,2"], "--from -1,1 is off the map"),
        (
            ["--from", "1,1", "--to", "2,2", "--resolution", "0"],
            "--resolution must be a positive number",
        ),
        (["--scen", "/nonexistent.scen"], "cannot read"),
    ],
)
def test_bad_input_exits_2(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["path", "--map", DEN, *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_bad_files_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "m.txt").write_text("x")
    (tmp_path / "m.npy").write_text("not numpy")
    np.save(tmp_path / "neg.npy", np.zeros((2, 2)))
    (tmp_path / "s.scen").write_text("version 1\n0\tm\t256\t257\t999\t139\t10\t141\t3\n")
    cases = [
        (["--map", str(tmp_path / "m.txt"), "--from", "0,0", "--to", "1,1"], "unknown map format"),
        (["--map", str(tmp_path / "m.npy"), "--from", "0,0", "--to", "1,1"], "cannot read"),
        (["--map", str(tmp_path / "neg.npy"), "--from", "0,0", "--to", "1,1"], "not a cost map"),
        (["--map", DEN, "--scen", str(tmp_path / "s.scen")], "problem 1: start 999,139 is off"),
        (["--map", DEN, "--scen", str(tmp_path / "s.scen"), "--limit", "-1"], "--limit"),
    ]
    for args, message in cases:
        assert main(["path", *args]) == 2
        assert message in capsys.readouterr().err


def test_malformed_point_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["path", "--map", DEN, "--from", "1;2", "--to", "2,2"])
    assert exc.value.code == 2
    assert "expected X,Y" in capsys.readouterr().err
