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
