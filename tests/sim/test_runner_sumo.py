"""Closed-loop runs through SUMO: agreement with the kinematic backend, determinism, identical traffic, errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ecodrive.cases import get_case
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import run_case

pytestmark = pytest.mark.sumo


@pytest.mark.parametrize("case", ["eco-cruise", "v2i"])
def test_kinematic_and_sumo_agree_within_one_percent(case: str) -> None:
    sc = load_scenario("arlington")
    kin = run_case(sc, get_case(case), backend="kinematic").summary
    sumo = run_case(sc, get_case(case), backend="sumo").summary
    assert sumo["fuel_g_hbefa"] is not None and kin["fuel_g_hbefa"] is None
    for key in ("fuel_g", "travel_time_s", "distance_m"):
        assert sumo[key] == pytest.approx(kin[key], rel=0.01), key
    assert sumo["stops"] == kin["stops"]
    assert sumo["red_light_violations"] == 0 and sumo["stop_sign_violations"] == 0


@pytest.fixture(scope="module")
def traffic_runs() -> dict[str, object]:
    sc = load_scenario("arlington")
    return {
        "acc": run_case(sc, get_case("acc"), backend="sumo", seed=3),
        "acc-again": run_case(sc, get_case("acc"), backend="sumo", seed=3),
        "human": run_case(sc, get_case("human"), backend="sumo", seed=3),
    }


def test_same_seed_same_summary(traffic_runs: dict) -> None:
    assert traffic_runs["acc"].summary == traffic_runs["acc-again"].summary


def test_departures_identical_across_cases(traffic_runs: dict) -> None:
    a, h = traffic_runs["acc"].departures, traffic_runs["human"].departures
    assert len(a) > 50
    # the ecodrive ego and SUMO's driver finish at different times: compare the common prefix of the departures
    n = min(len(a), len(h))
    assert n > 50 and a[:n] == h[:n]


def test_traffic_case_is_safe_and_follows(traffic_runs: dict) -> None:
    s = traffic_runs["acc"].summary
    assert s["collisions"] == 0 and s["red_light_violations"] == 0 and s["stop_sign_violations"] == 0
    assert s["fuel_g_hbefa"] > 0 and s["with_traffic"]
    assert s["mode_time_s"].get("acc", 0.0) > 0.0, "the ego never followed a lead"


def test_cli_reports_missing_sumo_as_a_failed_run(tmp_path: Path) -> None:
    env = {**os.environ, "ECODRIVE_SUMO_BIN_DIR": str(tmp_path / "no-sumo-here")}
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "ecodrive", "simulate", "arlington", "--case", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert len([ln for ln in proc.stderr.splitlines() if ln.strip()]) == 1
    assert not (out / "summary.json").exists()


def test_cli_simulate_sumo_writes_outputs(tmp_path: Path) -> None:
    out = tmp_path / "case2"
    proc = subprocess.run(
        [sys.executable, "-m", "ecodrive", "simulate", "arlington", "--case", "v2i", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"] == "sumo" and summary["fuel_g_hbefa"] > 0
