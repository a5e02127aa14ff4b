"""The Python reference of the planner kernels runs uncompiled, all the way down."""

from __future__ import annotations

import types

import numpy as np
import pytest
from numba.core.dispatcher import Dispatcher

from grammps.planner import _kernels, _whole_kernels


def _called_names(code: types.CodeType) -> set[str]:
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _called_names(c)
    return names


@pytest.mark.parametrize("module", [_kernels, _whole_kernels], ids=lambda m: m.__name__)
def test_every_reference_kernel_and_its_callees_are_plain_python(
    module: types.ModuleType,
) -> None:
    ref = _kernels.python_twin(module)
    compiled = [k for k in module.__all__ if isinstance(getattr(module, k), Dispatcher)]
    assert compiled, "the module compiles something"
    for name in compiled:
        f = getattr(ref, name)
        assert isinstance(f, types.FunctionType), name
        assert not isinstance(f, Dispatcher), name
        assert f.__globals__ is vars(ref), f"{name} resolves its callees in the reference"
        assert f.__code__ is getattr(module, name).py_func.__code__  # the same algorithm
        for callee in _called_names(f.__code__):
            target = vars(ref).get(callee)
            assert not isinstance(target, Dispatcher), f"{name} calls compiled {callee}"
    # nothing in the reference namespace is compiled
    assert not [k for k, v in vars(ref).items() if isinstance(v, Dispatcher)]


def test_python_kernels_is_the_twin_of_the_kernel_module() -> None:
    assert _kernels.python_kernels() is _kernels.python_twin(_kernels)
    assert _kernels.python_kernels() is not _kernels


def test_the_reference_really_runs_in_the_interpreter(monkeypatch: pytest.MonkeyPatch) -> None:
    # a kernel's callee swapped at run time is seen by the reference caller (a compiled caller
    # would have its callee compiled in), and both give the same numbers
    ref = _kernels.python_kernels()
    calls: list[int] = []
    real = ref._rng_next

    def spy(state: np.ndarray) -> np.uint64:
        calls.append(1)
        return real(state)  # type: ignore[no-any-return]

    monkeypatch.setitem(vars(ref), "_rng_next", spy)
    a = np.array([88172645463325252], np.uint64)
    b = a.copy()
    assert ref.rng_float(a) == _kernels.rng_float(b)
    assert calls == [1]
    assert a[0] == b[0]
