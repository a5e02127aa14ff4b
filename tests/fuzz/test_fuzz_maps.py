"""Fuzz: random map files (``.map``, ``.scen``, ``.png``, ``.npy``) through ``grammps path``.

Small valid files are generated and then mutated (headers, rows, bytes); queries go anywhere,
on and off the map.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzz.harness import FUZZ, check_cli, count

_TERRAIN = ".@.@..GSTWO"
_JUNK = "x?é\t \x00#-1"


@st.composite
def movingai_maps(draw: st.DrawFn) -> tuple[str, int, int]:
    """The text of a ``.map`` file, maybe broken; with the size its rows really have."""
    h, w = draw(st.integers(1, 10)), draw(st.integers(1, 10))
    rng = draw(st.randoms(use_true_random=False))
    rows = ["".join(rng.choice(_TERRAIN) for _ in range(w)) for _ in range(h)]
    header = {"type": "octile", "height": str(h), "width": str(w)}
    broken = draw(st.sampled_from(["none", "none", "none", "header", "rows", "bytes", "newlines"]))
    if broken == "header":
        key = rng.choice(["type", "height", "width"])
        value = rng.choice(
            ["0", "-3", "1e12", "10" * 10, "nan", "", "2.5", str(h + 1), str(w - 1), "abc"]
        )
        if value:
            header[key] = value
        else:
            del header[key]
    head = "".join(f"{k} {v}\n" for k, v in header.items()) + "map\n"
    if broken == "rows" and rows:
        i = rng.randrange(len(rows))
        rows[i] = rng.choice([rows[i] + ".", rows[i][:-1], rows[i] + rng.choice(_JUNK), ""])
        if rng.randrange(3) == 0:
            rows.append(rows[0])
    text = head + "\n".join(rows) + "\n"
    if broken == "bytes":
        chars = list(text)
        for _ in range(rng.randrange(1, 5)):
            chars[rng.randrange(len(chars))] = rng.choice(_JUNK + "\n")
        text = "".join(chars)
    if broken == "newlines":
        text = text.replace("\n", rng.choice(["\r\n", "\r", "\n\n"]))
    return text, h, w


_SCEN_VALUES = ["0", "1", "2", "-1", "9" * 25, "1.5", "nan", "inf", "-inf", "1e400", "x", ""]


@st.composite
def scen_lines(draw: st.DrawFn, h: int, w: int) -> str:
    rng = draw(st.randoms(use_true_random=False))
    lines = ["version 1"]
    for _ in range(draw(st.integers(0, 4))):
        fields = [
            "0",
            "m.map",
            str(w),
            str(h),
            str(rng.randrange(w)),
            str(rng.randrange(h)),
            str(rng.randrange(w)),
            str(rng.randrange(h)),
            f"{rng.uniform(0, 20):.8f}",
        ]
        if rng.randrange(3) == 0:
            fields[rng.randrange(9)] = rng.choice(_SCEN_VALUES)
        if rng.randrange(8) == 0:
            del fields[rng.randrange(9)]
        lines.append(rng.choice(["\t", " "]).join(fields))
    return "\n".join(lines) + "\n"


_coordinate = st.one_of(
    st.floats(0, 10), st.floats(0, 10), st.floats(-3, 14), st.sampled_from([1e15, -1e300, 1e308])
)
points = st.tuples(_coordinate, _coordinate).map(lambda p: f"{p[0]!r},{p[1]!r}")


def _place(fractions: list[float], cols: int, rows: int, res: float = 1.0) -> list[str]:
    """Two points from fractions of the map's width and height (a little off it, too)."""
    fx1, fy1, fx2, fy2 = fractions
    return [
        f"--from={fx1 * cols * res!r},{fy1 * rows * res!r}",
        f"--to={fx2 * cols * res!r},{fy2 * rows * res!r}",
    ]


fractions = st.lists(
    st.one_of(st.floats(0, 0.999), st.floats(0, 0.999), st.floats(-0.3, 1.3)),
    min_size=4,
    max_size=4,
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz-maps")


@FUZZ
@given(m=movingai_maps(), where=fractions, data=st.data())
def test_movingai_maps(
    m: tuple[str, int, int], where: list[float], data: st.DataObject, folder: Path
) -> None:
    count("path: .map files")
    text, h, w = m
    (folder / "m.map").write_text(text, encoding="utf-8")
    if data.draw(st.booleans()):
        (folder / "m.scen").write_text(data.draw(scen_lines(h, w)), encoding="utf-8")
        extra = ["--scen", str(folder / "m.scen")]
        if data.draw(st.booleans()):
            extra += ["--limit", str(data.draw(st.integers(-2, 5)))]
    else:
        extra = _place(where, w, h)
    json = ["--json"] if data.draw(st.booleans()) else []
    check_cli("path: .map files", ["path", "--map", str(folder / "m.map"), *extra, *json])


@st.composite
def png_bytes(draw: st.DrawFn) -> tuple[bytes, int, int]:
    """A small PNG, maybe damaged; with its width and height in pixels."""
    from PIL import Image

    w, h = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    mode = draw(st.sampled_from(["L", "RGB", "RGBA", "1", "P", "I;16", "LA"]))
    rng = draw(st.randoms(use_true_random=False))
    img = Image.frombytes(
        "L", (w, h), bytes(rng.choice([0, 0, 255, 255, 128]) for _ in range(w * h))
    )
    buf = io.BytesIO()
    img.convert(mode).save(buf, format="PNG")
    data = bytearray(buf.getvalue())
    for _ in range(draw(st.sampled_from([0, 0, 1, 2, 4]))):
        op = rng.randrange(3)
        i = rng.randrange(len(data))
        if op == 0:
            data[i] ^= 1 << rng.randrange(8)
        elif op == 1:
            del data[i:]
        else:
            data[i:i] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 9)))
        if not data:
            break
    return bytes(data), w, h


@FUZZ
@given(png=png_bytes(), where=fractions, res=st.sampled_from(["1", "1", "0.5", "1e-6"]))
def test_png_maps(png: tuple[bytes, int, int], where: list[float], res: str, folder: Path) -> None:
    count("path: .png files")
    data, w, h = png
    (folder / "m.png").write_bytes(data)
    points = _place(where, w, h, float(res))
    check_cli(
        "path: .png files",
        ["path", "--map", str(folder / "m.png"), *points, "--resolution", res],
    )


@st.composite
def npy_bytes(draw: st.DrawFn) -> tuple[bytes, int, int]:
    """A small ``.npy`` file, maybe not a cost map or damaged; with its columns and rows."""
    rng = draw(st.randoms(use_true_random=False))
    if draw(st.integers(0, 9)) < 6:  # a cost map, most of the time
        shape: tuple[int, ...] = (rng.randint(1, 10), rng.randint(1, 10))
        kind = draw(st.sampled_from(["float", "bool", "int"]))
    else:
        shape = draw(st.sampled_from([(3, 4), (2, 2, 2), (0, 3), (), (5,)]))
        kind = draw(st.sampled_from(["float", "odd float", "complex", "str", "int"]))
    n = int(np.prod(shape)) if shape else 1
    if kind == "bool":
        a = np.array([rng.random() < 0.3 for _ in range(n)], dtype=bool)
    elif kind == "int":
        a = np.array([rng.choice([1, 2, 1, 3]) for _ in range(n)], dtype=np.int64)
        if n and rng.randrange(5) == 0:
            a[rng.randrange(n)] = rng.choice([0, -1, 2**62])  # one cost that is not a cost
    elif kind == "float":
        a = np.array([rng.choice([1.0, 1.5, 1.0, math.inf]) for _ in range(n)])
    elif kind == "odd float":
        a = np.ones(n)
        if n:
            a[rng.randrange(n)] = rng.choice([math.nan, -math.inf, 0.5, 1e308, 1e-320, 1e12])
    elif kind == "complex":
        a = np.ones(n, dtype=complex)
    else:
        a = np.array(["a"] * n)
    buf = io.BytesIO()
    np.save(buf, a.reshape(shape))
    data = bytearray(buf.getvalue())
    if draw(st.sampled_from([False, False, True])):
        i = rng.randrange(len(data))
        if rng.randrange(2):
            del data[i:]
        else:
            data[i] = rng.randrange(256)
    cols, rows = (shape[1], shape[0]) if len(shape) == 2 else (1, 1)
    return bytes(data), cols, rows


@FUZZ
@given(npy=npy_bytes(), where=fractions, far=st.one_of(st.none(), points))
def test_npy_maps(
    npy: tuple[bytes, int, int], where: list[float], far: str | None, folder: Path
) -> None:
    count("path: .npy files")
    data, cols, rows = npy
    (folder / "m.npy").write_bytes(data)
    placed = _place(where, cols, rows)
    if far is not None:
        placed[1] = f"--to={far}"
    check_cli("path: .npy files", ["path", "--map", str(folder / "m.npy"), *placed])
