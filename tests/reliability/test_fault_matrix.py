"""The fault matrix as data: it spans the required ranges, and the planner runs what can differ from nominal."""

from __future__ import annotations

import pytest

from ecodrive.errors import UsageError
from ecodrive.experiments.faults import FAULT_MATRIX, get_condition, plan_fault_runs, plan_soak_runs
from ecodrive.scenario import load_scenario

ARLINGTON = load_scenario("arlington")


def test_the_matrix_covers_the_required_ranges() -> None:
    losses = {c.v2v_channel.loss_probability for c in FAULT_MATRIX.values()}
    latencies = {c.v2v_channel.latency_s for c in FAULT_MATRIX.values()}
    assert {0.0, 0.5, 1.0} <= losses and {0.0, 0.3, 1.0} <= latencies
    spat = [c.spat_faults for c in FAULT_MATRIX.values()]
    assert any(f.loss_probability == 1.0 for f in spat) and any(f.staleness_s > 1.0 for f in spat)
    assert any(f.wrong_state_probability > 0 for f in spat) and any(f.time_shift_s > 0 for f in spat)
    planned = plan_fault_runs(ARLINGTON, seeds=(1,))
    # a V2V fault is not run for a case that uses no V2V (it would repeat the nominal run)
    assert not any(t.case in ("acc", "v2i") and t.tag.startswith("v2v-") for t in planned)
    assert {t.backend for t in planned if t.case == "v2i"} == {"kinematic"}


def test_the_soak_spans_demand_erratic_share_and_seeds() -> None:
    tasks = plan_soak_runs(ARLINGTON)
    assert len(tasks) >= 200
    assert {t.case for t in tasks} == {"acc", "cacc", "eco-cacc", "eco-cacc-lc"}
    assert min(t.demand_veh_per_hour or 0 for t in tasks) == 300.0
    assert max(t.demand_veh_per_hour or 0 for t in tasks) == 1200.0
    assert {t.erratic_share for t in tasks} == {0.0, 0.25, 0.5}
    sc = tasks[-1].scenario
    assert sc.traffic is not None and sc.traffic.arterial_veh_per_hour == 1200.0
    assert sc.traffic.erratic_share == 0.5 and sc.route == ARLINGTON.route


def test_unknown_condition_is_a_usage_error() -> None:
    with pytest.raises(UsageError, match="unknown fault condition"):
        get_condition("solar-flare")
