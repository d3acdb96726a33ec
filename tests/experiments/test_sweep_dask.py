"""Sweeps on a Dask distributed cluster (a LocalCluster of two worker processes; kinematic runs)."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
from dask.distributed import LocalCluster

from ecodrive.cases import get_case
from ecodrive.cli import add_sweep_arguments
from ecodrive.errors import SimulationError
from ecodrive.experiments.executors import run_dask
from ecodrive.experiments.sweep import RUNS_CSV
from ecodrive.experiments.tasks import vary_scenario
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import run_case


@pytest.fixture(scope="module")
def cluster() -> Iterator[LocalCluster]:
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    ) as c:
        yield c


def test_runs_on_the_cluster_match_the_runner(
    cluster: LocalCluster, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = argparse.ArgumentParser()
    add_sweep_arguments(parser)
    argv = ["arlington", "--cases", "eco-cruise,v2i", "--seeds", "2", "--seed0", "0", "--offset-shift", "15"]
    argv += ["--backend", "kinematic", "--scheduler", cluster.scheduler_address, "--out", str(tmp_path)]
    args = parser.parse_args([*argv, "--no-progress"])
    assert args.func(args) == 0
    assert "4 runs, 0 already done, 4 ok, 0 failed" in capsys.readouterr().out
    runs = pd.read_csv(tmp_path / RUNS_CSV)
    assert len(runs) == 4 and (runs["status"] == "ok").all()
    assert set(runs["offset_shift_s"]) == {15.0}
    shifted = vary_scenario(load_scenario("arlington"), offset_shift_s=15.0)
    expected = run_case(shifted, get_case("v2i"), backend="kinematic", seed=1).summary
    row = runs[(runs["case"] == "v2i") & (runs["seed"] == 1)].iloc[0]
    assert row["fuel_g"] == pytest.approx(expected["fuel_g"], abs=1e-9)
    assert row["travel_time_s"] == pytest.approx(expected["travel_time_s"], abs=1e-9)
    assert len(cluster.scheduler_info["workers"]) == 2  # the sweep leaves the cluster running


def test_an_unreachable_scheduler_is_an_error() -> None:
    with pytest.raises(SimulationError, match="cannot connect to the Dask scheduler"):
        run_dask([1], str, "tcp://127.0.0.1:9", lambda *a: None, connect_timeout_s=1.0)
