"""Fuzz: odd file names for every option that names a file or a folder.

Missing files, folders, devices (``/dev/null``, ``/dev/zero``), FIFOs, symlink loops, paths
through a file, names too long for the system, empty names and names holding NUL (possible
only in-process: a real argv cannot hold NUL).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzz.harness import FUZZ, check_cli, count, scaled

TINY = """\
name: tiny
world: {size: [10, 8]}
robots:
  - {name: R1, position: [2, 2], kind: omni, speed: 1.0}
goals:
  - {name: G1, position: [6, 5]}
mission: "R1(G1)"
sim: {max_time: 30}
"""


@pytest.fixture(scope="module")
def elsewhere(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Run from a scratch folder: ``--out .``, ``--out -`` or the default ``./grammps-out``
    must not write into the work tree."""
    d = tmp_path_factory.mktemp("fuzz-cwd")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(d)
        yield d


@pytest.fixture(scope="module")
def quick_runs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """``grammps run`` returns a recorded run of the tiny scenario at once: what is fuzzed
    here is the output folder, not the simulation."""
    import grammps.cli.run_cmd as run_cmd
    from grammps.sim.loop import Simulation
    from grammps.sim.scenario import SimScenario

    f = tmp_path_factory.mktemp("fuzz-run") / "tiny.yaml"
    f.write_text(TINY)
    result = Simulation(SimScenario.load(f), record_frames=True).run()

    class Recorded:
        def __init__(self, *args: object, **kwargs: object) -> None:
            pass

        def run(self) -> object:
            return result

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(run_cmd, "Simulation", Recorded)
        yield


@pytest.fixture(scope="module")
def places(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Odd paths by kind (and, for maps, devices, the FIFO and a folder behind names with a
    map's suffix)."""
    d = tmp_path_factory.mktemp("fuzz-files")
    (d / "folder").mkdir()
    (d / "file").write_text("R1(G1)\n")
    (d / "empty").write_text("")
    (d / "binary").write_bytes(bytes(range(256)))
    (d / "loop").symlink_to(d / "loop")
    (d / "dangling").symlink_to(d / "nowhere")
    os.mkfifo(d / "fifo")
    (d / "tiny.yaml").write_text(TINY)
    links = {}
    for kind, target in [
        ("dev null", "/dev/null"),
        ("dev zero", "/dev/zero"),
        ("fifo", str(d / "fifo")),
        ("folder", str(d / "folder")),
    ]:
        for suffix in (".map", ".npy", ".png"):  # e.g. zero.npy -> /dev/zero
            link = d / f"{kind.replace(' ', '-')}-link{suffix}"
            link.symlink_to(target)
            links[f"{kind} as {suffix}"] = str(link)
    return links | {
        "missing": str(d / "missing"),
        "folder": str(d / "folder"),
        "file": str(d / "file"),
        "empty": str(d / "empty"),
        "binary": str(d / "binary"),
        "loop": str(d / "loop"),
        "dangling": str(d / "dangling"),
        "fifo": str(d / "fifo"),
        "below a file": str(d / "file" / "sub"),
        "too long": str(d / ("x" * 300)),
        "deep": str(d / "/".join(["d"] * 2000)),
        "nul": str(d / "a\0b"),
        "empty name": "",
        "dot": ".",
        "dash": "-",
        "dev null": "/dev/null",
        "dev zero": "/dev/zero",
        "proc": "/proc/self/status",
        "tiny": str(d / "tiny.yaml"),
    }


KINDS = [
    "missing",
    "folder",
    "file",
    "empty",
    "binary",
    "loop",
    "dangling",
    "fifo",
    "below a file",
    "too long",
    "deep",
    "nul",
    "empty name",
    "dot",
    "dash",
    "dev null",
    "dev zero",
    "proc",
]


@FUZZ
@given(
    kind=st.sampled_from(KINDS),
    how=st.sampled_from(["mission", "map", "npy", "png", "scen", "out"]),
)
def test_file_names_of_missions_maps_and_outputs(
    kind: str, how: str, places: dict[str, str], elsewhere: Path, quick_runs: None
) -> None:
    count("file names: missions, maps, --out")
    p = places[kind]
    if how == "mission":
        if kind == "fifo":
            return  # @FIFO waits for its writer, as @/dev/stdin does: by design
        argv = ["compile", f"@{p}"]
    elif how in ("map", "npy", "png"):
        suffix = f".{how}"
        # a device, FIFO or folder behind a name with the map's suffix, else the odd name + it
        m = places.get(f"{kind} as {suffix}", p + suffix)
        argv = ["path", "--map", m, "--from", "0,0", "--to", "1,1"]
    elif how == "scen":
        argv = ["path", "--map", _den(), "--scen", p]
    else:
        argv = ["run", places["tiny"], "--no-gif", "--out", p]
    check_cli("file names: missions, maps, --out", argv)


def _den() -> str:
    from data_dir import DATA_DIR

    return str(DATA_DIR / "movingai" / "den520d.map")


@settings(FUZZ, max_examples=scaled(40))
@given(
    kind=st.sampled_from(KINDS),  # a FIFO nobody writes to reads as an empty file
    command=st.sampled_from(["compile", "plan", "run"]),
)
def test_file_names_of_scenarios(
    kind: str, command: str, places: dict[str, str], elsewhere: Path
) -> None:
    count("file names: scenarios")
    p = places[kind]
    if command == "run":
        argv = ["run", p, "--no-files", "--fast"]
    else:
        argv = [command, "--scenario", p, *(["--time-limit=0.1"] if command == "plan" else [])]
    check_cli("file names: scenarios", argv)
