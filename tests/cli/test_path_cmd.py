"""``grammps path``, run in-process."""

from __future__ import annotations

import json
import os
import struct
import zlib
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


# ------------------------------------------------------------------------ hostile files


def _run_bad(args: list[str], capsys: pytest.CaptureFixture[str], *needles: str) -> str:
    """``grammps path ARGS`` exits 2 with a message holding every needle, no traceback."""
    status = main(["path", *args])
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err and err.startswith("grammps path: ")
    for needle in needles:
        assert needle in err, (needle, err)
    return err


HEADER = "type octile\nheight {h}\nwidth {w}\nmap\n"


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        (HEADER.format(h=2, w=10**12) + "..\n..\n", ["line 3", "'width'"]),
        (HEADER.format(h=10**12, w=2) + "..\n..\n", ["line 2", "'height'"]),
        (HEADER.format(h=5000, w=5000) + "..\n..\n", ["25000000 cells", "more than"]),
        (HEADER.format(h=3, w=2) + "..\n..\n", ["expected 3 map lines", "found 2"]),
        (HEADER.format(h=2, w=3) + "...\n..\n", ["line 6", "expected 3 characters"]),
        (HEADER.format(h=1, w=2) + "..\n..\n", ["line 6", "more map lines"]),
        (HEADER.format(h=1, w=2) + ".?\n", ["line 5, column 2", "unknown terrain '?'"]),
        (HEADER.format(h=0, w=2) + "\n", ["line 2", "at least 1"]),
        (HEADER.format(h=-2, w=2) + "..\n..\n", ["line 2", "'height'"]),
        (HEADER.format(h="2.5", w=2) + "..\n..\n", ["line 2", "'height'"]),
        (HEADER.format(h="9" * 5000, w=2) + "..\n", ["line 2"]),
        ("type hex\nheight 1\nwidth 1\nmap\n.\n", ["line 1", "only 'octile'"]),
        ("type octile\nheight 1\nheight 1\nwidth 1\nmap\n.\n", ["line 3", "twice"]),
        ("type octile\nwidth 1\nmap\n.\n", ["no 'height'"]),
        ("type octile\nheight 2\nwid", ["line 3"]),
        ("", ["no 'map' line"]),
        ("..\n..\n", ["line 1"]),
        ("type octile\nheight 1\nwidth 2\nmap\n.é\n", ["line 5", "not ASCII"]),
    ],
    ids=lambda v: v[:30] if isinstance(v, str) else None,
)
def test_malformed_map_files(
    text: str, needles: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "bad.map"
    f.write_text(text, encoding="utf-8")
    _run_bad(["--map", str(f), "--from", "0,0", "--to", "0,0"], capsys, str(f), *needles)


def test_binary_and_special_map_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    garbage = tmp_path / "garbage.map"
    garbage.write_bytes(bytes(range(256)) * 8)
    folder = tmp_path / "folder.map"
    folder.mkdir()
    fifo = tmp_path / "fifo.map"
    os.mkfifo(fifo)  # would block a reader forever
    for f, needle in [(garbage, "not ASCII"), (folder, "a folder"), (fifo, "not a regular")]:
        _run_bad(["--map", str(f), "--from", "0,0", "--to", "0,0"], capsys, str(f), needle)


def test_map_lines_ending_in_crlf_and_trailing_blank_lines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "ok.map"
    f.write_bytes(b"type octile\r\nheight 2\r\nwidth 2\r\nmap\r\n..\r\n.@\r\n\r\n\n")
    assert main(["path", "--map", str(f), "--from", "0,0", "--to", "1,0"]) == 0
    assert capsys.readouterr().out.startswith("cost 1.000000")


SMALL_MAP = HEADER.format(h=2, w=2) + "..\n..\n"


@pytest.mark.parametrize(
    ("line", "needles"),
    [
        ("0\tm.map\t2\t2\t0\t0\t1\t1\tnan", ["line 2", "finite number >= 0", "'nan'"]),
        ("0\tm.map\t2\t2\t0\t0\t1\t1\tinf", ["line 2", "'inf'"]),
        ("0\tm.map\t2\t2\t0\t0\t1\t1\t-inf", ["line 2", "'-inf'"]),
        ("0\tm.map\t2\t2\t0\t0\t1\t1\t-1", ["line 2", "'-1'"]),
        ("0\tm.map\t2\t2\t0\t0\t1\t1\t1e400", ["line 2", "'1e400'"]),
        ("0\tm.map\t2\t2\t0\t0\t1\t1\t0x10", ["line 2", "'0x10'"]),
        ("0\tm.map\t2\t2\t0\t" + "9" * 40 + "\t1\t1\t1", ["line 2", "start y"]),
        ("0\tm.map\t2\t2\t0\t0\t1\t1", ["line 2", "9 fields"]),
        ("0\tm.map\t2\t2\t0.5\t0\t1\t1\t1", ["line 2", "start x"]),
        ("-1\tm.map\t2\t2\t0\t0\t1\t1\t1", ["line 2", "bucket"]),
        ("0\tm.map\t0\t2\t0\t0\t1\t1\t1", ["line 2", "map width"]),
        ("0\tm.map\t3\t2\t0\t0\t1\t1\t1", ["line 2", "3 x 2 map", "is 2 x 2"]),
        ("0\tm.map\t2\t2\t-1\t0\t1\t1\t1", ["line 2", "start -1,0 is off"]),
    ],
)
def test_malformed_scenario_files(
    line: str, needles: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    m, s = tmp_path / "m.map", tmp_path / "s.scen"
    m.write_text(SMALL_MAP)
    s.write_text(f"version 1\n{line}\n")
    _run_bad(["--map", str(m), "--scen", str(s)], capsys, str(s), *needles)


@pytest.mark.parametrize(
    "value", ["1e-320", "5e-324", "1e-300", "0", "-0", "-1", "nan", "inf", "-inf", "1e308", "1e10"]
)
@pytest.mark.parametrize("kind", ["map", "npy"])
def test_bad_resolutions(
    value: str, kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / f"m.{kind}"
    if kind == "map":
        f.write_text(SMALL_MAP)
    else:
        np.save(f, np.ones((2, 2)))
    args = ["--map", str(f), f"--resolution={value}", "--from", "0,0", "--to", "0,0"]
    _run_bad(args, capsys, "--resolution")


def test_bad_origins(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    np.save(tmp_path / "m.npy", np.ones((2, 2)))
    base = ["path", "--map", str(tmp_path / "m.npy"), "--from", "0,0", "--to", "0,0"]
    for origin in ("nan,0", "0,inf", "-inf,-inf"):
        with pytest.raises(SystemExit) as exc:
            main([*base, f"--origin={origin}"])
        assert exc.value.code == 2
        assert "--origin" in capsys.readouterr().err
    _run_bad([*base[1:], "--origin=1e308,0"], capsys, "--origin")
    # a tiny cell far from zero: cells could not be told apart
    args = [*base[1:], "--origin=1e14,0", "--resolution=1e-6"]
    _run_bad(args, capsys, "too small to tell apart")


def _png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header declares ``width x height`` pixels and whose data is a few zeros."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    idat = zlib.compress(b"\0" * (width + 1) * 4, 9)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


@pytest.mark.parametrize(
    ("width", "height"), [(60_000, 60_000), (10_000, 10_000), (5_000, 5_000), (1, 20_000_000)]
)
def test_png_decompression_bombs(
    width: int, height: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "bomb.png"
    f.write_bytes(_png_header_only(width, height))
    _run_bad(["--map", str(f), "--from", "0,0", "--to", "0,0"], capsys, str(f))


def test_broken_png_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    good = tmp_path / "good.png"
    Image.new("L", (40, 30), 255).save(good)
    data = good.read_bytes()
    cases = {
        "truncated.png": data[: len(data) // 2],
        "header.png": data[:30],
        "garbage.png": b"\x89PNG\r\n\x1a\n" + b"garbage" * 20,
        "text.png": b"not an image at all",
        "empty.png": b"",
        "bad-crc.png": data[:29] + bytes([data[29] ^ 0xFF]) + data[30:],
        "flipped.png": data[:40] + bytes(b ^ 0x5A for b in data[40:80]) + data[80:],
    }
    for name, content in cases.items():
        f = tmp_path / name
        f.write_bytes(content)
        status = main(["path", "--map", str(f), "--from", "0,0", "--to", "0,0"])
        err = capsys.readouterr().err
        assert status in (0, 2) and "Traceback" not in err, (name, err)
        if status == 2:
            assert str(f) in err
    assert main(["path", "--map", str(good), "--from", "0,0", "--to", "39,29"]) == 0


def test_hostile_numpy_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    huge = tmp_path / "huge.npy"
    with huge.open("wb") as fh:  # a header declaring 10^12 cells, and 64 bytes of data
        np.lib.format.write_array_header_1_0(
            fh, {"descr": "<f8", "fortran_order": False, "shape": (10**6, 10**6)}
        )
        fh.write(b"\0" * 64)
    np.save(tmp_path / "complex.npy", np.ones((2, 2), dtype=complex))
    np.save(tmp_path / "strings.npy", np.array([["a", "b"]]))
    np.save(tmp_path / "objects.npy", np.array([[1, None]], dtype=object), allow_pickle=True)
    np.save(tmp_path / "cube.npy", np.ones((2, 2, 2)))
    np.save(tmp_path / "big-costs.npy", np.array([[1e300, 1.0]]))
    np.save(tmp_path / "too-many.npy", np.ones((1, 4096 * 4096 + 1), dtype=bool))
    np.savez(tmp_path / "archive.npz", a=np.ones((2, 2)))
    (tmp_path / "archive.npz").rename(tmp_path / "archive.npy")
    np.save(tmp_path / "ok.npy", np.ones((2, 2)))
    (tmp_path / "truncated.npy").write_bytes((tmp_path / "ok.npy").read_bytes()[:-8])
    for name, needle in [
        ("huge.npy", "cannot read"),
        ("complex.npy", "real numbers"),
        ("strings.npy", "real numbers"),
        ("objects.npy", "cannot read"),
        ("cube.npy", "2-D"),
        ("big-costs.npy", "at most"),
        ("too-many.npy", "more than"),
        ("archive.npy", "not a single numpy array"),
        ("truncated.npy", "cannot read"),
    ]:
        f = tmp_path / name
        _run_bad(["--map", str(f), "--from", "0,0", "--to", "0,0"], capsys, str(f), needle)


@pytest.mark.parametrize("point", ["1e308,0", "0,1e308", "-1e308,-1e308", "1e300,1e300"])
def test_far_points_are_off_the_map(
    point: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    np.save(tmp_path / "m.npy", np.ones((4, 4)))
    args = ["--map", str(tmp_path / "m.npy"), "--resolution", "0.5", "--from", "0,0"]
    _run_bad([*args, f"--to={point}"], capsys, "is off the map")


def test_nul_in_file_names(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Only possible in-process (argv cannot hold NUL), still no traceback."""
    for suffix in (".map", ".npy", ".png"):
        _run_bad(["--map", f"a\0b{suffix}", "--from", "0,0", "--to", "0,0"], capsys, "cannot read")
    _run_bad(["--map", DEN, "--scen", "a\0b.scen"], capsys, "cannot read")
