"""The modes' parameters can be set from a scenario (``[controller.modes.NAME]``), checked key by key."""

from __future__ import annotations

import subprocess
import sys
from importlib.resources import files
from pathlib import Path

import pytest

from ecodrive.cases import get_case
from ecodrive.control.modes.registry import ModeSettings, settings_from_overrides
from ecodrive.errors import ScenarioError
from ecodrive.scenario import Scenario, load_scenario
from ecodrive.sim.runner import run_case


def test_overrides_reach_the_mode_parameters_nested_ones_included() -> None:
    s = settings_from_overrides(
        {
            "lane_change": {"min_distance_to_intersection_m": 120, "gap": {"margin_m": 3.5}},
            "cacc": {"time_gap_s": 1.2},
        }
    )
    assert s.lane_change.min_distance_to_intersection_m == 120.0
    assert isinstance(s.lane_change.min_distance_to_intersection_m, float)
    assert s.lane_change.gap.margin_m == 3.5 and s.cacc.time_gap_s == 1.2
    assert s.acc == ModeSettings().acc  # untouched modes keep their defaults
    assert settings_from_overrides({}) == ModeSettings()


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"lane_chnage": {}}, r"controller\.modes\.lane_chnage: unknown key; did you mean 'lane_change'"),
        (
            {"cacc": {"time_gap": 1.0}},
            r"controller\.modes\.cacc\.time_gap: unknown key; did you mean 'time_gap_s'",
        ),
        ({"cacc": {"time_gap_s": "fast"}}, r"controller\.modes\.cacc\.time_gap_s: expected a finite number"),
        ({"cacc": {"time_gap_s": float("nan")}}, r"expected a finite number"),
        ({"cacc": 3}, r"controller\.modes\.cacc: expected a table"),
        (
            {"lane_change": {"max_duration_s": -1.0}},
            r"controller\.modes\.lane_change: max_duration_s must be positive",
        ),
        ({"eco_stop": {"time_weight_g_per_s": 2.0}}, r"set controller\.time_weight_g_per_s instead"),
    ],
)
def test_bad_overrides_are_refused_naming_the_key(overrides: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        settings_from_overrides(overrides)


def _with_modes(sc: Scenario, modes: dict) -> Scenario:
    return sc.model_copy(update={"controller": sc.controller.model_copy(update={"modes": modes})})


def test_a_scenario_override_changes_the_closed_loop() -> None:
    """A Transition State trigger above any speed difference: the ego returns to Eco-Cruise without it."""
    sc = load_scenario("arlington")
    plain = run_case(sc, get_case("v2i"), backend="kinematic").trace.to_pandas()
    never = run_case(
        _with_modes(sc, {"transition": {"trigger_mps": 100.0}}), get_case("v2i"), backend="kinematic"
    )
    assert {"speed-up", "speed-down"} & set(plain["mode"])
    assert not {"speed-up", "speed-down"} & set(never.trace.to_pandas()["mode"])


def test_a_bad_override_fails_the_run_before_it_starts() -> None:
    with pytest.raises(ScenarioError, match=r"controller\.modes\.acc\.gain: unknown key"):
        run_case(
            _with_modes(load_scenario("arlington"), {"acc": {"gain": 1.0}}),
            get_case("v2i"),
            backend="kinematic",
        )


def test_the_cli_reports_a_bad_override_on_one_line_with_exit_2(tmp_path: Path) -> None:
    text = (files("ecodrive") / "scenarios" / "arlington.toml").read_text()
    scenario = tmp_path / "sc.toml"
    scenario.write_text(text + "\n[controller.modes.cacc]\ntime_gap = 1.0\n")
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ecodrive",
            "simulate",
            str(scenario),
            "--case",
            "v2i",
            "--backend",
            "kinematic",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "controller.modes.cacc.time_gap" in lines[0], proc.stderr
    assert not out.exists() or not any(out.iterdir())


def test_an_experiment_refuses_a_bad_override_when_it_plans() -> None:
    from ecodrive.experiments.tasks import make_task

    sc = _with_modes(load_scenario("arlington"), {"lane_change": {"gap": {"margin": 1.0}}})
    with pytest.raises(ScenarioError, match=r"controller\.modes\.lane_change\.gap\.margin: unknown key"):
        make_task(sc, "v2i", 42, "kinematic")
