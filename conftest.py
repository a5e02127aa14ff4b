"""Session-wide test setup: a fixed planner calibration and a private cache directory.

Every test process (pytest-xdist workers included, and the subprocesses they start, which
inherit the environment) plans with the built-in calibration (``GRAMMPS_CALIBRATION=default``),
so plans and their ``optimal`` flags do not depend on the machine, and caches into a temporary
directory (``GRAMMPS_CACHE_DIR``). The user's own cache directory — wherever
``GRAMMPS_CACHE_DIR``, ``XDG_CACHE_HOME`` or ``HOME`` pointed when the tests started — is
snapshotted at the start, and the session fails if anything in it changed by the end.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest

from grammps.planner.calibrate import cache_dir

#: Set by the first process of a test session (the one that redirects the cache), so that
#: xdist workers, which inherit the redirected environment, still know the real location.
_USER_CACHE_ENV = "_GRAMMPS_TESTS_USER_CACHE"


def _user_cache() -> Path | None:
    known = os.environ.get(_USER_CACHE_ENV)
    if known is not None:
        return Path(known) if known else None
    try:
        return cache_dir()
    except OSError:
        return None


Snapshot = dict[str, tuple[int, int]] | None


def snapshot(d: Path | None) -> Snapshot:
    """Every file under ``d`` with its size and modification time (None: no directory)."""
    if d is None or not d.is_dir():
        return None
    out: dict[str, tuple[int, int]] = {}
    for p in sorted(d.rglob("*")):
        try:
            st = p.stat()
        except OSError:
            continue
        out[str(p.relative_to(d))] = (st.st_size, st.st_mtime_ns)
    return out


USER_CACHE = _user_cache()
USER_CACHE_AT_START = snapshot(USER_CACHE)
_OWN_TMP: str | None = None
if _USER_CACHE_ENV not in os.environ:
    os.environ[_USER_CACHE_ENV] = str(USER_CACHE) if USER_CACHE is not None else ""
    _OWN_TMP = tempfile.mkdtemp(prefix="grammps-test-cache-")
    os.environ["GRAMMPS_CACHE_DIR"] = _OWN_TMP
os.environ["GRAMMPS_CALIBRATION"] = "default"


@dataclass(frozen=True)
class UserCache:
    """The user's real cache directory and what it held when the session started."""

    path: Path | None
    at_start: Snapshot

    def now(self) -> Snapshot:
        """What it holds now."""
        return snapshot(self.path)


@pytest.fixture(scope="session")
def user_cache() -> UserCache:
    """The user's real cache directory (which no test may touch) and its starting contents."""
    return UserCache(USER_CACHE, USER_CACHE_AT_START)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail the session when the tests wrote into the user's real cache directory."""
    now = snapshot(USER_CACHE)
    if now != USER_CACHE_AT_START:
        before = USER_CACHE_AT_START or {}
        changed = sorted(k for k in (now or {}) if (now or {}).get(k) != before.get(k))
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        msg = f"the tests wrote into the user's cache {USER_CACHE}: {changed or 'removed files'}"
        if reporter is not None:
            reporter.write_line(f"ERROR: {msg}", red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
    if _OWN_TMP is not None:
        shutil.rmtree(_OWN_TMP, ignore_errors=True)
