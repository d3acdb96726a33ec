"""Reproduce the paper's study (section 5, Table 1, Figures 8 and 11-14) and the comparisons around it.

The five cases of the paper run as the paper ran them: cases 1 and 2 without traffic, cases 3-5 on identical
traffic (one seed: the same vehicles enter at the same times in each). Extra rows: SUMO's own driver (``human``),
SUMO's GLOSA device at ranges of 100, 300 and 500 m (the peers of case 2), SUMO's CACC car-following model (the
peer of case 4) and Eco-CACC with Lane Change (Figure 7's full controller). Every row is one of the engine's
tasks (:func:`study_tasks`) and runs in its own process through :func:`ecodrive.experiments.engine.execute`
(libsumo holds one simulation per process).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ecodrive.atomic import atomic_open, write_json, write_text
from ecodrive.cases import DEFAULT_REFERENCE, GlosaOptions, get_case
from ecodrive.errors import SimulationError
from ecodrive.experiments.engine import execute
from ecodrive.experiments.tasks import RunTask, Variations, make_task
from ecodrive.route import Route
from ecodrive.scenario import Scenario
from ecodrive.sim.runner import RunResult

PAPER_TABLE1_G: dict[int, float] = {1: 395.85, 2: 382.17, 3: 454.20, 4: 447.37, 5: 425.12}
"""The paper's Table 1: total fuel of the ego per case [g]."""
PAPER_REDUCTION_PCT: dict[int, float] = {1: 12.85, 2: 15.86, 4: 1.51, 5: 6.41}
"""The paper's Table 1: % fuel reduction with respect to case 3."""
REFERENCE_CASE_NUMBER: int | None = get_case(DEFAULT_REFERENCE).number
"""Table 1's reductions are with respect to the paper's case 3 (ACC, :data:`ecodrive.cases.DEFAULT_REFERENCE`)."""


@dataclass(frozen=True)
class StudyRow:
    """One row of the study: a case, possibly with options (GLOSA range)."""

    label: str
    """Row label, e.g. ``"v2i"`` or ``"sumo-glosa 500 m"``."""
    case: str
    """Case name."""
    glosa_range_m: float | None = None


STUDY_ROWS: tuple[StudyRow, ...] = (
    StudyRow("eco-cruise", "eco-cruise"),
    StudyRow("v2i", "v2i"),
    StudyRow("acc", "acc"),
    StudyRow("cacc", "cacc"),
    StudyRow("eco-cacc", "eco-cacc"),
    StudyRow("human", "human"),
    StudyRow("sumo-glosa 100 m", "sumo-glosa", 100.0),
    StudyRow("sumo-glosa 300 m", "sumo-glosa", 300.0),
    StudyRow("sumo-glosa 500 m", "sumo-glosa", 500.0),
    StudyRow("sumo-cacc", "sumo-cacc"),
    StudyRow("eco-cacc-lc", "eco-cacc-lc"),
)
"""Every row ``ecodrive reproduce`` runs, in Table 1's order then the extra rows."""


def study_tasks(
    scenario: Scenario,
    *,
    seed: int | None = None,
    rows: Sequence[StudyRow] = STUDY_ROWS,
    no_traffic_backend: str = "sumo",
) -> list[RunTask]:
    """The engine's task of every row (tagged with the row's label; whole results kept for the figures).

    The ecodrive cases without traffic (cases 1 and 2) run on ``no_traffic_backend``, every other row on SUMO;
    ``seed`` defaults to the scenario's (:meth:`ecodrive.scenario.Scenario.default_seed`).
    """
    run_seed = seed if seed is not None else scenario.default_seed()
    tasks = []
    for row in rows:
        case = get_case(row.case)
        glosa = GlosaOptions(range_m=row.glosa_range_m) if row.glosa_range_m is not None else None
        backend = no_traffic_backend if not case.with_traffic and case.driver == "ecodrive" else "sumo"
        tasks.append(
            make_task(
                scenario,
                row.case,
                run_seed,
                backend,
                Variations(glosa=glosa),
                tag=row.label,
                keep_result=True,
            )
        )
    return tasks


def run_study(
    scenario: Scenario,
    *,
    seed: int | None = None,
    rows: Sequence[StudyRow] = STUDY_ROWS,
    workers: int = 2,
    no_traffic_backend: str = "sumo",
    scheduler: str | None = None,
    progress: bool = False,
) -> dict[str, RunResult]:
    """Run every row (:func:`study_tasks`, each in its own process) and return the results by row label, in
    ``rows`` order.

    ``no_traffic_backend`` runs the ecodrive cases without traffic (cases 1 and 2) on ``"sumo"`` (default: with
    the HBEFA4 cross-check) or ``"kinematic"``. Every row runs; then :class:`SimulationError` names every row
    that failed.
    """
    tasks = study_tasks(scenario, seed=seed, rows=rows, no_traffic_backend=no_traffic_backend)
    ran = execute(
        tasks,
        workers=max(1, workers),
        scheduler=scheduler,
        description=f"study {scenario.name}",
        progress=progress,
    )
    errors = {t.tag: o.error for t, o in zip(tasks, ran.outcomes, strict=True) if not o.ok}
    if errors:
        detail = "; ".join(f"{k}: {v}" for k, v in errors.items())
        raise SimulationError(f"{len(errors)} of {len(rows)} study runs failed: {detail}")
    return {t.tag: o.result for t, o in zip(tasks, ran.outcomes, strict=True) if o.result is not None}


def table1(results: dict[str, RunResult], scenario_name: str) -> pd.DataFrame:
    """Table 1 (and the extra rows): fuel by both models, % reduction with respect to case 3, time, stops."""
    ref = next(
        (r.summary for r in results.values() if r.summary.get("case_number") == REFERENCE_CASE_NUMBER), None
    )
    rows = []
    for label, res in results.items():
        s = res.summary
        case = get_case(s["case"])
        number = case.number if case.number not in (None, 0) else None

        def red(key: str, s: dict[str, Any] = s) -> float | None:
            if ref is None or s.get(key) is None or ref.get(key) in (None, 0):
                return None
            return round(100.0 * (ref[key] - s[key]) / ref[key], 2)

        rows.append(
            {
                "case_number": number,
                "case": label,
                "scenario_name": case.title + (f" ({label.split(' ', 1)[1]})" if " " in label else ""),
                "scenario": scenario_name,
                "traffic": bool(s.get("with_traffic")),
                "fuel_g": s["fuel_g"],
                "fuel_g_hbefa": s["fuel_g_hbefa"],
                "reduction_vs_case3_pct": red("fuel_g"),
                "reduction_vs_case3_hbefa_pct": red("fuel_g_hbefa"),
                "travel_time_s": s["travel_time_s"],
                "stops": s["stops"],
                "collisions": s["collisions"],
                "red_light_violations": s["red_light_violations"],
                "stop_sign_violations": s["stop_sign_violations"],
                "paper_fuel_g": PAPER_TABLE1_G.get(number) if number else None,
                "paper_reduction_pct": PAPER_REDUCTION_PCT.get(number) if number else None,
            }
        )
    return pd.DataFrame(rows)


def _fmt(x: Any, nd: int = 2) -> str:
    if x is None or (isinstance(x, float) and x != x):
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.{nd}f}"
    return str(x)


def table1_markdown(df: pd.DataFrame, seed: int) -> str:
    """Table 1 as a markdown pipe table (with the paper's values beside ours)."""
    head = (
        "| # | case | simulation scenario | traffic | fuel [g] | fuel HBEFA4 [g] | % reduction wrt case 3 | "
        "% reduction HBEFA4 | travel time [s] | stops | collisions | paper fuel [g] | paper % reduction |"
    )
    lines = [head, "|" + "---|" * 13]
    for r in df.to_dict("records"):
        num = (
            ""
            if r["case_number"] is None or r["case_number"] != r["case_number"]
            else str(int(r["case_number"]))
        )
        red = "-" if r["case_number"] == REFERENCE_CASE_NUMBER else _fmt(r["reduction_vs_case3_pct"])
        red_h = "-" if r["case_number"] == REFERENCE_CASE_NUMBER else _fmt(r["reduction_vs_case3_hbefa_pct"])
        cells = [
            num,
            r["case"],
            r["scenario_name"],
            _fmt(r["traffic"]),
            _fmt(r["fuel_g"]),
            _fmt(r["fuel_g_hbefa"]),
            red,
            red_h,
            _fmt(r["travel_time_s"], 1),
            _fmt(r["stops"]),
            _fmt(r["collisions"]),
            _fmt(r["paper_fuel_g"]),
            _fmt(r["paper_reduction_pct"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        f"Traffic seed {seed}. Fuel by ecodrive's model (the paper's eq. 16) and, as a cross-check, SUMO's "
        "HBEFA4/PC_petrol_Euro-6ab on the same trajectory. The paper's values are for its Vissim network, not this "
        "reconstruction."
    )
    return "\n".join(lines) + "\n"


def print_table(df: pd.DataFrame, title: str) -> None:
    """Print Table 1 to the terminal with rich."""
    from rich.console import Console
    from rich.table import Table

    t = Table(title=title)
    for col in ("#", "case", "fuel [g]", "HBEFA4 [g]", "% vs case 3", "time [s]", "stops", "collisions"):
        t.add_column(col, justify="right" if col not in ("case",) else "left")
    for r in df.to_dict("records"):
        num = (
            ""
            if r["case_number"] is None or r["case_number"] != r["case_number"]
            else str(int(r["case_number"]))
        )
        red = "-" if r["case_number"] == REFERENCE_CASE_NUMBER else _fmt(r["reduction_vs_case3_pct"])
        t.add_row(
            num,
            r["case"],
            _fmt(r["fuel_g"]),
            _fmt(r["fuel_g_hbefa"]),
            red,
            _fmt(r["travel_time_s"], 1),
            _fmt(r["stops"]),
            _fmt(r["collisions"]),
        )
    Console().print(t)


def write_study(out: Path, scenario: Scenario, results: dict[str, RunResult], seed: int) -> dict[str, Path]:
    """Write the table, the summaries, the figures and the HTML report into ``out``; return the files."""
    from ecodrive.report.figures import plot_eco_cruise
    from ecodrive.report.html import write_report
    from ecodrive.report.study_figures import plot_car_following, plot_time_space, plot_v2i_comparison
    from ecodrive.sim.runner import eco_cruise_profile
    from ecodrive.vehicle.params import vehicle_from_spec

    out.mkdir(parents=True, exist_ok=True)
    route = Route.from_scenario(scenario)
    df = table1(results, scenario.name)
    files: dict[str, Path] = {}
    with atomic_open(out / "table1.csv") as fh:
        df.to_csv(fh, index=False)
    files["table1.csv"] = out / "table1.csv"
    md = table1_markdown(df, seed)
    files["table1.md"] = write_text(out / "table1.md", md)
    files["summary.json"] = write_json(
        out / "summary.json",
        {"scenario": scenario.name, "seed": seed, "runs": {k: r.summary for k, r in results.items()}},
    )
    for label, r in results.items():
        r.trace.to_csv(out / "traces" / f"{label.replace(' ', '_')}.csv")
    vehicle = vehicle_from_spec(scenario.vehicle.preset, dict(scenario.vehicle.model_extra or {}))
    profile = eco_cruise_profile(scenario, route, vehicle, stop_at_signals=True)
    figures: dict[str, str] = {}
    files["fig08_route.png"] = plot_eco_cruise(
        route, profile, out / "fig08_route.png", title=f"{scenario.name}: Figure 8"
    )
    figures["fig08_route.png"] = (
        "Figure 8: the route (speed limits, signals, STOP sign, elevation) and the Eco-Cruise DP profile."
    )
    tr = {k: r.trace.to_pandas() for k, r in results.items()}
    if "eco-cruise" in tr and "v2i" in tr:
        files["fig11_v2i.png"] = plot_v2i_comparison(
            route,
            tr["eco-cruise"],
            tr["v2i"],
            out / "fig11_v2i.png",
            labels=["case 1: Eco-Cruise only", "case 2: Eco-Cruise + Eco-Stop + PaG"],
            fuel_g=[results["eco-cruise"].summary["fuel_g"], results["v2i"].summary["fuel_g"]],
        )
        figures["fig11_v2i.png"] = (
            "Figure 11: ego speed with Eco-Cruise only (case 1) and with Eco-Stop and PaG (case 2)."
        )
    for fig, label, name in (
        ("fig12_acc.png", "acc", "Figure 12: V2I and ACC (case 3)"),
        ("fig13_cacc.png", "cacc", "Figure 13: V2I and CACC (case 4)"),
        ("fig14_eco_cacc.png", "eco-cacc", "Figure 14: V2I and Eco-CACC (case 5)"),
    ):
        if label in tr:
            files[fig] = plot_car_following(tr[label], out / fig, name, route=route, follow_gap_m=50.0)
            figures[fig] = name + ": ego and lead speed, gap and the active mode against time."
    ts_runs = {k: v for k, v in tr.items() if k in ("eco-cruise", "v2i", "acc", "cacc", "eco-cacc", "human")}
    if ts_runs:
        files["time_space.png"] = plot_time_space(route, ts_runs, out / "time_space.png")
        figures["time_space.png"] = "Time-space diagram of the runs with every signal's phases."
    notes = [
        f"Scenario {scenario.name}: {scenario.description or ''}".strip(),
        f"Traffic seed {seed}; cases 3-5 and the traffic rows see identical traffic (same vehicles, same entry times).",
        "Fuel by ecodrive's model (the paper's eq. 16) and by SUMO's HBEFA4/PC_petrol_Euro-6ab as an independent check.",
        "A single seed is one sample of the traffic: see `ecodrive sweep` for means and 95 % confidence intervals.",
    ]
    files["report.html"] = write_report(
        out,
        md,
        [r.summary for r in results.values()],
        figures,
        notes,
        title=f"ecodrive: the paper's study on {scenario.name}",
    )
    return files


def reproduce(
    scenario: Scenario,
    out: Path,
    *,
    seed: int | None = None,
    workers: int = 2,
    no_traffic_backend: str = "sumo",
    scheduler: str | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Run the study, print Table 1 and write everything into ``out``; return Table 1."""
    run_seed = seed if seed is not None else scenario.default_seed()
    results = run_study(
        scenario,
        seed=run_seed,
        workers=workers,
        no_traffic_backend=no_traffic_backend,
        scheduler=scheduler,
        progress=progress,
    )
    write_study(out, scenario, results, run_seed)
    df = table1(results, scenario.name)
    print_table(df, f"Table 1: {scenario.name}, seed {run_seed}")
    return df
