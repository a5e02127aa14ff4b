"""Fixtures: a live console over five-omni (fast) on 127.0.0.1, port 0."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from _live import Live, start_live, stop_live


@pytest.fixture
def live() -> Iterator[Live]:
    """five-omni (fast) at 20 x real time, served."""
    lv = start_live(20.0)
    yield lv
    stop_live(lv)


@pytest.fixture
def paused_live() -> Iterator[Live]:
    """five-omni (fast), set up and paused at t = 0, served."""
    lv = start_live(20.0, paused=True)
    yield lv
    stop_live(lv)
