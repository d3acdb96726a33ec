"""Sweeps on the local process pool (kinematic backend): one row per run, the levels applied, resume, CLI errors."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import pandas as pd
import pytest

from ecodrive.cases import get_case
from ecodrive.cli import add_sweep_arguments
from ecodrive.errors import UsageError
from ecodrive.experiments.sweep import RUNS_CSV, SweepSpec, run_sweep
from ecodrive.experiments.tasks import vary_scenario
from ecodrive.report.stats import KEY_COLUMNS
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import run_case

SWEEP_ARGS = [
    "arlington",
    "--cases",
    "eco-cruise,2",
    "--seeds",
    "3",
    "--seed0",
    "5",
    "--offset-shift",
    "0:30:30",
    "--backend",
    "kinematic",
    "--workers",
    "2",
    "--no-progress",
]
"""Cases 1 and 2 (no traffic), seeds 5, 6, 7, signal offsets shifted by 0 and 30 s: 12 runs."""


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="ecodrive sweep", exit_on_error=False)
    add_sweep_arguments(parser)
    return parser.parse_args(argv)


def _sweep(out: Path, capsys: pytest.CaptureFixture[str] | None = None) -> tuple[int, str]:
    args = _parse([*SWEEP_ARGS, "--out", str(out)])
    rc = args.func(args)
    text = capsys.readouterr().out if capsys is not None else ""
    return rc, text


def _results(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path).drop(columns=["wall_time_s"])
    return df.sort_values(list(KEY_COLUMNS), kind="stable").reset_index(drop=True)


@pytest.fixture(scope="module")
def base_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "out"
    rc, _ = _sweep(out)
    assert rc == 0
    return out


def test_one_ok_row_per_run_of_the_product(base_sweep: Path) -> None:
    runs = pd.read_csv(base_sweep / RUNS_CSV)
    assert len(runs) == 12
    assert (runs["status"] == "ok").all()
    keys = set(zip(runs["case"], runs["seed"], runs["offset_shift_s"], strict=True))
    assert keys == {(c, s, sh) for c in ("eco-cruise", "v2i") for s in (5, 6, 7) for sh in (0.0, 30.0)}
    assert runs["demand_veh_per_hour"].isna().all() and runs["erratic_share"].isna().all()
    assert (runs["backend"] == "kinematic").all()
    assert runs["fuel_g"].between(200, 800).all()
    png = (base_sweep / "distributions.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 10_000


def test_each_row_is_the_run_of_its_key(base_sweep: Path) -> None:
    """The row of (v2i, seed 6, shift 30 s) is exactly what run_case gives on the shifted scenario."""
    runs = pd.read_csv(base_sweep / RUNS_CSV)
    row = runs[(runs["case"] == "v2i") & (runs["seed"] == 6) & (runs["offset_shift_s"] == 30.0)].iloc[0]
    shifted = vary_scenario(load_scenario("arlington"), offset_shift_s=30.0)
    summary = run_case(shifted, get_case("v2i"), backend="kinematic", seed=6).summary
    for key in ("fuel_g", "travel_time_s", "stops", "distance_m"):
        assert row[key] == pytest.approx(summary[key], abs=1e-9), key


def test_the_offset_shift_changes_the_drive(base_sweep: Path) -> None:
    """Shifting every signal by 30 s changes when case 1 waits at its lights: its travel time differs."""
    runs = pd.read_csv(base_sweep / RUNS_CSV)
    case1 = runs[runs["case"] == "eco-cruise"].groupby("offset_shift_s")["travel_time_s"].mean()
    assert abs(case1[30.0] - case1[0.0]) > 1.0


def test_stats_per_case_and_shift_with_the_paired_reduction(base_sweep: Path) -> None:
    runs = pd.read_csv(base_sweep / RUNS_CSV)
    stats = pd.read_csv(base_sweep / "stats.csv")
    for shift in (0.0, 30.0):
        at = stats[stats["offset_shift_s"] == shift]
        fuel = at[(at["case"] == "v2i") & (at["quantity"] == "fuel_g")].iloc[0]
        v2i = runs[(runs["case"] == "v2i") & (runs["offset_shift_s"] == shift)].set_index("seed")["fuel_g"]
        c1 = runs[(runs["case"] == "eco-cruise") & (runs["offset_shift_s"] == shift)].set_index("seed")[
            "fuel_g"
        ]
        assert fuel["n"] == 3 and fuel["mean"] == pytest.approx(v2i.mean())
        red = at[(at["case"] == "v2i") & (at["reference"] == "eco-cruise")]
        red = red[red["quantity"] == "fuel_reduction_pct"].iloc[0]
        assert red["mean"] == pytest.approx((100 * (c1 - v2i) / c1).mean())
        assert red["mean"] > 0  # V2I saves fuel against stopping at every light (the paper: 3.46 %)


def test_resume_redoes_only_the_missing_runs(
    base_sweep: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    shutil.copytree(base_sweep, out)
    lines = (out / RUNS_CSV).read_text(encoding="utf-8").splitlines(keepends=True)
    half = lines[10][: len(lines[10]) // 2]
    (out / RUNS_CSV).write_text("".join(lines[:10]) + half, encoding="utf-8")  # header, 9 rows, half a row
    (out / "stats.csv").unlink()

    rc, text = _sweep(out, capsys)
    assert rc == 0
    assert "12 runs, 9 already done, 3 ok, 0 failed" in text
    pd.testing.assert_frame_equal(_results(out / RUNS_CSV), _results(base_sweep / RUNS_CSV))
    stats_cols = ["case", "reference", "offset_shift_s", "quantity", "n", "mean"]
    pd.testing.assert_frame_equal(
        pd.read_csv(out / "stats.csv")[stats_cols], pd.read_csv(base_sweep / "stats.csv")[stats_cols]
    )

    rc, text = _sweep(out, capsys)  # nothing left to do
    assert rc == 0 and "12 runs, 12 already done, 0 ok, 0 failed" in text
    assert len(pd.read_csv(out / RUNS_CSV)) == 12


def test_a_folder_of_another_backend_is_not_resumed(base_sweep: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    shutil.copytree(base_sweep, out)
    spec = SweepSpec(load_scenario("arlington"), ("eco-cruise",), (5,), backend="sumo")
    with pytest.raises(UsageError, match="backend 'kinematic' -> 'sumo'"):
        run_sweep(spec, out, progress=False)


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--offset-shift", "30:0:10"),
        ("--offset-shift", "0:30:0"),
        ("--erratic", "0:1.5:0.5"),
        ("--demand", "lots"),
        ("--cases", "eco-crusie"),
        ("--seeds", "0"),
    ],
)
def test_bad_arguments_are_refused(flag: str, value: str) -> None:
    argv = [
        "arlington",
        "--cases",
        "v2i",
        "--seeds",
        "2",
        "--out",
        "x",
        "--backend",
        "kinematic",
        flag,
        value,
    ]
    with pytest.raises(argparse.ArgumentError):
        _parse(argv)


def test_traffic_cases_are_refused_on_the_kinematic_backend(tmp_path: Path) -> None:
    args = _parse(
        [
            "arlington",
            "--cases",
            "acc",
            "--seeds",
            "2",
            "--out",
            str(tmp_path / "o"),
            "--backend",
            "kinematic",
        ]
    )
    with pytest.raises(UsageError, match="kinematic backend does not simulate"):
        args.func(args)
    assert not (tmp_path / "o" / RUNS_CSV).exists()


def test_the_demand_level_sets_the_traffic_and_scales_cross_traffic() -> None:
    sc = load_scenario("arlington")
    assert sc.traffic is not None
    ratio = sc.traffic.cross_veh_per_hour / sc.traffic.arterial_veh_per_hour
    doubled = vary_scenario(sc, demand_veh_per_hour=1200.0, erratic_share=0.5)
    assert doubled.traffic is not None
    assert doubled.traffic.arterial_veh_per_hour == 1200.0
    assert doubled.traffic.cross_veh_per_hour == pytest.approx(1200.0 * ratio)
    assert doubled.traffic.erratic_share == 0.5
    kept = vary_scenario(sc, demand_veh_per_hour=1200.0, scale_cross_traffic=False)
    assert kept.traffic is not None and kept.traffic.cross_veh_per_hour == sc.traffic.cross_veh_per_hour
    shifted = vary_scenario(sc, offset_shift_s=-50.0)
    for before, after in zip(sc.route.signals, shifted.route.signals, strict=True):
        assert after.offset_s == pytest.approx((before.offset_s - 50.0) % before.cycle_s)
        assert 0.0 <= after.offset_s < after.cycle_s
