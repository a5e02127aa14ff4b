"""Readers for the benchmark data in ``../shared/data/tsp`` (TSPLIB, mTSPLib, He & Hao).

The data directory is ``<repo>/../shared/data`` unless ``GRAMMPS_DATA_DIR`` says otherwise.
Reference values are the ones documented in ``data/tsp/README``.
"""

from __future__ import annotations

import os
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

__all__ = [
    "HE_HAO_TABLE_A1",
    "MTSPLIB_BEST",
    "TSPLIB_OPEN_BEST",
    "TSPLIB_OPT",
    "Instance",
    "data_dir",
    "euclidean",
    "he_hao",
    "he_hao_best",
    "mtsplib",
    "nint",
    "read_tsplib",
    "tsplib",
]

#: Proven optimal closed-tour lengths (TSPLIB nint distances).
TSPLIB_OPT = {
    "eil51": 426,
    "berlin52": 7542,
    "st70": 675,
    "eil76": 538,
    "pr76": 108159,
    "rat99": 1211,
    "kroA100": 21282,
}
#: Best-known open paths from node 1 with a free end (nint distances; README section 1).
TSPLIB_OPEN_BEST = {
    "eil51": 411,
    "berlin52": 7302,
    "st70": 651,
    "eil76": 523,
    "rat99": 1190,
    "kroA100": 20737,
    "pr76": 101523,
}
#: mTSPLib min-max, real Euclidean, closed tours, depot node 1: best verified values
#: (README section 2, last column; "= opt" / "= LB" rows are optimal).
MTSPLIB_BEST = {
    ("eil51", 2): 222.73,
    ("eil51", 3): 159.57,
    ("eil51", 5): 118.13,
    ("eil51", 7): 112.07,
    ("berlin52", 2): 4194.87,
    ("berlin52", 3): 3153.35,
    ("berlin52", 5): 2440.92,
    ("berlin52", 7): 2440.92,
    ("eil76", 2): 280.85,
    ("eil76", 3): 195.72,
    ("eil76", 5): 142.91,
    ("eil76", 7): 127.58,
    ("rat99", 2): 674.82,
    ("rat99", 3): 541.51,
    ("rat99", 5): 455.70,
    ("rat99", 7): 442.48,
}
#: He & Hao instances without a certificate: values of the MILS paper's Table A.1.
HE_HAO_TABLE_A1 = {
    "mtsp51_3": 159.57,
    "mtsp51_5": 118.13,
    "mtsp51_10": 112.07,
    "mtsp150_30": 5246.49,
    "gtsp150_30": 1554.64,
}


@dataclass(frozen=True)
class Instance:
    """Coordinates of a benchmark instance; node 0 is the depot (where there is one)."""

    name: str
    coords: npt.NDArray[np.float64]
    m: int = 1


def data_dir() -> Path:
    """``$GRAMMPS_DATA_DIR``, else ``<repo>/../shared/data``, else ``/work/shared/data``.

    Exits with a message naming the folder when it does not exist.
    """
    env = os.environ.get("GRAMMPS_DATA_DIR")
    if env:
        found = Path(env)
    else:
        beside = Path(__file__).resolve().parents[1].parent / "shared" / "data"
        found = beside if beside.exists() else Path("/work/shared/data")
    if not found.is_dir():
        raise SystemExit(
            f"benchmark data not found at {found}: set GRAMMPS_DATA_DIR to a folder holding "
            "tsp/ (TSPLIB, mTSPLib, He & Hao) and movingai/ (Moving AI maps and scenarios)"
        )
    return found


def read_tsplib(path: Path) -> npt.NDArray[np.float64]:
    """The ``NODE_COORD_SECTION`` of a TSPLIB EUC_2D file, in file order."""
    coords: list[tuple[float, float]] = []
    in_coords = False
    for line in path.read_text().splitlines():
        s = line.strip()
        if not s:
            continue
        if s.startswith("NODE_COORD_SECTION"):
            in_coords = True
            continue
        if s == "EOF":
            break
        if in_coords:
            parts = s.split()
            coords.append((float(parts[1]), float(parts[2])))
        elif ":" in s:
            key, _, val = s.partition(":")
            if key.strip() == "EDGE_WEIGHT_TYPE" and val.strip() != "EUC_2D":
                raise ValueError(f"{path}: only EUC_2D is supported, not {val.strip()}")
    return np.array(coords, dtype=np.float64)


def euclidean(coords: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Real Euclidean distance matrix."""
    d = coords[:, None, :] - coords[None, :, :]
    out: npt.NDArray[np.float64] = np.sqrt((d**2).sum(-1))
    return out


def nint(coords: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """TSPLIB EUC_2D distances: ``floor(d + 0.5)``."""
    out: npt.NDArray[np.float64] = np.floor(euclidean(coords) + 0.5)
    return out


def tsplib(name: str) -> Instance:
    """A TSPLIB instance from ``data/tsp/tsplib``."""
    return Instance(name, read_tsplib(data_dir() / "tsp" / "tsplib" / f"{name}.tsp"))


def mtsplib(name: str, m: int) -> Instance:
    """An mTSPLib instance (``name`` in eil51, berlin52, eil76, rat99; depot = node 0)."""
    return Instance(
        f"{name}-m{m}", read_tsplib(data_dir() / "tsp" / "mtsplib_necula" / f"{name}.tsp"), m
    )


def he_hao(name: str) -> Instance:
    """A He & Hao min-max instance, e.g. ``"mtsp100_3"`` (node 0 = depot)."""
    z = data_dir() / "tsp" / "minmax_mtsp_he_hao" / "instances.zip"
    with zipfile.ZipFile(z) as zf:
        text = zf.read(f"{name}.txt").decode()
    lines = [ln.split() for ln in text.splitlines() if ln.strip()]
    m = int(lines[0][-1])  # the header's last field (mtsp150_30 leaves out the size)
    coords = np.array([[float(p[1]), float(p[2])] for p in lines[1:]], dtype=np.float64)
    return Instance(name, coords, m)


def he_hao_best(name: str) -> float:
    """Best-known min-max value: the certificate's objective, else Table A.1."""
    if name in HE_HAO_TABLE_A1:
        return HE_HAO_TABLE_A1[name]
    z = data_dir() / "tsp" / "minmax_mtsp_he_hao" / "Certification.zip"
    with zipfile.ZipFile(z) as zf:
        for f in zf.namelist():
            if f.lower().startswith(name.lower() + "_"):
                text = zf.read(f).decode()
                mt = re.search(r"objective is:\s*([0-9.]+)", text)
                if mt:
                    return float(mt.group(1))
    raise KeyError(f"no best-known value for {name}")
