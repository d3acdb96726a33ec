"""The experiment engine: the study, a sweep, the fault matrix and the soak plan the same task type and run through
the same executor; a scenario is varied one way, validated, and a bad level is refused before anything runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from ecodrive.errors import ScenarioError, UsageError
from ecodrive.experiments import faults
from ecodrive.experiments.engine import execute
from ecodrive.experiments.faults import get_condition, plan_fault_runs, plan_soak_runs
from ecodrive.experiments.reproduce import StudyRow, study_tasks
from ecodrive.experiments.sweep import SweepSpec, plan_runs
from ecodrive.experiments.tasks import RunTask, Variations, make_task, vary_scenario
from ecodrive.scenario import load_scenario

ARLINGTON = load_scenario("arlington")


def _plans() -> dict[str, list[RunTask]]:
    """One small kinematic plan of every experiment kind (5 runs in all)."""
    return {
        "study": study_tasks(
            ARLINGTON,
            rows=(StudyRow("eco-cruise", "eco-cruise"), StudyRow("v2i", "v2i")),
            no_traffic_backend="kinematic",
        ),
        "sweep": plan_runs(SweepSpec(ARLINGTON, ("v2i",), (5,), backend="kinematic", offset_shift_s=(30.0,))),
        "faults": plan_fault_runs(ARLINGTON, ("v2i",), ("spat-loss-100",), seeds=(1,)),
        "soak": plan_soak_runs(ARLINGTON, ("v2i",), (600.0,), (0.25,), seeds=(2,)),
    }


def test_every_experiment_plans_run_tasks_and_runs_through_the_one_executor() -> None:
    plans = _plans()
    assert {kind: len(tasks) for kind, tasks in plans.items()} == {
        "study": 2,
        "sweep": 1,
        "faults": 1,
        "soak": 1,
    }
    every = [t for tasks in plans.values() for t in tasks]
    assert all(type(t) is RunTask for t in every)
    assert {t.backend for t in every} == {"kinematic"}
    assert [t.tag for t in plans["study"]] == ["eco-cruise", "v2i"] and all(
        t.keep_result for t in plans["study"]
    )
    assert plans["faults"][0].tag == "spat-loss-100"
    assert plans["faults"][0].variations.spat_faults == get_condition("spat-loss-100").spat_faults

    ran = execute(every, workers=2, progress=False)
    assert ran.n_failed == 0, [o.error for o in ran.outcomes]
    out = dict(zip((id(t) for t in every), ran.outcomes, strict=True))
    study = [out[id(t)] for t in plans["study"]]
    assert all(o.result is not None and o.result.summary["fuel_g"] == o.metrics["fuel_g"] for o in study)
    assert all(out[id(t)].result is None for kind in ("sweep", "faults", "soak") for t in plans[kind])
    v2i = study[1].metrics
    # the same case under other variations: shifted signals, no SPaT at all, another seed and traffic level
    shifted = out[id(plans["sweep"][0])].metrics
    assert shifted["fuel_g"] != v2i["fuel_g"] or shifted["travel_time_s"] != v2i["travel_time_s"]
    no_spat = out[id(plans["faults"][0])].metrics
    assert no_spat["spat_untrusted_time_s"] > 0.0 and v2i["spat_untrusted_time_s"] == 0.0
    soak = out[id(plans["soak"][0])].metrics  # v2i runs without traffic: the traffic level changes nothing
    assert soak["fuel_g"] == v2i["fuel_g"] and soak["travel_time_s"] == v2i["travel_time_s"]


def test_the_soak_varies_the_traffic_as_before_but_validated() -> None:
    """The soak's demand and erratic share give the scenario the old unvalidated copy gave (the cross-street flow
    stays the scenario's), now through the scenario's validation."""
    assert ARLINGTON.traffic is not None
    (task,) = plan_soak_runs(ARLINGTON, ("acc",), (1200.0,), (0.5,), seeds=(1,))
    old = ARLINGTON.with_traffic(
        ARLINGTON.traffic.model_copy(update={"arterial_veh_per_hour": 1200.0, "erratic_share": 0.5})
    )
    assert task.scenario == old and task.scenario.fingerprint() == old.fingerprint()
    assert task.backend == "sumo" and task.tag == "nominal"


@pytest.mark.parametrize(
    ("levels", "key"),
    [
        ({"demand_veh_per_hour": 5000.0}, "traffic.arterial_veh_per_hour"),
        ({"demand_veh_per_hour": -100.0}, "traffic.arterial_veh_per_hour"),
        ({"erratic_share": 1.5}, "traffic.erratic_share"),
    ],
)
def test_an_invalid_level_is_refused_with_the_key_and_the_reason(levels: dict[str, float], key: str) -> None:
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        vary_scenario(ARLINGTON, **levels)
    with pytest.raises(UsageError, match=rf"the varied scenario is invalid: .*{key}"):
        make_task(ARLINGTON, "acc", 1, "sumo", Variations(**levels))  # type: ignore[arg-type]


def test_every_planner_refuses_a_bad_level_before_anything_runs() -> None:
    with pytest.raises(
        UsageError, match=r"acc nominal seed=1 demand=5000 erratic=0: the varied scenario is invalid"
    ):
        plan_soak_runs(ARLINGTON, ("acc",), (5000.0,), (0.0,), seeds=(1,))
    with pytest.raises(UsageError, match=r"traffic\.erratic_share"):
        plan_runs(SweepSpec(ARLINGTON, ("acc",), (1,), erratic_share=(2.0,)))
    no_traffic = ARLINGTON.with_traffic(None)
    with pytest.raises(UsageError, match="has no \\[traffic\\] table"):
        vary_scenario(no_traffic, demand_veh_per_hour=600.0)
    with pytest.raises(UsageError, match="unknown backend 'vissim'"):
        make_task(ARLINGTON, "acc", 1, "vissim")


def test_the_fault_matrix_command_refuses_bad_input_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert faults.main(["--out", str(out), "--conditions", "solar-flare"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("ecodrive: error: unknown fault condition 'solar-flare'")
    assert not out.exists()
