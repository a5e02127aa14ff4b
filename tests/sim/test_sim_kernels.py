"""The simulator's numba kernels and their plain references (:mod:`grammps.sim._reference`).

One contract class runs against both: each implementation must have the properties the
simulation relies on, and must agree with the *other* implementation on the same inputs (so the
kernels are checked against the references and the references against the kernels, never an
implementation against itself). Separate tests prove the references are plain Python (not
numba dispatchers, no numba in their module) and the kernels compiled ones.
"""

from __future__ import annotations

import ast
import inspect
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from grammps.sim import _kernels as K
from grammps.sim import _reference as R

#: kernel name -> its reference
PAIRS = {
    "perceive": (K.perceive, R.perceive_reference),
    "footprint_blocked": (K.footprint_blocked, R.footprint_blocked_reference),
    "arcs_free": (K.arcs_free, R.arcs_free_reference),
    "mark_footprint": (K.mark_footprint, R.mark_footprint_reference),
}


def _perceive_kernel(truth: Any, rects: Any, state: Any, *args: Any) -> set[int]:
    cols = truth.shape[1]
    factor = args[-1]
    nb = -(-truth.shape[0] // factor) * -(-cols // factor)
    stamp = np.zeros(nb, dtype=np.int64)
    dirty = np.zeros(nb, dtype=np.int64)
    n = K.perceive(truth, rects, state, *args, stamp, 1, dirty)
    out = dirty[:n].tolist()
    assert len(out) == len(set(out)), "dirty blocks repeat"
    return set(out)


def _world(seed: int) -> np.ndarray[Any, Any]:
    rng = np.random.default_rng(seed)
    truth = (rng.random((40, 48)) < 0.08).astype(np.uint8)
    truth[18:22, 20:28] = 0
    return truth


class KernelContract:
    """Behaviour every implementation (kernel or reference) must have; ``other_*`` is the
    other implementation, that each result is compared with."""

    perceive: Callable[..., set[int]]
    blocked: Callable[..., bool]
    arcs: Callable[..., Any]
    mark: Callable[..., int]
    other_perceive: Callable[..., set[int]]
    other_blocked: Callable[..., bool]
    other_arcs: Callable[..., Any]
    other_mark: Callable[..., int]

    @pytest.mark.parametrize("seed", range(4))
    @pytest.mark.parametrize("fov", [math.radians(120), 2 * math.pi])
    def test_perceive_matches_and_marks(self, seed: int, fov: float) -> None:
        truth = _world(seed)
        rects = np.array([[8.0, 6.0, 0.3, 0.6, 0.4]])
        state = np.zeros(truth.shape, dtype=np.int8)
        dirty = type(self).perceive(truth, rects, state, 6.0, 5.0, 0.4, fov, 4.0, 0.0, 0.0, 0.25, 4)
        ref = np.zeros(truth.shape, dtype=np.int8)
        ref_dirty = type(self).other_perceive(
            truth, rects, ref, 6.0, 5.0, 0.4, fov, 4.0, 0.0, 0.0, 0.25, 4
        )
        assert np.array_equal(state, ref)
        assert dirty == ref_dirty
        # what is seen as an obstacle is an obstacle (of the world, or the other robot)
        rr, cc = np.nonzero(state == K.OBSTACLE)
        assert all(
            truth[r, c] or abs(cc_ * 0.25 - 8) < 1.5 for r, c, cc_ in zip(rr, cc, cc, strict=True)
        )
        # nothing is seen free that is an obstacle
        assert not (truth[state == K.FREE] != 0).any()
        # nothing beyond the range
        ys, xs = np.nonzero(state)
        d = np.hypot((xs + 0.5) * 0.25 - 6.0, (ys + 0.5) * 0.25 - 5.0)
        assert d.max() <= 4.0 + 0.25

    def test_perceive_respects_field_of_view(self) -> None:
        truth = np.zeros((40, 40), dtype=np.uint8)
        state = np.zeros(truth.shape, dtype=np.int8)
        type(self).perceive(
            truth, np.zeros((0, 5)), state, 5.0, 5.0, 0.0, math.radians(60), 3.0, 0.0, 0.0, 0.25, 2
        )
        ys, xs = np.nonzero(state)
        dx, dy = (xs + 0.5) * 0.25 - 5.0, (ys + 0.5) * 0.25 - 5.0
        far = np.hypot(dx, dy) > 1.0
        ang = np.degrees(np.arctan2(dy[far], dx[far]))
        assert np.abs(ang).max() <= 38.0  # 30 degrees each side, plus a cell
        assert np.abs(ang).max() >= 25.0

    @pytest.mark.parametrize("heading", [0.0, 0.5, 1.2, -2.0])
    def test_footprint(self, heading: float) -> None:
        grid = np.zeros((40, 40), dtype=np.uint8)
        grid[20, 20] = 2
        for x in np.linspace(2.0, 8.0, 13):
            for y in np.linspace(2.0, 8.0, 13):
                got = type(self).blocked(grid, 2, 0.0, 0.0, 0.25, x, y, heading, 1.0, 0.5)
                want = type(self).other_blocked(grid, 2, 0.0, 0.0, 0.25, x, y, heading, 1.0, 0.5)
                assert got == want, (x, y)
        # off the grid is blocked; far from the obstacle is free
        assert type(self).blocked(grid, 2, 0.0, 0.0, 0.25, 0.3, 5.0, 0.0, 1.0, 0.5)
        assert not type(self).blocked(grid, 2, 0.0, 0.0, 0.25, 8.0, 8.0, 0.0, 1.0, 0.5)

    def test_arcs(self) -> None:
        grid = np.zeros((60, 60), dtype=np.int8)
        grid[:, 30] = 2
        s = np.linspace(0.5, 6.0, 12)
        poses = np.zeros((3, 12, 3))
        for a, h in enumerate((0.0, math.pi / 2, math.pi)):
            poses[a, :, 0] = 4.0 + s * math.cos(h)
            poses[a, :, 1] = 4.0 + s * math.sin(h)
            poses[a, :, 2] = h
        got = type(self).arcs(grid, 2, 0.0, 0.0, 0.25, poses, 0.5, 0.3)
        want = type(self).other_arcs(grid, 2, 0.0, 0.0, 0.25, poses, 0.5, 0.3)
        assert got.tolist() == want.tolist()
        assert got[0] < 12  # east runs into the wall at x = 7.5
        assert got[1] == 12

    @pytest.mark.parametrize("heading", [0.0, 0.7, -2.1])
    def test_mark_footprint(self, heading: float) -> None:
        rng = np.random.default_rng(1)
        state = rng.integers(0, 3, (40, 40)).astype(np.int8)
        ref = state.copy()
        n = type(self).mark(state, K.UNKNOWN, K.FREE, 0.0, 0.0, 0.25, 5.0, 5.0, heading, 1.0, 0.5)
        m = type(self).other_mark(
            ref, K.UNKNOWN, K.FREE, 0.0, 0.0, 0.25, 5.0, 5.0, heading, 1.0, 0.5
        )
        assert np.array_equal(state, ref) and n == m > 0
        before = np.random.default_rng(1).integers(0, 3, (40, 40)).astype(np.int8)
        assert ((before == K.OBSTACLE) == (state == K.OBSTACLE)).all()  # obstacles stay


class TestKernels(KernelContract):
    perceive = staticmethod(_perceive_kernel)
    blocked = staticmethod(K.footprint_blocked)
    arcs = staticmethod(K.arcs_free)
    mark = staticmethod(K.mark_footprint)
    other_perceive = staticmethod(R.perceive_reference)
    other_blocked = staticmethod(R.footprint_blocked_reference)
    other_arcs = staticmethod(R.arcs_free_reference)
    other_mark = staticmethod(R.mark_footprint_reference)


class TestReferences(KernelContract):
    perceive = staticmethod(R.perceive_reference)
    blocked = staticmethod(R.footprint_blocked_reference)
    arcs = staticmethod(R.arcs_free_reference)
    mark = staticmethod(R.mark_footprint_reference)
    other_perceive = staticmethod(_perceive_kernel)
    other_blocked = staticmethod(K.footprint_blocked)
    other_arcs = staticmethod(K.arcs_free)
    other_mark = staticmethod(K.mark_footprint)


CLASSES: list[type[KernelContract]] = [TestKernels, TestReferences]


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize("role", ["perceive", "blocked", "arcs", "mark"])
def test_each_class_compares_two_different_implementations(
    cls: type[KernelContract], role: str
) -> None:
    mine, other = getattr(cls, role), getattr(cls, f"other_{role}")
    assert mine is not other
    compiled = [isinstance(f, CPUDispatcher) for f in (mine, other)]
    # the perceive kernel is wrapped (it takes scratch arrays): look inside the wrapper
    if role == "perceive":
        compiled = [f is _perceive_kernel for f in (mine, other)]
    assert sorted(compiled) == [False, True], "one compiled, one plain Python"


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_kernels_are_compiled_and_references_are_plain_python(name: str) -> None:
    kernel, ref = PAIRS[name]
    assert isinstance(kernel, CPUDispatcher)
    assert not isinstance(ref, CPUDispatcher) and not hasattr(ref, "py_func")
    assert inspect.isfunction(ref) and ref.__module__ == "grammps.sim._reference"
    assert ref is not kernel.py_func
    # the reference's code is not the kernel's code run uncompiled
    assert ref.__code__.co_code != kernel.py_func.__code__.co_code


def test_the_reference_module_uses_no_kernel_and_no_numba() -> None:
    tree = ast.parse(inspect.getsource(R))
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module or "")
    assert not any(m.startswith("numba") or m.endswith("_kernels") for m in imported), imported
