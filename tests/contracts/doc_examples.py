"""Classes defined in the documentation's Python blocks, for the tests to run as written.

:func:`doc_class` finds the ```` ```python ```` block of a page that defines a class, and
executes only that block's imports and the class itself (not the script around it), so a test
uses exactly the code a reader copies.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
_FENCE = re.compile(r"^```python[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)


def doc_class(page: str, name: str) -> type[Any]:
    """The class ``name`` as the ``python`` block of ``docs/<page>`` defines it."""
    text = (ROOT / "docs" / page).read_text(encoding="utf-8")
    for block in _FENCE.findall(text):
        tree = ast.parse(block)
        if any(isinstance(n, ast.ClassDef) and n.name == name for n in tree.body):
            keep = [
                n
                for n in tree.body
                if isinstance(n, ast.Import | ast.ImportFrom)
                or (isinstance(n, ast.ClassDef) and n.name == name)
            ]
            namespace: dict[str, Any] = {"__name__": f"docs_{name}"}
            exec(compile(ast.Module(keep, []), f"docs/{page}", "exec"), namespace)
            cls: type[Any] = namespace[name]
            return cls
    raise LookupError(f"no python block of docs/{page} defines {name}")
