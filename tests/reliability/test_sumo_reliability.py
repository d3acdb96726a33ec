"""On SUMO with traffic (each run in its own process): the short soak at the extremes of demand and erratic
share, and the hardest conditions of the fault matrix. 0 collisions, 0 red-light and 0 STOP-sign violations,
every run completes."""

from __future__ import annotations

from typing import Any

import pytest

from ecodrive.experiments.fault_tables import totals, write_results
from ecodrive.experiments.faults import fault_task, get_condition, plan_soak_runs, run_tasks
from ecodrive.experiments.tasks import RunTask
from ecodrive.scenario import load_scenario

pytestmark = pytest.mark.sumo

ARLINGTON = load_scenario("arlington")
SOAK_SHORT: list[RunTask] = plan_soak_runs(
    ARLINGTON, ("cacc", "eco-cacc-lc"), (300.0, 1200.0), (0.0, 0.5), seeds=(1,)
)
"""The soak's corners: 300 and 1,200 veh/h, no and half erratic drivers, two cases each (8 runs)."""
HARD_FAULTS: list[RunTask] = [
    fault_task(ARLINGTON, case, get_condition(cond), 2)
    for case, cond in (("eco-cacc-lc", "v2x-down"), ("acc", "spat-shift+10"))
]
"""No V2X at all; SPaT announcing greens 10 s early (1 s old V2V accelerations: tests/reliability/test_v2v_faults.py
and the fault matrix)."""


@pytest.fixture(scope="module")
def rows() -> dict[str, list[dict[str, Any]]]:
    # the busiest runs first, so that the two workers finish together
    tasks = sorted([*SOAK_SHORT, *HARD_FAULTS], key=lambda t: -(t.demand_veh_per_hour or 600.0))
    out = dict(zip((id(t) for t in tasks), run_tasks(tasks, workers=2), strict=True))
    return {"soak": [out[id(t)] for t in SOAK_SHORT], "faults": [out[id(t)] for t in HARD_FAULTS]}


def _assert_clean(rows: list[dict[str, Any]]) -> None:
    for r in rows:
        where = f"{r['case']} {r['condition']} demand={r['demand_veh_per_hour']} erratic={r['erratic_share']}"
        assert r["status"] == "ok", f"{where}: {r['error']}"
        assert r["collisions"] == 0, where
        assert r["red_light_violations"] == 0, where
        assert r["stop_sign_violations"] == 0, where


def test_short_soak_at_the_extremes_is_safe(rows: dict[str, list[dict[str, Any]]]) -> None:
    soak = rows["soak"]
    assert len(soak) == 8
    assert {(r["demand_veh_per_hour"], r["erratic_share"]) for r in soak} == {
        (300.0, 0.0),
        (300.0, 0.5),
        (1200.0, 0.0),
        (1200.0, 0.5),
    }
    _assert_clean(soak)
    # comfort is measured and stays within reason: harsh accelerations are rare
    assert all(0.0 <= r["share_abs_accel_over_2_mps2"] < 0.05 for r in soak)


def test_hardest_fault_conditions_are_safe(rows: dict[str, list[dict[str, Any]]]) -> None:
    faults = rows["faults"]
    _assert_clean(faults)
    by_condition = {r["condition"]: r for r in faults}
    # the faults did reach the controller
    assert by_condition["v2x-down"]["spat_untrusted_time_s"] > 0.0
    assert by_condition["v2x-down"]["v2v_messages_lost"] == by_condition["v2x-down"]["v2v_messages_sent"] > 0
    assert by_condition["spat-shift+10"]["spat_untrusted_time_s"] > 0.0


def test_results_are_written_as_csv_and_a_table(rows: dict[str, list[dict[str, Any]]], tmp_path: Any) -> None:
    csv_path, md_path = write_results(rows["faults"], tmp_path)
    assert csv_path.read_text().count("\n") == 1 + len(rows["faults"])
    text = md_path.read_text()
    assert "collisions 0, red-light violations 0" in text and "| v2x-down | eco-cacc-lc |" in text
    assert totals(rows["faults"])["failed"] == 0
