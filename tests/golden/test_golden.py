"""The golden runs are reproduced value for value: every summary value, every trace column and the mode log.

A change that moves a number on purpose records the runs anew (``python -m tests.golden.record``) and says in its
commit which runs moved and why.
"""

from __future__ import annotations

import pytest

from tests.golden.runs import GOLDEN_RUNS, compute, differences, load_golden


@pytest.mark.parametrize(
    "run",
    [
        pytest.param(r, id=r.name, marks=[pytest.mark.sumo] if r.backend == "sumo" else [])
        for r in GOLDEN_RUNS
    ],
)
def test_golden_run_identical(run) -> None:
    golden = load_golden()
    assert run.name in golden, (
        f"{run.name} has no recorded fingerprint: python -m tests.golden.record {run.name}"
    )
    diff = differences(golden[run.name], compute(run))
    assert not diff, f"{run.name} differs from its golden record:\n" + "\n".join(diff[:40])


def test_every_case_is_covered() -> None:
    from ecodrive.cases import CASES

    assert {r.case for r in GOLDEN_RUNS} == set(CASES)
    assert {r.backend for r in GOLDEN_RUNS} == {"kinematic", "sumo"}
