"""Where the public benchmark data lives: ``$GRAMMPS_DATA_DIR``, else ``<repo>/../shared/data``,
else ``/work/shared/data`` (a clean clone elsewhere on this machine still finds it)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["DATA_DIR"]


def _find() -> Path:
    env = os.environ.get("GRAMMPS_DATA_DIR")
    if env:
        return Path(env)
    beside = Path(__file__).resolve().parents[1].parent / "shared" / "data"
    if beside.exists():
        return beside
    return Path("/work/shared/data")


DATA_DIR = _find()
