"""The inputs of one SUMO run: the network, the route files and SUMO's command line, built or taken from the cache.

:func:`run_files` builds (or finds) the scenario's network (:mod:`ecodrive.sim.sumo.netgen`), the background
traffic of the run's seed and the ego's route file, each cached in the network's folder under a digest of what
it depends on. :func:`sumo_command` is the command line with every option that matters made explicit (see
:mod:`ecodrive.sim.sumo.backend`). :func:`preflight` loads the inputs once with the ``sumo`` program
(``--end 0``), so that a broken input is reported with SUMO's own message instead of crashing libsumo's process.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
from dataclasses import asdict
from pathlib import Path

from ecodrive.atomic import write_json
from ecodrive.errors import SimulationError
from ecodrive.sim.backend import EGO_ID, RunSpec
from ecodrive.sim.sumo import demand as dm
from ecodrive.sim.sumo.binaries import find_binary, run_tool
from ecodrive.sim.sumo.netgen import NetgenOptions, SumoNetwork, build_network, default_cache_root


def run_files(
    spec: RunSpec,
    netgen_options: NetgenOptions,
    demand_options: dm.DemandOptions,
    bin_dir: Path | None = None,
) -> tuple[SumoNetwork, list[Path], dict[str, float]]:
    """The network (built or from the cache), the route files of a run (written unless cached) and the
    scheduled departures of its background traffic (vehicle id -> time [s]; empty without traffic)."""
    if spec.step_length_s <= 0 or spec.step_length_s > 1.0:
        raise SimulationError(f"step_length_s = {spec.step_length_s:g} s must be in (0, 1] s")
    root = Path(spec.work_dir) if spec.work_dir is not None else default_cache_root()
    net = build_network(spec.scenario, root, netgen_options, bin_dir)
    files: list[Path] = []
    scheduled: dict[str, float] = {}
    sc = spec.scenario
    if spec.with_traffic and sc.traffic is not None:
        key = {
            "seed": spec.seed,
            "horizon": dm.round_up_horizon_s(spec.max_time_s),
            "ego": [sc.ego.depart_s, sc.ego.lane_index],
            "options": asdict(demand_options),
        }
        path = net.folder / f"traffic-{digest(key)}.rou.xml"
        # the scheduled departures (the perturbation times depend on them) are cached beside the route
        # file: drawing the whole demand again only to learn them took about 0.1 s a run
        departs = path.with_name(path.name.removesuffix(".rou.xml") + ".departs.json")
        cached = _read_departs(departs) if path.is_file() else None
        if cached is None:
            demand = traffic_demand(spec, net, demand_options)
            cached = {v.id: v.depart_s for v in demand.vehicles}
            if not path.is_file():
                dm.write_traffic(demand, path)
            with contextlib.suppress(OSError):  # a read-only cache still runs, it only draws again
                write_json(departs, cached)
        scheduled = cached
        files.append(path)
    ego = dm.ego_setup(sc, spec.vehicle, spec.ego_driver == "sumo", spec.ego_car_follow_model)
    path = net.folder / f"ego-{digest(asdict(ego))}.rou.xml"
    if not path.is_file():
        dm.write_ego(ego, net, path)
    files.append(path)
    return net, files, scheduled


def traffic_demand(spec: RunSpec, net: SumoNetwork, demand_options: dm.DemandOptions) -> dm.TrafficDemand:
    """The background traffic of a run (``spec.scenario.traffic`` must be set)."""
    sc = spec.scenario
    assert sc.traffic is not None
    return dm.generate_traffic(
        sc.traffic,
        net,
        spec.seed,
        dm.round_up_horizon_s(spec.max_time_s),
        ego_depart_s=sc.ego.depart_s,
        ego_lane=sc.ego.lane_index,
        options=demand_options,
    )


def sumo_command(
    spec: RunSpec,
    binary: Path,
    net: SumoNetwork,
    route_files: list[Path],
    extra_sumo_args: tuple[str, ...] = (),
) -> list[str]:
    """SUMO's command line of a run with the program ``binary`` (``sumo``, or ``sumo-gui`` with ``spec.gui``),
    ``extra_sumo_args`` last."""
    args = [
        str(binary),
        "--net-file", str(net.net_file),
        "--route-files", ",".join(str(p) for p in route_files),
        "--begin", "0",
        "--step-length", f"{spec.step_length_s:g}",
        "--step-method.ballistic", "true",
        "--collision.action", "warn",
        "--collision.check-junctions", "true",
        "--collision.mingap-factor", "0",
        "--time-to-teleport", "-1",
        "--seed", str(spec.seed),
        "--thread-rngs", str(rng_count(net.lane_count)),
        "--xml-validation", "never",
        "--no-step-log", "true",
        "--no-warnings", "true",
        "--duration-log.disable", "true",
    ]  # fmt: skip
    if spec.glosa is not None and spec.ego_driver == "sumo":
        args += [
            "--device.glosa.explicit", EGO_ID,
            "--device.glosa.range", f"{spec.glosa.range_m:g}",
            "--device.glosa.min-speed", f"{spec.glosa.min_speed_mps:g}",
        ]  # fmt: skip
    if spec.gui:
        args += ["--start", "true", "--quit-on-end", "true"]
    args += list(extra_sumo_args)
    return args


def preflight(args: list[str], net: SumoNetwork, bin_dir: Path | None = None, remember: bool = True) -> None:
    """Load the run's inputs once with the ``sumo`` program (``--end 0``) so that a broken input is
    reported with SUMO's own message: libsumo may crash the whole process on a file it cannot load.

    With ``remember``, inputs that passed are remembered (a marker in the network's folder, keyed by the command
    line and the size and modification time of every input file) and not loaded twice; without (extra SUMO
    options, which may name more inputs), the check always runs."""
    marker = _checked_marker(args, net) if remember else None
    if marker is not None and marker.is_file():
        return
    exe = find_binary("sumo", bin_dir)
    try:
        run_tool(
            [str(exe), *args[1:], "--end", "0"], "checking the SUMO inputs", cwd=net.folder, timeout_s=120
        )
    except SimulationError as exc:
        raise SimulationError(
            f"{exc}\n(inputs in {net.folder}; delete that folder to rebuild the network and demand)"
        ) from None
    if marker is not None:
        with contextlib.suppress(OSError):
            marker.touch()


def rng_count(lane_count: int) -> int:
    """SUMO's random streams: at least one per lane (SUMO's default 64 makes distant lanes share a stream, so
    a different ego would perturb the random driver behaviour of traffic it never meets)."""
    return max(64, 1 << math.ceil(math.log2(2 * lane_count)))


def _read_departs(path: Path) -> dict[str, float] | None:
    """The cached scheduled departures (vehicle id -> time [s]), ``None`` if missing or unreadable."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not all(isinstance(t, float | int) for t in data.values()):
        return None
    return {str(k): float(t) for k, t in data.items()}


def _checked_marker(args: list[str], net: SumoNetwork) -> Path | None:
    """The marker file of a command line whose inputs passed the check (``None`` if an input is missing)."""
    files: list[str] = []
    for flag, value in itertools.pairwise(args):
        if flag in ("--net-file", "--route-files", "--additional-files"):
            files += value.split(",")
    stats: list[tuple[str, int, int]] = []
    for name in files:
        try:
            st = Path(name).stat()
        except OSError:
            return None
        stats.append((name, st.st_size, st.st_mtime_ns))
    return net.folder / f".checked-{digest({'args': args[1:], 'files': stats})}"


def digest(data: object) -> str:
    """A short, stable digest of JSON-able data (cache file names)."""
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:12]
