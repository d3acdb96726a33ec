"""The golden reference runs: a fixed set of closed-loop runs whose summaries and traces are recorded value for
value in ``golden.json``, so that a restructuring can show it changed no number (and a behaviour change can show
which runs and columns it moved).

Record anew (after an intended change, said in the commit): ``python -m tests.golden.record``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

GOLDEN_FILE = Path(__file__).with_name("golden.json")


@dataclass(frozen=True)
class GoldenRun:
    """One reference run: scenario, case, backend, seed and the faults it runs with."""

    name: str
    case: str
    backend: str
    seed: int | None = None
    spat_faults: dict[str, float] = field(default_factory=dict)
    v2v_channel: dict[str, float] = field(default_factory=dict)
    scenario_fuel_model: str | None = None
    """Price the DP and the modes with this fuel model instead of the scenario's (the paper's)."""


GOLDEN_RUNS: tuple[GoldenRun, ...] = (
    # no traffic, kinematic backend
    GoldenRun("kin-eco-cruise", "eco-cruise", "kinematic"),
    GoldenRun("kin-v2i", "v2i", "kinematic"),
    GoldenRun("kin-v2i-spat-loss", "v2i", "kinematic", spat_faults={"loss_probability": 0.3}),
    GoldenRun("kin-v2i-spat-shift", "v2i", "kinematic", spat_faults={"time_shift_s": 3.0}),
    GoldenRun("kin-v2i-spat-wrong", "v2i", "kinematic", spat_faults={"wrong_state_probability": 0.05}),
    GoldenRun("kin-v2i-spat-stale", "v2i", "kinematic", spat_faults={"staleness_s": 2.0}),
    GoldenRun("kin-v2i-willans", "v2i", "kinematic", scenario_fuel_model="willans"),
    # SUMO, without and with traffic
    GoldenRun("sumo-eco-cruise", "eco-cruise", "sumo"),
    GoldenRun("sumo-v2i", "v2i", "sumo"),
    GoldenRun("sumo-human-42", "human", "sumo", seed=42),
    GoldenRun("sumo-acc-42", "acc", "sumo", seed=42),
    GoldenRun("sumo-cacc-42", "cacc", "sumo", seed=42),
    GoldenRun("sumo-eco-cacc-42", "eco-cacc", "sumo", seed=42),
    GoldenRun("sumo-eco-cacc-lc-43", "eco-cacc-lc", "sumo", seed=43),
    GoldenRun("sumo-eco-cacc-lc-45", "eco-cacc-lc", "sumo", seed=45),
    GoldenRun("sumo-cacc-v2v-loss-44", "cacc", "sumo", seed=44, v2v_channel={"loss_probability": 0.3}),
    GoldenRun("sumo-eco-cacc-v2v-latency-42", "eco-cacc", "sumo", seed=42, v2v_channel={"latency_s": 0.3}),
    GoldenRun("sumo-acc-spat-stale-43", "acc", "sumo", seed=43, spat_faults={"staleness_s": 0.5}),
    GoldenRun("sumo-glosa", "sumo-glosa", "sumo"),
    GoldenRun("sumo-cacc-model-42", "sumo-cacc", "sumo", seed=42),
)


def _execute(run: GoldenRun) -> Any:
    """Run one golden run through ecodrive's public entry point (the one place to adapt to an API change)."""
    from ecodrive.cases import get_case
    from ecodrive.scenario import load_scenario
    from ecodrive.sim.runner import run_case
    from ecodrive.sim.v2x import SpatFaults, V2VChannelParams

    sc = load_scenario("arlington")
    if run.scenario_fuel_model is not None:
        sc = sc.model_copy(
            update={"controller": sc.controller.model_copy(update={"fuel_model": run.scenario_fuel_model})}
        )
    return run_case(
        sc,
        get_case(run.case),
        backend=run.backend,
        seed=run.seed,
        spat_faults=SpatFaults(**run.spat_faults) if run.spat_faults else None,
        v2v_channel=V2VChannelParams(**run.v2v_channel) if run.v2v_channel else None,
    )


def _column_digest(values: np.ndarray) -> str:
    if values.dtype.kind in "fiub":
        data = np.ascontiguousarray(values.astype(np.float64)).tobytes()
    else:
        data = "\x1f".join(map(str, values.tolist())).encode()
    return hashlib.sha256(data).hexdigest()[:20]


def _plain(value: Any) -> Any:
    """A JSON-stable form of a summary value (floats by their exact repr; NaN and inf as strings)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float | np.floating):
        f = float(value)
        return repr(f) if not math.isfinite(f) else f
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def fingerprint(result: Any) -> dict[str, Any]:
    """What is compared value for value: the whole summary, every trace column (a digest of its exact values,
    with the first and last values for a readable diff) and the mode log."""
    df = result.trace.to_pandas()
    columns = {}
    for name in df.columns:
        values = df[name].to_numpy()
        columns[name] = {
            "digest": _column_digest(values),
            "first": _plain(values[0].item() if hasattr(values[0], "item") else values[0]),
            "last": _plain(values[-1].item() if hasattr(values[-1], "item") else values[-1]),
        }
    log = [[e.t_s, e.s_m, e.from_mode, e.to_mode, e.reason] for e in result.mode_log]
    return {
        "summary": _plain(result.summary),
        "rows": len(df),
        "columns": columns,
        "mode_log_digest": hashlib.sha256(json.dumps(log).encode()).hexdigest()[:20],
        "mode_log_length": len(log),
    }


def compute(run: GoldenRun) -> dict[str, Any]:
    """The fingerprint of one golden run, run now."""
    return fingerprint(_execute(run))


def load_golden() -> dict[str, Any]:
    """The recorded fingerprints by run name."""
    return json.loads(GOLDEN_FILE.read_text())


def differences(expected: dict[str, Any], actual: dict[str, Any]) -> list[str]:
    """What differs between two fingerprints, one line each (empty when identical)."""
    out: list[str] = []
    es, as_ = expected["summary"], actual["summary"]
    for key in sorted(set(es) | set(as_)):
        if es.get(key, "<missing>") != as_.get(key, "<missing>"):
            out.append(f"summary[{key}]: {es.get(key, '<missing>')!r} -> {as_.get(key, '<missing>')!r}")
    if expected["rows"] != actual["rows"]:
        out.append(f"trace rows: {expected['rows']} -> {actual['rows']}")
    ec, ac = expected["columns"], actual["columns"]
    for name in sorted(set(ec) | set(ac)):
        if ec.get(name) != ac.get(name):
            out.append(f"trace[{name}]: {ec.get(name)} -> {ac.get(name)}")
    for key in ("mode_log_digest", "mode_log_length"):
        if expected[key] != actual[key]:
            out.append(f"{key}: {expected[key]} -> {actual[key]}")
    return out


def record(runs: tuple[GoldenRun, ...] = GOLDEN_RUNS, progress: Callable[[str], None] = print) -> None:
    """Run every golden run and write ``golden.json``."""
    data = {}
    for run in runs:
        progress(f"recording {run.name}")
        data[run.name] = compute(run)
    GOLDEN_FILE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
