"""The growth kernel against the plain recomputation from scratch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grammps.intercom import _kernels as K


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("grow,caution", [(1.5, 2.0), (1.0, 0.0), (2.2, 1.5)])
def test_incremental_growth_equals_recomputation(seed: int, grow: float, caution: float) -> None:
    rng = np.random.default_rng(seed)
    raw = np.zeros((30, 25), dtype=np.uint8)
    costs = np.ones(raw.shape)
    stamp = np.zeros(raw.size, dtype=np.int64)
    out = np.zeros(raw.size, dtype=np.int64)
    for tag in range(1, 8):
        cells = np.stack([rng.integers(0, 30, 12), rng.integers(0, 25, 12)], axis=1).astype(
            np.int64
        )
        raw[cells[:, 0], cells[:, 1]] = rng.integers(0, 2, 12).astype(np.uint8)
        before = costs.copy()
        n = K.regrow(raw, costs, cells, grow, caution, 3.0, stamp, tag, out)
        want = K.regrow_reference(raw, grow, caution, 3.0)
        assert np.array_equal(np.isinf(costs), np.isinf(want))
        assert np.allclose(costs[np.isfinite(costs)], want[np.isfinite(want)], rtol=1e-12)
        changed = set(np.flatnonzero(before.ravel() != costs.ravel()).tolist())
        assert set(out[:n].tolist()) == changed


def test_cell_cost_profile() -> None:
    assert math.isinf(K.cell_cost(1.0, 1.5, 2.0, 3.0))
    assert K.cell_cost(1.6, 1.5, 2.0, 3.0) == pytest.approx(3.0 - 2.0 * 0.1 / 2.0)
    assert K.cell_cost(3.5, 1.5, 2.0, 3.0) == 1.0
