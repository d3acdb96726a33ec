"""Inputs that pass the schema but would exhaust the parser or the memory are refused up front: one line naming
the key or argument, exit 2, nothing written (no RecursionError, no numpy allocation of gigabytes)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ecodrive.errors import ProblemTooLarge, ScenarioError
from ecodrive.optimize import DPConfig, build_problem
from ecodrive.optimize.config import MAX_DP_STATES
from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.vehicle.fuel import get_fuel_model
from ecodrive.vehicle.params import get_preset


def _cli(*args: str, out: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ecodrive", *args, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )


def _one_line_exit_2(proc: subprocess.CompletedProcess[str], out: Path, *needles: str) -> None:
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1, proc.stderr[-2000:]
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert not out.exists() or not any(out.iterdir())


def test_a_deeply_nested_toml_is_a_scenario_error(tmp_path: Path) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 2000 + "]" * 2000 + "\n")
    with pytest.raises(ScenarioError, match="nested too deep"):
        load_scenario(deep)
    out = tmp_path / "out"
    _one_line_exit_2(_cli("eco-cruise", str(deep), out=out), out, "nested too deep")


@pytest.mark.parametrize(
    ("ds_m", "dv_mps"), [(1e-6, 0.1), (2.0, 1e-9)], ids=["tiny-stages", "tiny-speed-steps"]
)
def test_a_dp_grid_too_large_is_refused_before_allocating(ds_m: float, dv_mps: float) -> None:
    sc = load_scenario("arlington")
    car = get_preset("midsize_sedan")
    with pytest.raises(ProblemTooLarge, match=f"more than {MAX_DP_STATES:,}"):
        build_problem(
            Route.from_scenario(sc), car, get_fuel_model("paper", car), DPConfig(ds_m=ds_m, dv_mps=dv_mps)
        )


def test_a_very_long_route_is_refused_before_allocating() -> None:
    car = get_preset("midsize_sedan")
    route = Route.from_arrays("long", [1e8], [20.0])  # 100,000 km
    with pytest.raises(ProblemTooLarge, match="raise ds_m or dv_mps"):
        build_problem(route, car, get_fuel_model("paper", car), DPConfig())


@pytest.mark.parametrize(
    ("flags", "needles"),
    [
        (("--ds", "1e-6"), ("states", "raise ds_m or dv_mps")),
        (("--dv", "1e-9"), ("states", "raise ds_m or dv_mps")),
        (("--dv", "1e6"), ("--dv", "less than or equal to 2")),
        (("--ds", "60"), ("--ds", "less than or equal to 50")),
    ],
)
def test_the_cli_grid_arguments_keep_the_scenarios_bounds(
    flags: tuple[str, str], needles: tuple[str, ...], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    _one_line_exit_2(_cli("eco-cruise", "arlington", *flags, out=out), out, *needles)


def test_a_scenario_grid_too_large_fails_on_one_line(tmp_path: Path) -> None:
    from importlib.resources import files

    text = (files("ecodrive") / "scenarios" / "arlington.toml").read_text()
    sc = tmp_path / "fine.toml"
    sc.write_text(text + "\n[controller]\nds_m = 1e-6\n")
    out = tmp_path / "out"
    _one_line_exit_2(_cli("eco-cruise", str(sc), out=out), out, "ds_m = 1e-06")
