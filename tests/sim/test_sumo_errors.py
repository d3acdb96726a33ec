"""Every SUMO failure surfaces as a SimulationError a user can act on; close() is idempotent."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from ecodrive.errors import SimulationError
from ecodrive.route import Route
from ecodrive.scenario import Scenario, scenario_from_dict
from ecodrive.sim.backend import EgoControl, RunSpec
from ecodrive.sim.sumo import BIN_DIR_ENV, SumoBackend, build_network, find_binary
from ecodrive.vehicle.params import get_preset

pytestmark = pytest.mark.sumo

TINY = {
    "name": "tiny",
    "route": {
        "lanes_per_direction": 1,
        "segments": [{"length_m": 300.0, "speed_limit_mph": 30}],
        "signals": [{"position_m": 150.0, "cycle_s": 40.0, "green_s": 20.0, "yellow_s": 3.0}],
    },
    "ego": {"depart_s": 1.0},
}


def _spec(work: Path, sc: Scenario | None = None, **kw: Any) -> RunSpec:
    sc = sc or scenario_from_dict(TINY)
    base: dict[str, Any] = {"seed": 1, "with_traffic": False, "work_dir": work}
    return RunSpec(
        scenario=sc, route=Route.from_scenario(sc), vehicle=get_preset("midsize_sedan"), **(base | kw)
    )


def test_missing_sumo_installation_is_reported_with_the_variable_to_fix(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(BIN_DIR_ENV, str(tmp_path / "no-such-folder"))
    with pytest.raises(SimulationError, match=BIN_DIR_ENV) as err:
        SumoBackend().start(_spec(tmp_path / "work"))
    assert "not found" in str(err.value)
    with pytest.raises(SimulationError, match="netconvert"):
        build_network(scenario_from_dict(TINY), tmp_path / "work")


def test_failing_netconvert_is_reported_with_its_output(tmp_path: Path) -> None:
    fake = tmp_path / "bin"
    fake.mkdir()
    for name in ("sumo", "netconvert"):
        script = fake / name
        script.write_text("#!/bin/sh\necho 'Error: the disk is on fire' >&2\nexit 3\n")
        script.chmod(0o755)
    with pytest.raises(SimulationError) as err:
        SumoBackend(bin_dir=fake).start(_spec(tmp_path / "work"))
    message = str(err.value)
    assert "netconvert failed with exit code 3" in message and "the disk is on fire" in message
    assert not any((tmp_path / "work").glob("*/network.json"))  # nothing half-built is left in the cache


def test_corrupt_cached_network_is_reported_and_the_next_run_works(tmp_path: Path) -> None:
    spec = _spec(tmp_path)
    net = build_network(spec.scenario, tmp_path)
    good = net.net_file.read_text()
    net.net_file.write_text("<net><edge id='broken'")
    backend = SumoBackend()
    with pytest.raises(SimulationError, match="checking the SUMO inputs: sumo failed") as err:
        backend.start(spec)
    assert str(net.folder) in str(err.value)
    net.net_file.write_text(good)
    backend.start(spec)  # libsumo was never started on the broken file: still usable
    try:
        backend.advance()
        assert backend.read().t_s == pytest.approx(0.1)
    finally:
        backend.close()


def test_unknown_car_following_model_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(SimulationError, match=r"unknown SUMO car-following model 'CAC'.*CACC"):
        SumoBackend().start(_spec(tmp_path, ego_driver="sumo", ego_car_follow_model="CAC"))


def test_calls_outside_a_run_fail_clearly_and_close_is_idempotent(tmp_path: Path) -> None:
    backend = SumoBackend()
    backend.close()
    with pytest.raises(SimulationError, match="start"):
        backend.read()
    with pytest.raises(SimulationError, match="start"):
        backend.advance()
    backend.start(_spec(tmp_path))
    backend.advance()
    backend.close()
    backend.close()
    with pytest.raises(SimulationError, match="not running"):
        backend.advance()


def test_one_libsumo_simulation_per_process(tmp_path: Path) -> None:
    first, second = SumoBackend(), SumoBackend()
    first.start(_spec(tmp_path))
    try:
        with pytest.raises(SimulationError, match="one per process"):
            second.start(_spec(tmp_path))
        first.advance()  # the first run is untouched
    finally:
        first.close()
        second.close()


def test_non_finite_speed_command_is_refused(tmp_path: Path) -> None:
    backend = SumoBackend()
    backend.start(_spec(tmp_path))
    try:
        while not backend.read().entered:
            backend.advance()
        with pytest.raises(SimulationError, match="not a finite number"):
            backend.apply(EgoControl(speed_mps=float("nan"), accel_mps2=0.0))
    finally:
        backend.close()


def test_traci_connection_dropping_is_a_simulation_error(tmp_path: Path) -> None:
    backend = SumoBackend(use_traci=True)
    backend.start(_spec(tmp_path, max_time_s=60.0))
    try:
        for _ in range(30):
            backend.apply(EgoControl(speed_mps=5.0, accel_mps2=0.0))
            backend.advance()
        view = backend.read()
        assert view.entered and view.signals and view.signals[0].signal_id == "tl1"
        backend._conn._process.kill()  # SUMO crashes
        backend._conn._process.wait()
        with pytest.raises(SimulationError, match="SUMO failed"):
            for _ in range(5):
                backend.advance()
    finally:
        backend.close()
        backend.close()


def test_binary_lookup_prefers_the_explicit_folder(tmp_path: Path) -> None:
    real = find_binary("sumo")
    assert real.is_file() and os.access(real, os.X_OK)
    (tmp_path / "sumo").symlink_to(real)
    assert find_binary("sumo", tmp_path) == tmp_path / "sumo"
    with pytest.raises(SimulationError, match="sumo-gui"):
        find_binary("sumo-gui", tmp_path)
