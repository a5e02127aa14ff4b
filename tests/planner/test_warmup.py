"""Warm-up compiles every kernel a plan uses: a first plan never compiles on plan time."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]

SCRIPT = textwrap.dedent(
    """
    import sys
    sys.path[:0] = [{planner!r}, {tests!r}]
    from numba.core.dispatcher import Dispatcher
    from grammps.planner import _kernels, _whole_kernels, mtsp, whole

    def sigs():
        return {{
            (m.__name__, k): len(v.signatures)
            for m in (_kernels, _whole_kernels)
            for k, v in vars(m).items()
            if isinstance(v, Dispatcher)
        }}

    mtsp.warmup()
    whole.warmup()
    before = sigs()
    import test_budget as tb
    from grammps.mission import parse_mission
    from grammps.planner import MissionPlanner, PlannerParams

    for name, text in tb.MISSIONS.items():
        p = PlannerParams(time_limit=0.2)
        MissionPlanner(parse_mission(text), tb.R, tb.Costs(), params=p).plan()
    after = sigs()
    print(sorted(k for k in after if after[k] != before[k]))
    """
)


def test_a_plan_after_warm_up_compiles_nothing() -> None:
    code = SCRIPT.format(planner=str(TESTS / "planner"), tests=str(TESTS))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True
    )
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout + out.stderr
