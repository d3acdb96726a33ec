"""The ``ecodrive`` command: parses arguments, calls the library, maps errors to exit codes.

Exit codes: 0 success, 1 a run failed (``SimulationError``, ``InfeasibleProblem``), 2 bad input (a scenario file or
an argument), 130 interrupted. Errors are printed on one line, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ecodrive.cases import DEFAULT_REFERENCE, GlosaOptions, get_case
from ecodrive.cli.arguments import (
    _arg_type,
    _case_list,
    _out_dir,
    _positive_float,
    _positive_int,
    _seed,
    _workers,
)
from ecodrive.defaults import DEFAULT_SEED
from ecodrive.errors import OneLineParser, UsageError, run_command

if TYPE_CHECKING:
    from ecodrive.scenario import Scenario

_GLOSA = GlosaOptions()
"""The GLOSA device's defaults, for the help texts."""


def _with_grid(sc: Scenario, ds_m: float | None, dv_mps: float | None) -> Scenario:
    """The scenario with ``--ds``/``--dv`` as its DP grid, through the scenario's own bounds (a value the scenario
    file would refuse is refused naming the argument)."""
    from ecodrive.errors import ScenarioError
    from ecodrive.scenario import scenario_from_dict

    for flag, key, value in (("--ds", "ds_m", ds_m), ("--dv", "dv_mps", dv_mps)):
        if value is None:
            continue
        data = sc.model_dump(mode="python", exclude={"source"})
        data["controller"][key] = value
        try:
            sc = scenario_from_dict(data, sc.source)
        except ScenarioError as exc:
            raise UsageError(f"{flag} {value:g}: {exc.reason}") from None
    return sc


def _cmd_eco_cruise(args: argparse.Namespace) -> int:
    from ecodrive.scenario import load_scenario
    from ecodrive.vehicle.fuel import FUEL_MODELS, get_fuel_model

    sc = load_scenario(args.scenario)
    fuel_name = args.fuel_model or sc.controller.fuel_model
    if fuel_name not in FUEL_MODELS:
        raise UsageError(f"unknown fuel model {fuel_name!r} (known: {', '.join(FUEL_MODELS)})")
    from ecodrive.atomic import write_json
    from ecodrive.optimize import DPConfig, solve_eco_cruise
    from ecodrive.report.figures import plot_eco_cruise
    from ecodrive.route import Route
    from ecodrive.vehicle.params import vehicle_from_spec

    route = Route.from_scenario(sc)
    vehicle = vehicle_from_spec(sc.vehicle.preset, dict(sc.vehicle.model_extra or {}))
    sc = _with_grid(sc, args.ds, args.dv)
    cfg = DPConfig.from_controller_spec(sc.controller)
    profile = solve_eco_cruise(route, vehicle, get_fuel_model(fuel_name, vehicle), cfg, stop_at_signals=True)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    profile.to_csv(out / "profile.csv")
    plot_eco_cruise(
        route, profile, out / "eco_cruise.png", title=f"Eco-Cruise on {sc.name} ({fuel_name} model)"
    )
    l100 = profile.fuel_g / vehicle.fuel_density_g_per_l / route.length_m * 1e5
    write_json(
        out / "eco_cruise.json",
        {
            "scenario": sc.name,
            "fuel_model": fuel_name,
            "ds_m": cfg.ds_m,
            "dv_mps": cfg.dv_mps,
            "fuel_g": profile.fuel_g,
            "trip_time_s": profile.trip_time_s,
            "l_per_100km": l100,
        },
    )
    print(
        f"Eco-Cruise on {sc.name}: fuel {profile.fuel_g:.2f} g, trip time {profile.trip_time_s:.1f} s ",
        end="",
    )
    print(f"(without waits), {l100:.2f} L/100 km; wrote {out / 'profile.csv'} and {out / 'eco_cruise.png'}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from ecodrive.cases import GlosaOptions, get_case
    from ecodrive.scenario import load_scenario
    from ecodrive.sim.runner import run_case

    sc = load_scenario(args.scenario)
    case = get_case(args.case)
    glosa = None
    if args.glosa_range is not None or args.glosa_min_speed is not None:
        if case.glosa is None:
            raise UsageError(
                f"--glosa-range/--glosa-min-speed apply to the sumo-glosa case, not {case.name!r}"
            )
        glosa = GlosaOptions(
            range_m=args.glosa_range if args.glosa_range is not None else case.glosa.range_m,
            min_speed_mps=args.glosa_min_speed
            if args.glosa_min_speed is not None
            else case.glosa.min_speed_mps,
        )
    result = run_case(
        sc,
        case,
        backend=args.backend,
        seed=args.seed,
        no_traffic=args.no_traffic,
        gui=args.gui,
        glosa=glosa,
    )
    result.write(args.out)
    result.plot(args.out / "run.png")
    s = result.summary
    hb = f", HBEFA4 {s['fuel_g_hbefa']:.2f} g" if s.get("fuel_g_hbefa") is not None else ""
    print(
        f"{case.name} on {sc.name} ({s['backend']}, seed {s['seed']}): fuel {s['fuel_g']:.2f} g{hb}, "
        f"travel time {s['travel_time_s']:.1f} s, stops {s['stops']}, collisions {s['collisions']}, "
        f"red-light violations {s['red_light_violations']}; wrote {args.out}/summary.json, trajectory.csv "
        "and run.png"
    )
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ecodrive.experiments.reproduce import reproduce
    from ecodrive.scenario import load_scenario

    sc = load_scenario(args.scenario)
    reproduce(
        sc,
        args.out,
        seed=args.seed,
        workers=args.workers,
        no_traffic_backend=args.no_traffic_backend,
        scheduler=args.scheduler,
    )
    print(f"wrote {args.out}/table1.csv, table1.md, summary.json, the figures and report.html")
    return 0


def _cmd_cases(args: argparse.Namespace) -> int:
    from ecodrive.cases import CASES

    for c in CASES.values():
        num = "-" if c.number is None else str(c.number)
        traffic = "traffic" if c.with_traffic else "no traffic"
        print(f"{num:>2}  {c.name:<12} {traffic:<10}  {c.title}")
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from ecodrive.scenario import builtin_scenarios, load_scenario

    for name in builtin_scenarios():
        sc = load_scenario(name)
        print(
            f"{name}: {sc.length_m:.0f} m, {len(sc.route.signals)} signals, {len(sc.route.stop_signs)} STOP signs"
        )
    return 0


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``ecodrive sweep`` to ``parser`` (and set ``func`` to :func:`sweep_command`)."""
    from ecodrive.experiments import tasks as t
    from ecodrive.experiments.engine import default_workers

    def levels(flag: str, bounds: tuple[float, float]) -> Callable[[str], Any]:
        return _arg_type(lambda text: t.parse_range(text, flag, bounds))

    add = parser.add_argument
    add("scenario", help="built-in scenario name (e.g. arlington) or path to a TOML file")
    add(
        "--cases",
        type=_arg_type(_case_list),
        required=True,
        help="case names or numbers, e.g. acc,cacc or 3,4",
    )
    add(
        "--seeds",
        type=_arg_type(_positive_int),
        required=True,
        help="number of traffic seeds per case and level",
    )
    add(
        "--out",
        type=Path,
        required=True,
        help="output folder (runs.csv, stats.csv, distributions.png); resumed",
    )
    add(
        "--workers",
        type=_workers,
        default=None,
        help=f"local worker processes (default: the number of cores, {default_workers()} here)",
    )
    add("--scheduler", default=None, metavar="ADDRESS", help="run on the Dask cluster at ADDRESS")
    add(
        "--demand",
        type=levels("--demand", t.DEMAND_BOUNDS_VEH_PER_HOUR),
        metavar="LO:HI:STEP",
        help="arterial demand levels [veh/h]; cross traffic scales in proportion (see --keep-cross-traffic)",
    )
    add(
        "--offset-shift",
        type=levels("--offset-shift", t.SHIFT_BOUNDS_S),
        metavar="LO:HI:STEP",
        help="shifts added to every signal offset [s] (modulo each cycle); negative: --offset-shift=-30:30:10",
    )
    add("--erratic", type=levels("--erratic", t.ERRATIC_BOUNDS), metavar="LO:HI:STEP", help="erratic shares")
    add("--backend", choices=["sumo", "kinematic"], default="sumo", help="simulation backend")
    add(
        "--seed0",
        type=_seed,
        default=None,
        help=f"first seed (default: the scenario's traffic seed, {DEFAULT_SEED} without)",
    )
    add(
        "--keep-cross-traffic", action="store_true", help="with --demand, keep the cross-street flow as it is"
    )
    add(
        "--reference",
        type=_arg_type(lambda text: get_case(text).name),
        default=DEFAULT_REFERENCE,
        help=f"reference case of the paired fuel reductions (default {DEFAULT_REFERENCE}, the paper's case 3)",
    )
    add("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(func=sweep_command)


def sweep_command(args: argparse.Namespace) -> int:
    """``ecodrive sweep``: run the sweep, print a summary line; 1 if any run failed, else 0.

    Raises ``UsageError``/``ScenarioError`` for bad input (exit code 2).
    """
    from ecodrive.experiments.engine import report_failures
    from ecodrive.experiments.sweep import SweepSpec, run_sweep, sweep_seeds
    from ecodrive.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    spec = SweepSpec(
        scenario=scenario,
        cases=tuple(args.cases),
        seeds=sweep_seeds(scenario, args.seeds, args.seed0),
        backend=args.backend,
        demand_veh_per_hour=args.demand,
        erratic_share=args.erratic,
        offset_shift_s=args.offset_shift,
        scale_cross_traffic=not args.keep_cross_traffic,
    )
    r = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        reference=args.reference,
        progress=not args.no_progress,
    )
    if r.dropped_lines:
        print(
            f"ecodrive sweep: dropped {r.dropped_lines} partial line(s) of {r.runs_csv} (an interrupted sweep); "
            "their runs were redone",
            file=sys.stderr,
        )
    report_failures("ecodrive sweep", r.failures, str(r.runs_csv))
    print(
        f"sweep {spec.scenario.name} ({spec.backend}): {r.n_planned} runs, {r.n_skipped} already done, "
        f"{r.n_ok} ok, {r.n_failed} failed in {r.wall_time_s:.1f} s on {r.where}; "
        f"wrote {r.runs_csv}, {r.stats_csv} and {r.figure_png}"
    )
    return 1 if r.n_failed else 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ecodrive`` command."""
    p = OneLineParser(prog="ecodrive", description="Eco-driving for connected and automated vehicles.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineParser)

    e = sub.add_parser("eco-cruise", help="compute the Eco-Cruise DP speed profile of a scenario")
    e.add_argument("scenario", help="built-in scenario name (e.g. arlington) or path to a TOML file")
    e.add_argument("--out", type=_out_dir, required=True, help="output folder")
    e.add_argument("--ds", type=_positive_float, default=None, help="DP stage length [m]")
    e.add_argument("--dv", type=_positive_float, default=None, help="DP speed resolution [m/s]")
    e.add_argument("--fuel-model", default=None, help="fuel model (paper, willans)")
    e.set_defaults(func=_cmd_eco_cruise)

    s = sub.add_parser("simulate", help="run one case of a scenario in closed loop")
    s.add_argument("scenario", help="built-in scenario name or path to a TOML file")
    s.add_argument("--case", required=True, help="case name or number (see `ecodrive cases`)")
    s.add_argument("--out", type=_out_dir, required=True, help="output folder")
    s.add_argument("--backend", choices=["sumo", "kinematic"], default="sumo", help="simulation backend")
    s.add_argument("--seed", type=_seed, default=None, help="traffic seed (default: the scenario's)")
    s.add_argument("--no-traffic", action="store_true", help="run the case without the scenario's traffic")
    s.add_argument("--gui", action="store_true", help="watch the run in sumo-gui (SUMO backend)")
    s.add_argument(
        "--glosa-range",
        type=_positive_float,
        default=None,
        help=f"sumo-glosa: GLOSA range [m] (default {_GLOSA.range_m:g})",
    )
    s.add_argument(
        "--glosa-min-speed",
        type=_positive_float,
        default=None,
        help=f"sumo-glosa: lowest speed GLOSA slows to [m/s] (default {_GLOSA.min_speed_mps:g})",
    )
    s.set_defaults(func=_cmd_simulate)

    r = sub.add_parser(
        "reproduce", help="run the paper's five cases and the comparisons; Table 1, figures, report"
    )
    r.add_argument("scenario", nargs="?", default="arlington", help="built-in scenario name or TOML path")
    r.add_argument("--out", type=_out_dir, required=True, help="output folder")
    r.add_argument("--seed", type=_seed, default=None, help="traffic seed (default: the scenario's)")
    r.add_argument("--workers", type=_workers, default=2, help="parallel runs (default 2)")
    r.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="run on this Dask cluster's scheduler"
    )
    r.add_argument(
        "--no-traffic-backend",
        choices=["sumo", "kinematic"],
        default="sumo",
        help="backend of the cases without traffic (default sumo, for the HBEFA4 cross-check)",
    )
    r.set_defaults(func=_cmd_reproduce)

    w = sub.add_parser("sweep", help="Monte Carlo sweep over traffic seeds (process pool or a Dask cluster)")
    add_sweep_arguments(w)

    c = sub.add_parser("cases", help="list the cases")
    c.set_defaults(func=_cmd_cases)
    sc = sub.add_parser("scenarios", help="list the built-in scenarios")
    sc.set_defaults(func=_cmd_scenarios)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ecodrive`` console script."""
    return run_command(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
