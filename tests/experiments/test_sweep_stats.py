"""compute_stats on hand-made runs.csv files against hand-computed means, intervals and paired reductions."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from ecodrive.report.stats import compute_stats, mean_ci, t_quantile

HEADER = (
    "case,seed,demand_veh_per_hour,erratic_share,offset_shift_s,status,error,fuel_g,fuel_g_hbefa,travel_time_s,"
    "collisions,red_light_violations,stop_sign_violations\n"
)
RUNS = HEADER + (
    "acc,1,,,,ok,,400,,600,0,0,0\n"
    "acc,2,,,,ok,,410,,610,1,0,0\n"
    "acc,3,,,,ok,,420,,650,0,2,0\n"
    "acc,4,,,,failed,SimulationError: SUMO crashed,,,,,,\n"
    "cacc,1,,,,ok,,392,,590,0,0,0\n"
    "cacc,2,,,,ok,,401.8,,600,0,0,0\n"
    'cacc,3,,,,failed,"SimulationError: stuck, at s = 10 m",,,,,,\n'
    "cacc,3,,,,ok,,403.2,,640,0,0,0\n"
    "eco-cruise,1,,,,ok,,400,,700,0,0,0\n"
    "eco-cruise,2,,,,ok,,500,,710,0,0,0\n"
    "v2i,1,,,,ok,,380,,650,0,0,0\n"
    "v2i,2,,,,ok,,480,,660,0,0,0\n"
    "acc,5,,,,ok,,99"  # a half-written last line: ignored
)
T_975 = {1: 12.7062, 2: 4.3027, 10: 2.2281, 30: 2.0423, 100: 1.9840}
"""Two-sided 95 % Student-t quantiles from a printed table, by degrees of freedom."""


def _row(stats: pd.DataFrame, case: str, quantity: str, reference: str | float = "") -> pd.Series:
    ref = stats["reference"].fillna("")
    sel = stats[(stats["case"] == case) & (stats["quantity"] == quantity) & (ref == reference)]
    assert len(sel) == 1, (case, quantity, reference)
    return sel.iloc[0]


@pytest.fixture
def stats(tmp_path: Path) -> pd.DataFrame:
    path = tmp_path / "runs.csv"
    path.write_text(RUNS, encoding="utf-8")
    return compute_stats(path)


@pytest.mark.parametrize("df", sorted(T_975))
def test_t_quantiles_match_the_printed_table(df: int) -> None:
    assert t_quantile(0.975, df) == pytest.approx(T_975[df], abs=6e-5)


def test_mean_and_interval_of_a_case(stats: pd.DataFrame) -> None:
    fuel = _row(stats, "acc", "fuel_g")
    assert (fuel["n"], fuel["n_failed"]) == (3, 1)  # seed 4 failed; the half line of seed 5 is ignored
    assert fuel["mean"] == pytest.approx(410.0)
    assert fuel["std"] == pytest.approx(10.0)
    half = 4.3027 * 10.0 / math.sqrt(3)  # 24.841
    assert fuel["ci95_low"] == pytest.approx(410.0 - half, abs=1e-3)
    assert fuel["ci95_high"] == pytest.approx(410.0 + half, abs=1e-3)
    time = _row(stats, "acc", "travel_time_s")
    assert time["mean"] == pytest.approx(620.0) and time["std"] == pytest.approx(math.sqrt(700.0))
    assert not (stats["quantity"] == "fuel_g_hbefa").any()  # no HBEFA values in this log


def test_safety_totals(stats: pd.DataFrame) -> None:
    assert _row(stats, "acc", "collisions")["total"] == 1
    assert _row(stats, "acc", "red_light_violations")["total"] == 2
    assert _row(stats, "cacc", "collisions")["total"] == 0


def test_a_failed_run_redone_later_counts_once(stats: pd.DataFrame) -> None:
    fuel = _row(stats, "cacc", "fuel_g")
    assert (fuel["n"], fuel["n_failed"]) == (3, 0)
    assert fuel["mean"] == pytest.approx((392.0 + 401.8 + 403.2) / 3)


def test_reduction_against_case_3_is_paired_by_seed(stats: pd.DataFrame) -> None:
    """cacc saves 2 %, 2 % and 4 % on seeds 1, 2, 3 against acc on the same seeds."""
    red = _row(stats, "cacc", "fuel_reduction_pct", "acc")
    assert red["n"] == 3
    assert red["mean"] == pytest.approx(8.0 / 3.0)
    assert red["std"] == pytest.approx(math.sqrt(4.0 / 3.0))
    half = 4.3027 * math.sqrt(4.0 / 3.0) / math.sqrt(3)  # 2.868
    assert red["ci95_low"] == pytest.approx(8.0 / 3.0 - half, abs=1e-3)
    assert red["ci95_high"] == pytest.approx(8.0 / 3.0 + half, abs=1e-3)


def test_reduction_of_case_2_against_case_1(stats: pd.DataFrame) -> None:
    """v2i against eco-cruise: 5 % on seed 1 (380 vs 400), 4 % on seed 2 (480 vs 500)."""
    red = _row(stats, "v2i", "fuel_reduction_pct", "eco-cruise")
    assert red["n"] == 2 and red["mean"] == pytest.approx(4.5)
    half = 12.7062 * math.sqrt(0.5) / math.sqrt(2)  # 6.353
    assert red["ci95_low"] == pytest.approx(4.5 - half, abs=1e-3)
    # the no-traffic cases are also compared with case 3, on the seeds both have
    assert _row(stats, "v2i", "fuel_reduction_pct", "acc")["mean"] == pytest.approx(
        (100 * (400 - 380) / 400 + 100 * (410 - 480) / 410) / 2
    )


def test_levels_are_summarised_and_paired_separately(tmp_path: Path) -> None:
    path = tmp_path / "runs.csv"
    path.write_text(
        HEADER
        + "acc,1,600,,,ok,,400,,600,0,0,0\n"
        + "acc,2,600,,,ok,,420,,600,0,0,0\n"
        + "acc,1,900,,,ok,,500,,700,0,0,0\n"
        + "acc,2,900,,,ok,,520,,700,0,0,0\n"
        + "cacc,1,600,,,ok,,396,,600,0,0,0\n"
        + "cacc,1,900,,,ok,,450,,700,0,0,0\n",
        encoding="utf-8",
    )
    stats = compute_stats(path)
    fuel = stats[(stats["case"] == "acc") & (stats["quantity"] == "fuel_g")].set_index("demand_veh_per_hour")
    assert fuel.loc[600.0, "mean"] == pytest.approx(410.0) and fuel.loc[900.0, "mean"] == pytest.approx(510.0)
    red = stats[stats["quantity"] == "fuel_reduction_pct"].set_index("demand_veh_per_hour")
    assert red.loc[600.0, "mean"] == pytest.approx(1.0) and red.loc[900.0, "mean"] == pytest.approx(10.0)
    assert (red["n"] == 1).all() and red["ci95_low"].isna().all()  # one pair: no interval


def test_mean_ci_leaves_out_missing_values() -> None:
    ci = mean_ci([1.0, float("nan"), 3.0])
    assert (ci.n, ci.mean) == (2, 2.0)
    assert ci.high - ci.mean == pytest.approx(12.7062 * math.sqrt(2) / math.sqrt(2), abs=1e-3)
