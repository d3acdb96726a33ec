"""``ecodrive simulate --gui`` end to end, with a stand-in for the ``sumo-gui`` program (no display here).

The stand-in records its command line and runs the ``sumo`` program with it, minus the two GUI-only options:
everything else of the GUI path (finding ``sumo-gui``, TraCI instead of libsumo, the GUI options, the run to the
end, the outputs) is the real one.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from ecodrive.sim.sumo.binaries import BIN_DIR_ENV, find_binary

pytestmark = pytest.mark.sumo

GUI_STAND_IN = """#!{python}
import os, sys
args = sys.argv[1:]
with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "gui-args.json"), "w") as fh:
    import json
    json.dump(args, fh)
for opt in ("--start", "--quit-on-end"):
    if opt in args:
        i = args.index(opt)
        del args[i : i + 2]
os.execv({sumo!r}, [{sumo!r}, *args])
"""


def _bin_dir(tmp_path: Path) -> Path:
    folder = tmp_path / "bin"
    folder.mkdir()
    for name in ("sumo", "netconvert"):
        (folder / name).symlink_to(find_binary(name))
    gui = folder / "sumo-gui"
    gui.write_text(GUI_STAND_IN.format(python=sys.executable, sumo=str(find_binary("sumo"))))
    gui.chmod(gui.stat().st_mode | stat.S_IXUSR)
    return folder


def test_simulate_with_gui_runs_sumo_gui_over_traci_to_the_end(tmp_path: Path) -> None:
    bin_dir = _bin_dir(tmp_path)
    out = tmp_path / "out"
    env = dict(os.environ, **{BIN_DIR_ENV: str(bin_dir), "XDG_CACHE_HOME": str(tmp_path / "cache")})
    cmd = [sys.executable, "-m", "ecodrive", "simulate", "arlington", "--case", "v2i", "--backend", "sumo"]
    proc = subprocess.run(
        [*cmd, "--gui", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    args = json.loads((bin_dir / "gui-args.json").read_text())
    assert args[args.index("--start") + 1] == "true"
    assert args[args.index("--quit-on-end") + 1] == "true"
    assert "--remote-port" in args  # driven over TraCI, not libsumo
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"] == "sumo"
    assert summary["collisions"] == 0 and summary["red_light_violations"] == 0
    assert summary["distance_m"] > 6800.0
    assert (out / "trajectory.csv").stat().st_size > 0
