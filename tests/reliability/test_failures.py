"""Failures: a backend that breaks mid-run (SUMO crashing, the TraCI connection dropping) ends the run with one
clear SimulationError and the CLI with exit code 1 and one line; a process killed while it writes its outputs
leaves summary.json and trajectory.csv either absent or complete, never half-written."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from ecodrive import cli
from ecodrive.cases import get_case
from ecodrive.errors import SimulationError
from ecodrive.report.trace import TRACE_COLUMNS
from ecodrive.scenario import load_scenario
from ecodrive.sim import runner
from ecodrive.sim.backend import EgoControl, EgoView, RunSpec
from ecodrive.sim.kinematic import KinematicBackend

ARLINGTON = load_scenario("arlington")


class BreakingBackend:
    """The kinematic backend, failing with ``error`` at the ``fail_at``-th call to advance."""

    name = "kinematic"

    def __init__(
        self, error: BaseException, fail_at: int = 300, close_error: BaseException | None = None
    ) -> None:
        self.inner = KinematicBackend()
        self.error = error
        self.fail_at = fail_at
        self.close_error = close_error
        self.advances = 0
        self.closed = 0

    def start(self, spec: RunSpec) -> None:
        self.inner.start(spec)

    def read(self) -> EgoView:
        return self.inner.read()

    def apply(self, control: EgoControl | None) -> None:
        self.inner.apply(control)

    def advance(self) -> None:
        self.advances += 1
        if self.advances == self.fail_at:
            raise self.error
        self.inner.advance()

    def departures(self) -> list[tuple[str, float]]:
        return []

    def close(self) -> None:
        self.closed += 1
        self.inner.close()
        if self.close_error is not None:
            raise self.close_error


def test_a_backend_raising_mid_run_is_a_simulation_error_naming_it() -> None:
    be = BreakingBackend(ConnectionResetError("connection reset by peer"))
    with pytest.raises(SimulationError) as info:
        runner.run_case(ARLINGTON, get_case("v2i"), backend=be)
    message = str(info.value)
    assert "kinematic backend failed (advance after t = " in message
    assert "ConnectionResetError: connection reset by peer" in message
    assert isinstance(info.value.__cause__, ConnectionResetError)
    assert be.advances == 300 and be.closed == 1


def test_a_simulation_error_passes_unchanged_and_a_failing_close_does_not_hide_it() -> None:
    be = BreakingBackend(
        SimulationError("SUMO failed: connection closed by SUMO"), close_error=OSError("gone")
    )
    with pytest.raises(SimulationError, match=r"^SUMO failed: connection closed by SUMO$"):
        runner.run_case(ARLINGTON, get_case("v2i"), backend=be)
    assert be.closed == 1


def test_the_cli_exits_1_with_one_line_when_the_backend_breaks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(runner, "make_backend", lambda name: BreakingBackend(BrokenPipeError("TraCI socket")))
    out = tmp_path / "out"
    code = cli.main(["simulate", "arlington", "--case", "2", "--backend", "kinematic", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("ecodrive: error: the kinematic backend failed"), err
    assert "BrokenPipeError: TraCI socket" in lines[0]
    assert "Traceback" not in err
    assert not out.exists()


@pytest.mark.sumo
def test_sumo_killed_mid_run_fails_the_run_with_a_simulation_error(tmp_path: Path) -> None:
    from ecodrive.sim.sumo.backend import SumoBackend

    class Crashing(SumoBackend):
        steps = 0

        def advance(self) -> None:
            self.steps += 1
            if self.steps == 1500:  # about 30 s after the ego entered
                self._conn._process.kill()  # SUMO crashes: the TraCI connection drops
                self._conn._process.wait()
            super().advance()

    be = Crashing(use_traci=True)
    with pytest.raises(SimulationError, match="SUMO failed") as info:
        runner.run_case(ARLINGTON, get_case("v2i"), backend=be, work_dir=tmp_path)
    assert "\n" not in str(info.value).split("command:")[0].strip()
    be.close()  # idempotent after the crash


# ---- atomic outputs ---------------------------------------------------------------------------------------
N_ROWS = 120_000
"""Rows of the trace the writer writes: a 20 MB trajectory.csv, about a second per write."""
WRITER = textwrap.dedent(
    f"""
    import sys
    from ecodrive.report.trace import TRACE_COLUMNS, Trace
    from ecodrive.sim.runner import RunResult

    out = sys.argv[1]
    row = {{c: 1.0 for c in TRACE_COLUMNS}} | {{"mode": "eco-cruise", "lead_id": "", "signal_id": "tl1"}}
    trace = Trace([dict(row, t_s=0.1 * i) for i in range({N_ROWS})])
    result = RunResult(summary={{"rows": {N_ROWS}, "iteration": 0}}, trace=trace)
    print("ready", flush=True)
    for k in range(1000):
        result.summary["iteration"] = k
        result.write(out)
    """
)


def _check_outputs(out: Path) -> bool:
    """Assert that each output is absent or complete; return whether a temporary file was left (killed while
    writing)."""
    traj, summ = out / "trajectory.csv", out / "summary.json"
    if traj.exists():
        df = pd.read_csv(traj)
        assert list(df.columns) == list(TRACE_COLUMNS)
        assert len(df) == N_ROWS
        assert df["t_s"].iloc[-1] == pytest.approx(0.1 * (N_ROWS - 1))
    if summ.exists():
        data = json.loads(summ.read_text())
        assert data["rows"] == N_ROWS and isinstance(data["iteration"], int)
    return any(p.name.endswith(".tmp") for p in out.iterdir()) if out.exists() else False


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_outputs_killed_mid_write_are_absent_or_complete(tmp_path: Path) -> None:
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    killed_while_writing = 0
    for i, delay_s in enumerate((0.05, 0.3, 0.7, 1.1, 1.6)):
        out = tmp_path / f"run{i}"
        proc = subprocess.Popen(
            [sys.executable, str(script), str(out)], stdout=subprocess.PIPE, text=True, env=dict(os.environ)
        )
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        try:
            proc.wait(timeout=delay_s)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
        killed_while_writing += _check_outputs(out)
    # the kills did land inside writes (a temporary file left behind), so the check above meant something
    assert killed_while_writing >= 3
