"""Failed runs: an exception or a dying worker process is recorded as failed, the others complete, resume redoes
the failed ones; the command exits 1 when a run fails."""

from __future__ import annotations

import argparse
import os
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from ecodrive.cli import add_sweep_arguments
from ecodrive.experiments.engine import RunOutcome, run_task
from ecodrive.experiments.sweep import RUNS_CSV, SweepSpec, run_sweep
from ecodrive.experiments.tasks import RunTask
from ecodrive.report.stats import compute_stats
from ecodrive.scenario import load_scenario

WEAK_CAR_ON_A_CLIMB = """
name = "weak-car-climb"
[route]
lanes_per_direction = 1
[[route.segments]]
length_m = 200.0
speed_limit_kmh = 50
[[route.segments]]
length_m = 600.0
speed_limit_kmh = 50
end_elevation_m = 60.0
[[route.segments]]
length_m = 200.0
speed_limit_kmh = 50
end_elevation_m = 60.0
[vehicle]
preset = "midsize_sedan"
max_tractive_force_n = 1000.0
"""
"""A 10 % climb that a car with 1 kN of traction cannot hold (1.5 kN of weight alone): the DP is infeasible."""


def flaky_runner(task: RunTask) -> RunOutcome:
    """Seed 0: the run raises inside run_case (no such backend); seed 1: the worker process dies; else real."""
    if task.seed == 0:
        return run_task(replace(task, backend="no-such-backend"))  # type: ignore[arg-type]
    if task.seed == 1:
        os._exit(7)
    return run_task(task)


def test_failed_runs_are_recorded_and_the_others_complete(tmp_path: Path) -> None:
    spec = SweepSpec(load_scenario("arlington"), ("v2i",), (0, 1, 2), backend="kinematic")
    result = run_sweep(spec, tmp_path, workers=2, progress=False, runner=flaky_runner)
    assert (result.n_ok, result.n_failed) == (1, 2)
    runs = pd.read_csv(tmp_path / RUNS_CSV).set_index("seed")
    assert runs.loc[0, "status"] == "failed" and "unknown backend 'no-such-backend'" in runs.loc[0, "error"]
    assert runs.loc[1, "status"] == "failed" and "worker process died (exit code 7)" in runs.loc[1, "error"]
    assert runs.loc[2, "status"] == "ok" and 200 < runs.loc[2, "fuel_g"] < 800
    assert pd.isna(runs.loc[0, "fuel_g"])
    fuel = compute_stats(tmp_path / RUNS_CSV).query("quantity == 'fuel_g'").iloc[0]
    assert (fuel["n"], fuel["n_failed"]) == (1, 2)

    again = run_sweep(
        spec, tmp_path, workers=2, progress=False
    )  # the real worker: the failed runs are redone
    assert (again.n_skipped, again.n_ok, again.n_failed) == (1, 2, 0)
    runs = pd.read_csv(tmp_path / RUNS_CSV)
    assert len(runs) == 5  # the failed rows stay in the log; the later ok rows supersede them
    fuel = compute_stats(tmp_path / RUNS_CSV).query("quantity == 'fuel_g'").iloc[0]
    assert (fuel["n"], fuel["n_failed"]) == (3, 0)


def test_the_command_exits_1_when_runs_fail(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "weak.toml"
    scenario.write_text(WEAK_CAR_ON_A_CLIMB, encoding="utf-8")
    parser = argparse.ArgumentParser()
    add_sweep_arguments(parser)
    out = tmp_path / "out"
    argv = [str(scenario), "--cases", "v2i", "--seeds", "2", "--out", str(out), "--backend", "kinematic"]
    args = parser.parse_args([*argv, "--workers", "2", "--no-progress"])
    assert args.func(args) == 1
    captured = capsys.readouterr()
    assert "2 runs, 0 already done, 0 ok, 2 failed" in captured.out
    assert "InfeasibleProblem" in captured.err and "traction power limit" in captured.err
    runs = pd.read_csv(out / RUNS_CSV)
    assert list(runs["status"]) == ["failed", "failed"]
    assert runs["error"].str.contains("traction power limit").all()
    assert (out / "stats.csv").is_file() and (out / "distributions.png").is_file()
