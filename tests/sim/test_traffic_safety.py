"""With traffic on arlington: the V2V cases never collide and never violate a signal or a STOP sign (20 seeds)."""

from __future__ import annotations

import pytest

from ecodrive.cases import get_case
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import run_case

pytestmark = pytest.mark.sumo

SEEDS = range(20)


@pytest.mark.parametrize("case", ["acc", "cacc", "eco-cacc", "eco-cacc-lc"])
@pytest.mark.parametrize("seed", SEEDS)
def test_no_collision_with_traffic(case: str, seed: int) -> None:
    s = run_case(load_scenario("arlington"), get_case(case), backend="sumo", seed=seed).summary
    assert s["collisions"] == 0, s["collision_pairs"]
    assert s["red_light_violations"] == 0, s["red_light_violation_events"]
    assert s["stop_sign_violations"] == 0
    assert s["min_gap_m"] is None or s["min_gap_m"] > 0.0
