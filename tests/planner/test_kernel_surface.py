"""The kernel modules have a deliberate public surface, and never call up into the solvers."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import grammps.planner

PLANNER = Path(grammps.planner.__file__).parent
KERNELS = ("_kernels", "_whole_kernels")
SOLVERS = sorted(p.stem for p in PLANNER.glob("*.py") if p.stem not in KERNELS)


def _kernel_aliases(tree: ast.Module) -> dict[str, str]:
    # local name -> kernel module, from `from grammps.planner import _kernels as K` and the like
    out: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == "grammps.planner":
            for a in node.names:
                if a.name in KERNELS:
                    out[a.asname or a.name] = a.name
        if isinstance(node, ast.Import):
            for a in node.names:
                mod = a.name.rsplit(".", 1)[-1]
                if a.name.startswith("grammps.planner.") and mod in KERNELS and a.asname:
                    out[a.asname] = mod
    return out


def _uses(tree: ast.Module) -> list[tuple[str, str, int]]:
    """(kernel module, name, line) for every kernel name a module uses."""
    aliases = _kernel_aliases(tree)
    used: list[tuple[str, str, int]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            mod = node.module.rsplit(".", 1)[-1]
            if node.module.startswith("grammps.planner.") and mod in KERNELS:
                used += [(mod, a.name, node.lineno) for a in node.names]
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            if node.value.id in aliases:
                used.append((aliases[node.value.id], node.attr, node.lineno))
            if node.value.id == "kern":  # a kernel module passed in (compiled or reference)
                used.append(("_kernels", node.attr, node.lineno))
    return used


@pytest.mark.parametrize("module", SOLVERS)
def test_solver_modules_use_only_the_kernels_public_names(module: str) -> None:
    tree = ast.parse((PLANNER / f"{module}.py").read_text(encoding="utf-8"))
    bad = []
    for kmod, name, line in _uses(tree):
        public = importlib.import_module(f"grammps.planner.{kmod}").__all__
        if name not in public and name != "__file__":
            bad.append(f"{module}.py:{line} uses {kmod}.{name}")
    assert not bad, bad


@pytest.mark.parametrize("module", KERNELS)
def test_kernel_modules_import_no_solver_module(module: str) -> None:
    tree = ast.parse((PLANNER / f"{module}.py").read_text(encoding="utf-8"))
    imported: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            imported += [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            imported += [a.name for a in node.names]
    kernel = tuple(f"grammps.planner.{k}" for k in KERNELS)
    up = [
        m
        for m in imported
        if m.startswith("grammps.")
        and m != "grammps.planner"
        and not any(m == k or m.startswith(k + ".") for k in kernel)
    ]
    assert not up, up
    # what one kernel module takes from the other is public there too
    bad = []
    for kmod, name, line in _uses(tree):
        public = importlib.import_module(f"grammps.planner.{kmod}").__all__
        if kmod != module and name not in public:
            bad.append(f"{module}.py:{line} uses {kmod}.{name}")
    assert not bad, bad


@pytest.mark.parametrize("module", KERNELS)
def test_every_public_kernel_name_exists(module: str) -> None:
    mod = importlib.import_module(f"grammps.planner.{module}")
    assert all(hasattr(mod, name) for name in mod.__all__)
    assert all(not name.startswith("_") for name in mod.__all__)


RECORDS = {"P", "S", "ip", "fp", "mv", "vals", "qs"}


def _magic_indexes(tree: ast.AST) -> list[int]:
    # lines that read a kernel tuple or record slot by an integer literal (P[11][5], S[7]...)
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Subscript):
            continue
        idx = node.slice
        if not (isinstance(idx, ast.Constant) and isinstance(idx.value, int)):
            continue
        base = node.value
        if isinstance(base, ast.Subscript):  # P[P_IP][5]: a parameter by number
            inner = base.slice
            slot = inner.attr if isinstance(inner, ast.Attribute) else getattr(inner, "id", "")
            if slot in {"P_IP", "P_FP"}:
                out.append(node.lineno)
            continue
        if isinstance(base, ast.Attribute) and base.attr == "_P":
            name = "P"
        elif isinstance(base, ast.Name):
            name = base.id
        else:
            continue
        if name in RECORDS:
            out.append(node.lineno)
    return out


@pytest.mark.parametrize("module", [*KERNELS, "mtsp", "whole"])
def test_kernel_state_is_read_by_name_never_by_magic_index(module: str) -> None:
    tree = ast.parse((PLANNER / f"{module}.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):  # the search over a problem/state tuple unpacked by position
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Name):
            assert not (node.value.id in {"P", "S"} and isinstance(node.targets[0], ast.Tuple)), (
                f"{module}.py:{node.lineno} unpacks {node.value.id} by position"
            )
    assert _magic_indexes(tree) == [], f"{module}.py reads slots by number"


@pytest.mark.parametrize("module", KERNELS)
def test_slot_names_cover_their_tuples(module: str) -> None:
    mod = importlib.import_module(f"grammps.planner.{module}")
    slots = sorted(getattr(mod, n) for n in mod.__all__ if n.startswith("P_") and n != "P_LEN")
    assert slots == list(range(mod.P_LEN))


def test_code_written_once_serves_both_searches() -> None:
    from grammps.planner import _kernels, _whole_kernels, mtsp, whole

    # one queue push for both kernel families, one annealing schedule for both searches
    assert _whole_kernels.push is _kernels.push
    assert not hasattr(_whole_kernels, "_push")
    assert whole.temperature is mtsp.temperature
    assert not hasattr(whole, "_temp")
    assert mtsp.temperature(2.0, 0.5, 0.0) == 2.0
    assert mtsp.temperature(2.0, 0.5, 1.0) == pytest.approx(0.5)
    assert mtsp.temperature(2.0, 0.0, 0.25) == pytest.approx(1.5)
    assert mtsp.temperature(0.0, 1.0, 0.5) == 0.0
    assert mtsp.temperature(2.0, 0.5, 7.0) == pytest.approx(0.5)  # progress clamped
