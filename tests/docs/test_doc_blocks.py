"""Every Python block in README.md and docs/*.md runs, as written.

A ```` ```python ```` block is executed; the blocks of one file run in order in one namespace
(a later block may use what an earlier one defined), in a fresh working directory, so a block
that writes files writes them there. A ```` ```pycon ```` block (``>>>`` prompts and the
output they print) runs as a doctest, so the values a page claims are the values the code
gives. Blocks that are not meant to run (signatures, shell sessions, output) use another
language tag (``text``, ``bash``, ``console``).
"""

from __future__ import annotations

import doctest
import os
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ALL_PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```([A-Za-z0-9_+-]*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)


@dataclass(frozen=True)
class Block:
    """One fenced block of a page."""

    page: Path
    line: int
    lang: str
    text: str


def blocks(page: Path) -> list[Block]:
    """The fenced blocks of ``page``, in order."""
    src = page.read_text(encoding="utf-8")
    out = []
    for m in FENCE.finditer(src):
        line = src.count("\n", 0, m.start()) + 1
        out.append(Block(page, line, m.group(1).lower(), m.group(2)))
    return out


def python_blocks(page: Path) -> list[Block]:
    """The blocks of ``page`` that run: ``python`` and ``pycon``."""
    return [b for b in blocks(page) if b.lang in ("python", "py", "pycon")]


def run_block(block: Block, namespace: dict[str, object]) -> None:
    """Run one block in ``namespace``; raise ``AssertionError`` naming page and line."""
    where = f"{block.page.relative_to(ROOT)}:{block.line}"
    if block.lang == "pycon":
        parser = doctest.DocTestParser()
        test = parser.get_doctest(block.text, namespace, where, str(block.page), block.line)
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        report: list[str] = []
        runner.run(test, out=report.append, clear_globs=False)
        namespace.update(test.globs)  # DocTest ran on a copy: later blocks see what it defined
        assert runner.failures == 0, f"{where}: doctest failed\n" + "".join(report)
        return
    code = compile(block.text, where, "exec")
    exec(code, namespace)


def test_the_pages_have_python_blocks() -> None:
    """The README shows grammps used from Python (a planning and a simulation script)."""
    readme = python_blocks(ROOT / "README.md")
    text = "\n".join(b.text for b in readme)
    assert "MissionPlanner" in text or "plan_mission" in text
    assert "Simulation" in text or "run_scenario" in text


def test_blocks_share_a_namespace() -> None:
    """A later block, Python or doctest, sees what an earlier one defined."""
    page = ROOT / "README.md"
    ns: dict[str, object] = {}
    run_block(Block(page, 1, "pycon", ">>> x = 2\n"), ns)
    run_block(Block(page, 2, "python", "y = x + 1\n"), ns)
    run_block(Block(page, 3, "pycon", ">>> x + y\n5\n"), ns)
    with pytest.raises(AssertionError, match="doctest failed"):
        run_block(Block(page, 4, "pycon", ">>> x\n3\n"), ns)


def test_fence_parser() -> None:
    """The block finder sees every fence, with its language and line."""
    page = "text\n```python\nx = 1\n```\n\n```text\nnot run\n```\n```pycon\n>>> 1\n1\n```\n"
    found = [(m.group(1), m.group(2)) for m in FENCE.finditer(page)]
    assert found == [("python", "x = 1\n"), ("text", "not run\n"), ("pycon", ">>> 1\n1\n")]


#: the pages with something to run
PAGES = [p for p in ALL_PAGES if python_blocks(p)]


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_page_blocks_run(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every Python block of the page runs without error, and every doctest output matches."""
    todo = python_blocks(page)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict[str, object] = {"__name__": f"docs_{page.stem.replace('-', '_')}"}
    for block in todo:
        try:
            run_block(block, namespace)
        except AssertionError:
            raise
        except BaseException as e:  # a block that raises: name the page and line
            raise AssertionError(
                f"{block.page.relative_to(ROOT)}:{block.line}: {type(e).__name__}: {e}"
            ) from e
    assert os.getcwd() == str(tmp_path)
