"""Scenario files: every malformed file is rejected with file, key and reason; the built-in Arlington Route
matches the paper's published characteristics; the fingerprint is stable and content-sensitive."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import ValidationError

from ecodrive import scenario as scenario_module
from ecodrive.errors import ScenarioError
from ecodrive.scenario import (
    MIN_INTERSECTION_SPACING_M,
    Scenario,
    TrafficSpec,
    builtin_scenarios,
    load_scenario,
    scenario_from_dict,
)
from ecodrive.units import MPH_TO_MPS
from ecodrive.vehicle.fuel import FUEL_MODELS
from ecodrive.vehicle.params import PRESETS, VehicleParams

DATA = Path(__file__).parent / "data"
DOCS = Path(__file__).parent.parent / "docs" / "scenarios.md"
BAD = sorted((DATA / "bad_scenarios").glob("*.toml"))
GOOD_MINIMAL = DATA / "good" / "minimal.toml"

GAPS: dict[str, str] = {}
"""Bad files that load_scenario would accept (known validation gaps): each is xfail(strict) on "DID NOT RAISE"."""


def _expectation(path: Path) -> tuple[str, str]:
    """Parse the first line ``# expect: <key> | <substring of the reason>`` of a bad scenario file."""
    first = path.read_bytes().split(b"\n", 1)[0].decode("ascii")
    assert first.startswith("# expect:"), f"{path.name}: first line must be '# expect: <key> | <reason>'"
    key, sep, reason = first.removeprefix("# expect:").partition("|")
    assert sep and key.strip() and reason.strip(), f"{path.name}: malformed expectation {first!r}"
    return key.strip(), reason.strip()


def _bad_params() -> list[object]:
    params: list[object] = []
    for path in BAD:
        marks = []
        if path.name in GAPS:
            marks.append(pytest.mark.xfail(strict=True, raises=pytest.fail.Exception, reason=GAPS[path.name]))
        params.append(pytest.param(path, id=path.stem, marks=marks))
    return params


def test_bad_scenario_folder_is_well_stocked() -> None:
    assert len(BAD) - len(GAPS) >= 24
    assert set(GAPS) <= {p.name for p in BAD}


@pytest.mark.parametrize("path", _bad_params())
def test_bad_scenario_is_rejected_with_file_key_and_reason(path: Path) -> None:
    key, reason = _expectation(path)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    message = str(err)
    assert err.file == str(path)
    assert message.startswith(f"{path}: "), message
    assert err.key == key, f"key {err.key!r} != expected {key!r} ({message})"
    assert reason in err.reason, f"reason {err.reason!r} lacks {reason!r}"
    assert key in message and reason in message


def test_minimal_good_file_loads_with_its_values() -> None:
    sc = load_scenario(GOOD_MINIMAL)
    assert sc.name == "minimal"
    assert sc.source == str(GOOD_MINIMAL)
    assert sc.length_m == pytest.approx(1000.0)
    seg0, seg1 = sc.route.segments
    assert seg0.speed_limit_mps == pytest.approx(35 * 0.44704)
    assert seg1.speed_limit_mps == pytest.approx(50 / 3.6)
    assert sc.route.signals[0].offset_s == 10.0
    assert sc.signal_ids() == ["tl1"] and sc.stop_sign_ids() == ["stop1"]
    assert sc.traffic is not None and sc.traffic.seed == 7
    assert sc.ego.lane_index == 1
    assert sc.vehicle.preset == "midsize_sedan" and sc.vehicle.model_extra == {"mass_kg": 1700.0}
    assert sc.controller.fuel_model == "willans" and sc.controller.ds_m == 5.0


def test_defaults_fill_optional_tables() -> None:
    sc = scenario_from_dict(
        {
            "name": "bare",
            "route": {"lanes_per_direction": 1, "segments": [{"length_m": 300.0, "speed_limit_kmh": 50}]},
        }
    )
    assert sc.traffic is None
    assert sc.route.signals == () and sc.route.stop_signs == ()
    assert sc.route.start_elevation_m == 0.0 and sc.route.segments[0].end_elevation_m is None
    assert (sc.ego.depart_s, sc.ego.stop_sign_wait_s, sc.ego.lane_index) == (0.0, 5.0, 0)
    assert sc.vehicle.preset == "midsize_sedan"
    assert sc.controller.fuel_model == "paper" and sc.controller.ds_m == 2.0


def test_missing_file_and_unknown_builtin_name_the_builtins(tmp_path: Path) -> None:
    for name in (tmp_path / "nowhere.toml", "arlingtn"):
        with pytest.raises(ScenarioError) as info:
            load_scenario(name)
        assert info.value.key == "(file)"
        assert "arlington" in info.value.reason
        assert str(name) in str(info.value)


def test_non_table_input_is_rejected() -> None:
    with pytest.raises(ScenarioError, match=r"\(top level\): must be a table"):
        scenario_from_dict(["name", "x"], "list.toml")  # type: ignore[arg-type]


def test_scenario_is_frozen() -> None:
    sc = load_scenario("arlington")
    with pytest.raises(ValidationError):
        sc.name = "other"  # type: ignore[misc]
    with pytest.raises(ValidationError):
        sc.route.signals[0].green_s = 1.0  # type: ignore[misc]


# --- the built-in Arlington Route --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def arlington() -> Scenario:
    return load_scenario("arlington")


def test_arlington_is_builtin() -> None:
    assert "arlington" in builtin_scenarios()


def test_arlington_matches_the_papers_published_characteristics(arlington: Scenario) -> None:
    # Section 4 of the paper: 6,873 m, five traffic lights and one STOP sign.
    assert arlington.length_m == pytest.approx(6873.0, abs=1e-9)
    assert len(arlington.route.signals) == 5
    assert len(arlington.route.stop_signs) == 1
    assert arlington.route.lanes_per_direction == 2
    assert arlington.ego.stop_sign_wait_s == 5.0  # the paper's 5 s wait at the STOP sign


def test_arlington_speed_zones_are_25_to_45_mph(arlington: Scenario) -> None:
    limits_mph = [seg.speed_limit_mps / MPH_TO_MPS for seg in arlington.route.segments]
    assert min(limits_mph) == pytest.approx(25.0) and max(limits_mph) == pytest.approx(45.0)
    zones = 1 + sum(1 for a, b in itertools.pairwise(limits_mph) if abs(a - b) > 1e-9)
    assert zones >= 3
    assert len({round(v) for v in limits_mph}) >= 3


def test_arlington_grades_are_hilly_but_within_4_percent(arlington: Scenario) -> None:
    elev = arlington.route.start_elevation_m
    grades = []
    for seg in arlington.route.segments:
        end = elev if seg.end_elevation_m is None else seg.end_elevation_m
        grades.append((end - elev) / seg.length_m)
        elev = end
    assert max(abs(g) for g in grades) <= 0.041
    assert max(grades) >= 0.02 and min(grades) <= -0.02  # a real climb and a real descent


def test_arlington_signal_timing_is_plausible(arlington: Scenario) -> None:
    sigs = arlington.route.signals
    assert all(60.0 <= s.cycle_s <= 120.0 for s in sigs)
    assert all(s.green_s + s.yellow_s < s.cycle_s and 3.0 <= s.yellow_s <= 6.0 for s in sigs)
    assert any(s.offset_s > 0 for s in sigs)
    assert len(set(arlington.signal_ids())) == 5
    positions = sorted([s.position_m for s in sigs] + [s.position_m for s in arlington.route.stop_signs])
    assert positions[0] > 0 and positions[-1] < arlington.length_m
    assert min(b - a for a, b in itertools.pairwise(positions)) >= MIN_INTERSECTION_SPACING_M


def test_arlington_has_traffic(arlington: Scenario) -> None:
    assert arlington.traffic is not None
    assert arlington.traffic.arterial_veh_per_hour > 0
    assert 0 < arlington.traffic.erratic_share < 1


def test_arlington_says_it_is_a_reconstruction(arlington: Scenario) -> None:
    assert "reconstruct" in arlington.description.lower()


# --- fingerprint -------------------------------------------------------------------------------------------


def test_fingerprint_is_stable_across_loads_and_processes(arlington: Scenario) -> None:
    fp = arlington.fingerprint()
    assert len(fp) == 16 and all(c in "0123456789abcdef" for c in fp)
    assert load_scenario("arlington").fingerprint() == fp
    code = "from ecodrive.scenario import load_scenario; print(load_scenario('arlington').fingerprint())"
    other = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONHASHSEED": "123"},
    )
    assert other.stdout.strip() == fp


def test_fingerprint_ignores_source_comments_and_layout(tmp_path: Path, arlington: Scenario) -> None:
    from importlib import resources

    text = (resources.files("ecodrive") / "scenarios" / "arlington.toml").read_text(encoding="utf-8")
    stripped = "\n".join(
        line.split("#", 1)[0].rstrip() for line in text.splitlines() if not line.startswith("#")
    )
    copy = tmp_path / "copy.toml"
    copy.write_text(stripped, encoding="utf-8")
    again = load_scenario(copy)
    assert again.source != arlington.source
    assert again.fingerprint() == arlington.fingerprint()


def test_fingerprint_changes_with_content(arlington: Scenario) -> None:
    base = arlington.model_dump(mode="python")
    fp = arlington.fingerprint()

    def changed(edit: object) -> str:
        data = arlington.model_dump(mode="python")
        edit(data)  # type: ignore[operator]
        return scenario_from_dict(data).fingerprint()

    variants = {
        "offset": changed(lambda d: d["route"]["signals"][2].update(offset_s=36.0)),
        "seed": changed(lambda d: d["traffic"].update(seed=43)),
        "length": changed(lambda d: d["route"]["segments"][-1].update(length_m=474.0)),
        "fuel model": changed(lambda d: d["controller"].update(fuel_model="willans")),
        "vehicle override": changed(lambda d: d["vehicle"].update(mass_kg=1601.0)),
    }
    assert all(v != fp for v in variants.values()), variants
    assert len(set(variants.values())) == len(variants)
    assert arlington.with_traffic(None).fingerprint() != fp
    assert arlington.with_traffic(TrafficSpec(arterial_veh_per_hour=600.0, seed=1)).fingerprint() != fp
    assert scenario_from_dict(base).fingerprint() == fp
    assert math.isclose(scenario_from_dict(base).length_m, 6873.0)


def test_fingerprint_ignores_written_out_defaults_and_number_style() -> None:
    seg = {"length_m": 300, "speed_limit_mph": 35}
    short = scenario_from_dict({"name": "x", "route": {"lanes_per_direction": 1, "segments": [seg]}})
    spelled_out = scenario_from_dict(
        {
            "name": "x",
            "route": {
                "lanes_per_direction": 1,
                "start_elevation_m": 0.0,
                "segments": [{"length_m": 300.0, "speed_limit_mph": 35.0}],
            },
            "ego": {"depart_s": 0.0, "stop_sign_wait_s": 5.0},
            "controller": {"fuel_model": "paper"},
        }
    )
    assert short.fingerprint() == spelled_out.fingerprint()


# --- docs/scenarios.md -------------------------------------------------------------------------------------


def test_every_scenario_key_is_documented() -> None:
    text = DOCS.read_text(encoding="utf-8")
    models = [
        scenario_module.Scenario,
        scenario_module.RouteSpec,
        scenario_module.SegmentSpec,
        scenario_module.SignalSpec,
        scenario_module.StopSignSpec,
        scenario_module.TrafficSpec,
        scenario_module.EgoSpec,
        scenario_module.VehicleSpec,
        scenario_module.ControllerSpec,
    ]
    keys = {k for m in models for k in m.model_fields if k != "source"}
    keys |= {f for f in VehicleParams.__dataclass_fields__ if f != "name"}
    keys |= set(FUEL_MODELS) | set(PRESETS)
    missing = sorted(
        k for k in keys if f"`{k}`" not in text and f"[{k}]" not in text and f"route.{k}" not in text
    )
    assert not missing, f"docs/scenarios.md does not document {missing}"


def test_docs_state_that_arlington_is_a_reconstruction() -> None:
    text = DOCS.read_text(encoding="utf-8")
    assert "reconstruction" in text and "not the original network" in text
    assert "6,873 m" in text and "five traffic lights and one STOP sign" in text
