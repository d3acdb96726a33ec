"""A small SUMO sweep with traffic: case acc over two seeds, on two worker processes; the parent never loads SUMO."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from ecodrive.experiments.sweep import RUNS_CSV

pytestmark = pytest.mark.sumo

DRIVER = """
import argparse, sys
from ecodrive.cli import add_sweep_arguments
parser = argparse.ArgumentParser()
add_sweep_arguments(parser)
args = parser.parse_args(sys.argv[1:])
rc = args.func(args)
print("libsumo in parent:", "libsumo" in sys.modules)
sys.exit(rc)
"""


def test_acc_over_two_seeds_in_traffic(tmp_path: Path) -> None:
    out = tmp_path / "out"
    argv = [
        "arlington",
        "--cases",
        "acc",
        "--seeds",
        "2",
        "--seed0",
        "11",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    proc = subprocess.run(
        [sys.executable, "-c", DRIVER, *argv, "--no-progress"], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    assert "2 runs, 0 already done, 2 ok, 0 failed" in proc.stdout
    assert "libsumo in parent: False" in proc.stdout
    runs = pd.read_csv(out / RUNS_CSV).set_index("seed")
    assert sorted(runs.index) == [11, 12]
    assert (runs["backend"] == "sumo").all() and runs["with_traffic"].all()
    assert runs["fuel_g_hbefa"].notna().all()
    assert (runs["distance_m"] > 6800).all()
    # different seeds, different traffic: the two trips are not the same drive
    assert (
        runs.loc[11, "travel_time_s"] != runs.loc[12, "travel_time_s"]
        or runs.loc[11, "fuel_g"] != runs.loc[12, "fuel_g"]
    )
    stats = pd.read_csv(out / "stats.csv")
    hbefa = stats[(stats["case"] == "acc") & (stats["quantity"] == "fuel_g_hbefa")].iloc[0]
    assert hbefa["n"] == 2 and hbefa["ci95_low"] <= hbefa["mean"] <= hbefa["ci95_high"]
