"""Closed-loop runs on the kinematic backend: the paper's case 1 on arlington, outputs and determinism."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ecodrive.cases import get_case
from ecodrive.report.metrics import SUMMARY_KEYS
from ecodrive.report.trace import TRACE_COLUMNS
from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import RunResult, run_case


@pytest.fixture(scope="module")
def case1() -> RunResult:
    return run_case(load_scenario("arlington"), get_case("eco-cruise"), backend="kinematic")


def _stopped_positions(df: pd.DataFrame) -> np.ndarray:
    stopped = df["v_mps"].to_numpy() < 0.1
    s = df["s_m"].to_numpy()
    starts = np.nonzero(stopped & ~np.concatenate([[False], stopped[:-1]]))[0]
    return s[starts]


def test_case1_stops_at_every_light_and_stop_sign_on_the_line(case1: RunResult) -> None:
    route = Route.from_scenario(load_scenario("arlington"))
    summary = case1.summary
    assert summary["red_light_violations"] == 0
    assert summary["stop_sign_violations"] == 0
    assert summary["collisions"] == 0
    assert summary["stops"] == len(route.signals) + len(route.stop_signs)
    df = case1.trace.to_pandas()
    stops = _stopped_positions(df)
    for item in route.intersections():
        d = item.position_m - stops
        near = d[(d >= -1.0) & (d <= 5.0)]
        assert len(near) >= 1, f"no stop at {item.id}"
        assert 0.0 <= near.min() <= 0.5, f"{item.id}: stopped {near.min():.2f} m before the line"
    # from the start (rear on the start line, front 5 m in) to a stop at the end
    assert summary["distance_m"] == pytest.approx(route.length_m - 5.0, abs=1.5)
    assert summary["max_speed_over_limit_mps"] <= 0.1
    assert 250 < summary["fuel_g"] < 700


def test_case1_waits_for_green_and_the_stop_sign_wait(case1: RunResult) -> None:
    route = Route.from_scenario(load_scenario("arlington"))
    df = case1.trace.to_pandas()
    t, s, v = df["t_s"].to_numpy(), df["s_m"].to_numpy(), df["v_mps"].to_numpy()
    for sig in route.signals:
        i = int(np.argmax(s >= sig.position_m))
        assert sig.state_at(t[i]) in ("G", "Y")
    st = route.stop_signs[0]
    at = (np.abs(s - st.position_m) < 0.6) & (v < 0.1)
    assert at.sum() * 0.1 >= 5.0 - 1e-6


def test_outputs_have_every_key_and_column(case1: RunResult, tmp_path: Path) -> None:
    case1.write(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(SUMMARY_KEYS) <= set(summary)
    assert summary["fuel_g_hbefa"] is None and summary["backend"] == "kinematic"
    df = pd.read_csv(tmp_path / "trajectory.csv")
    assert list(df.columns) == list(TRACE_COLUMNS)
    assert len(df) == len(case1.trace)
    assert set(summary["mode_time_s"]) <= set(df["mode"].unique())


def test_same_inputs_same_summary(case1: RunResult) -> None:
    again = run_case(load_scenario("arlington"), get_case("eco-cruise"), backend="kinematic")
    assert again.summary == case1.summary


def test_cli_simulate_kinematic(tmp_path: Path) -> None:
    out = tmp_path / "case1"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ecodrive",
            "simulate",
            "arlington",
            "--case",
            "1",
            "--backend",
            "kinematic",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert (out / "summary.json").is_file() and (out / "trajectory.csv").is_file()
    assert (out / "run.png").read_bytes().startswith(b"\x89PNG") and (out / "run.png").stat().st_size > 20_000
    assert "fuel" in proc.stdout and "run.png" in proc.stdout
