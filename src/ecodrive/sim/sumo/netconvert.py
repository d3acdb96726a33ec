"""The ``netconvert`` passes of a network build and what ecodrive reads back from and fixes in their output.

After netconvert, the z of every arterial lane (internal lanes of straight movements included) is rewritten from
the Route with its 3-D length (:func:`fix_arterial_elevation`): netconvert re-derives the z where it cuts an edge at
a junction, which bent the profile where a grade changes at a stop line. SUMO's slope (``vehicle.getSlope``,
degrees) is then ``Route.grade_rad``. Coordinate normalisation is off, so x stays the route position.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ecodrive.errors import SimulationError
from ecodrive.route import Route
from ecodrive.sim.sumo.binaries import find_binary, run_tool
from ecodrive.sim.sumo.network import NetgenOptions


def netconvert(folder: Path, options: NetgenOptions, bin_dir: Path | None, tll: bool) -> Path:
    exe = find_binary("netconvert", bin_dir)
    out = folder / "net.net.xml"
    args = [
        str(exe),
        "--node-files", "net.nod.xml",
        "--edge-files", "net.edg.xml",
        "--output-file", out.name,
        "--offset.disable-normalization", "true",
        "--no-turnarounds", "true",
        "--precision", str(options.precision_digits),
        "--xml-validation", "never",
        "--tls.default-type", "static",
    ]  # fmt: skip
    if tll:
        args += ["--tllogic-files", "net.tll.xml"]
    log = run_tool(args, "building the SUMO network (netconvert)", cwd=folder)
    (folder / "netconvert.log").write_text(log, encoding="utf-8")
    if not out.is_file():
        raise SimulationError(f"netconvert reported success but wrote no {out}")
    return out


def parse_net(net_file: Path) -> ET.Element:
    return _parse_tree(net_file).getroot()


def lane_end_x(root: ET.Element, edge_id: str) -> float:
    """x of the downstream end of an edge's lanes (its stop line)."""
    for edge in root.iter("edge"):
        if edge.get("id") == edge_id:
            lane = edge.find("lane")
            assert lane is not None
            last = lane.get("shape", "").split()[-1]
            return float(last.split(",")[0])
    raise SimulationError(f"the generated network has no edge {edge_id!r}")


XSI_NAMESPACE = "http://www.w3.org/2001/XMLSchema-instance"


def _is_arterial(edge_id: str) -> bool:
    return edge_id.startswith(("E.", "W."))


def fix_arterial_elevation(net_file: Path, route: Route, options: NetgenOptions) -> ET.Element:
    """Rewrite the z of every arterial lane (straight internal lanes included) from the Route; return the
    root.

    netconvert keeps a plain edge's 3-D shape, but where it cuts an edge at a junction it re-derives the z of
    the cut point from nearby shape points and the node, which bends the profile where a grade changes at a
    stop line. Rewriting the lanes' z (with a point at each segment boundary) and their 3-D lengths makes
    SUMO's slope equal ``Route.grade_rad`` along the whole arterial, junctions included.
    """
    tree = _parse_tree(net_file)
    root = tree.getroot()
    straight_internal = {
        con.get("via", "")
        for con in root.iter("connection")
        if _is_arterial(con.get("from", "")) and _is_arterial(con.get("to", "")) and con.get("via")
    }
    bounds = [float(b) for b in route.segment_end_m[:-1]]
    digits = options.precision_digits
    for edge in root.iter("edge"):
        eid = edge.get("id", "")
        for lane in edge.iter("lane"):
            if not (_is_arterial(eid) or lane.get("id") in straight_internal):
                continue
            pts = [tuple(float(c) for c in p.split(",")) for p in lane.get("shape", "").split()]
            xs = [p[0] for p in pts]
            ys = [p[1] for p in pts]
            lo, hi = min(xs), max(xs)
            extra = [b for b in bounds if lo + 1e-6 < b < hi - 1e-6 and min(abs(b - x) for x in xs) > 1e-3]
            merged = sorted([*xs, *extra], reverse=xs[-1] < xs[0])
            order = np.argsort(xs)
            new_y = np.interp(merged, np.asarray(xs)[order], np.asarray(ys)[order])
            new_z = route.elevation_m(np.asarray(merged))
            lane.set("shape", " ".join(f"{x:.{digits}f},{y:.{digits}f},{z:.{digits}f}" for x, y, z in
                                       zip(merged, new_y, new_z, strict=True)))  # fmt: skip
            d = np.sqrt(np.diff(merged) ** 2 + np.diff(new_y) ** 2 + np.diff(new_z) ** 2)
            lane.set("length", f"{float(d.sum()):.{digits}f}")
    ET.register_namespace("xsi", XSI_NAMESPACE)
    tmp = net_file.with_suffix(".tmp")
    tree.write(tmp, encoding="UTF-8", xml_declaration=True)
    os.replace(tmp, net_file)
    return root


def _parse_tree(net_file: Path) -> ET.ElementTree:
    try:
        return ET.parse(net_file)
    except (ET.ParseError, OSError) as exc:
        raise SimulationError(f"cannot read the generated network {net_file}: {exc}") from None
