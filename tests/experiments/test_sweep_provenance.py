"""A sweep only mixes runs of one version of ecodrive's code: a folder of other code is not resumed, and a
worker running other code refuses its runs instead of adding incomparable results."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from ecodrive.errors import UsageError
from ecodrive.experiments import sweep as sweep_mod
from ecodrive.experiments.engine import run_task
from ecodrive.experiments.sweep import RUNS_CSV, SWEEP_JSON, SweepSpec, plan_runs, run_sweep
from ecodrive.provenance import code_fingerprint, fingerprint_tree
from ecodrive.scenario import load_scenario


def _spec() -> SweepSpec:
    return SweepSpec(load_scenario("arlington"), ("eco-cruise",), (5,), backend="kinematic")


def test_the_fingerprint_follows_every_source_change(tmp_path: Path) -> None:
    (tmp_path / "pkg").mkdir()
    mod = tmp_path / "pkg" / "mod.py"
    mod.write_text("X = 1\n")
    (tmp_path / "pkg" / "notes.txt").write_text("not code")
    first = fingerprint_tree(tmp_path)
    (tmp_path / "pkg" / "notes.txt").write_text("still not code")
    assert fingerprint_tree(tmp_path) == first
    mod.write_text("X = 2\n")
    assert fingerprint_tree(tmp_path) != first
    mod.write_text("X = 1\n")
    assert fingerprint_tree(tmp_path) == first
    mod.rename(tmp_path / "pkg" / "other.py")
    assert fingerprint_tree(tmp_path) != first


def test_the_sweep_records_its_code_and_its_workers_share_it(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = run_sweep(_spec(), out, workers=1, progress=False)
    assert result.n_ok == 1
    meta = json.loads((out / SWEEP_JSON).read_text())
    assert meta["code_fingerprint"] == code_fingerprint()
    assert pd.read_csv(out / RUNS_CSV)["status"].tolist() == ["ok"]


def test_a_folder_of_other_code_is_not_resumed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    run_sweep(_spec(), out, workers=1, progress=False)
    before = (out / RUNS_CSV).read_bytes()
    monkeypatch.setattr(sweep_mod, "code_fingerprint", lambda: "0123456789abcdef")
    with pytest.raises(UsageError, match="another version of ecodrive's code"):
        run_sweep(_spec(), out, workers=1, progress=False)
    assert (out / RUNS_CSV).read_bytes() == before  # nothing added, nothing lost


def test_a_worker_with_other_code_refuses_the_run() -> None:
    (task,) = plan_runs(_spec())
    assert task.code_fingerprint == code_fingerprint()
    other = replace(task, code_fingerprint="0123456789abcdef")
    outcome = run_task(other)
    assert outcome.status == "failed"
    assert "not the experiment's (0123456789abcdef)" in outcome.error
    assert outcome.metrics == {}
    assert run_task(task).status == "ok"


def test_a_folder_without_a_code_fingerprint_is_not_resumed(tmp_path: Path) -> None:
    """Runs written before fingerprints were recorded cannot be told apart from runs of other code."""
    out = tmp_path / "out"
    run_sweep(_spec(), out, workers=1, progress=False)
    meta = json.loads((out / SWEEP_JSON).read_text())
    del meta["code_fingerprint"]
    (out / SWEEP_JSON).write_text(json.dumps(meta))
    with pytest.raises(UsageError, match="did not record its code fingerprint"):
        run_sweep(_spec(), out, workers=1, progress=False)
    (out / RUNS_CSV).write_text((out / RUNS_CSV).read_text().splitlines()[0] + "\n")  # header only: no runs
    assert run_sweep(_spec(), out, workers=1, progress=False).n_ok == 1
