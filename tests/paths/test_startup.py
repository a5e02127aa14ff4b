"""The package surface and the kernel warm-up."""

from __future__ import annotations

import time

import grammps.paths as paths
from grammps.paths import warmup


def test_warmup_runs_and_is_cheap_the_second_time() -> None:
    warmup()
    t0 = time.perf_counter()
    warmup()
    assert time.perf_counter() - t0 < 1.0


def test_every_export_exists() -> None:
    assert sorted(paths.__all__) == paths.__all__
    for name in paths.__all__:
        assert getattr(paths, name) is not None


def test_docstring_examples() -> None:
    import doctest
    import importlib

    from grammps.paths import dstar, grid

    # the package re-exports the function votes under the module's name
    votes = importlib.import_module("grammps.paths.votes")
    for module in (grid, dstar, votes):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0, module.__name__


def test_the_kernels_release_the_interpreter_lock() -> None:
    """A node's transport stamps and queues messages on Zenoh's thread, which needs the lock:
    the path planners', the mission planner's and the simulator's kernels must not hold it
    while they run (``nogil``)."""
    from numba.core.registry import CPUDispatcher

    from grammps.paths import _dijkstra, _kernels
    from grammps.planner import _kernels as planner_kernels
    from grammps.planner import _whole_kernels
    from grammps.sim import _kernels as sim_kernels

    found = 0
    for mod in (_kernels, _dijkstra, sim_kernels, planner_kernels, _whole_kernels):
        for name in dir(mod):
            f = getattr(mod, name)
            if isinstance(f, CPUDispatcher):
                found += 1
                assert f.targetoptions.get("nogil") is True, f"{mod.__name__}.{name}"
    assert found >= 10
