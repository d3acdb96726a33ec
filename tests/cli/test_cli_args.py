"""Command-line argument errors: exit code 2, one line, no traceback, nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ecodrive.cases import CASES, PAPER_CASES, get_case
from ecodrive.errors import UsageError


def _run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ecodrive", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


@pytest.mark.parametrize(
    "args",
    [
        ["eco-cruise", "arlington", "--out", "OUT", "--ds", "-1"],
        ["eco-cruise", "arlington", "--out", "OUT", "--dv", "abc"],
        ["eco-cruise", "arlington"],
        ["simulate", "arlington", "--case", "eco-cruise", "--out", "OUT", "--backend", "vissim"],
        ["simulate", "arlington", "--case", "eco-cruise", "--out", "OUT", "--seed", "-4"],
        ["simulate", "arlington", "--case", "no-such-case", "--out", "OUT", "--backend", "kinematic"],
        ["simulate", "arlington", "--case", "99", "--out", "OUT", "--backend", "kinematic"],
        ["simulate", "nowhere.toml", "--case", "1", "--out", "OUT", "--backend", "kinematic"],
        ["simulate", "arlington", "--case", "acc", "--out", "OUT", "--backend", "kinematic"],
        ["eco-cruise", "arlington", "--out", "OUT", "--fuel-model", "diesel"],
        ["frobnicate"],
    ],
)
def test_bad_arguments_exit_2_one_line(tmp_path: Path, args: list[str]) -> None:
    out = tmp_path / "out"
    proc = _run(*[str(out) if a == "OUT" else a for a in args], cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_case_registry() -> None:
    assert [get_case(n).number for n in PAPER_CASES] == [1, 2, 3, 4, 5]
    assert get_case("2") is CASES["v2i"] and get_case(0).name == "human"
    assert not get_case(1).with_traffic and not get_case(2).with_traffic and get_case(3).with_traffic
    with pytest.raises(UsageError, match="did you mean 'eco-cacc'"):
        get_case("eco-caccc")


def test_lists() -> None:
    proc = _run("cases")
    assert proc.returncode == 0 and "eco-cacc" in proc.stdout
    proc = _run("scenarios")
    assert proc.returncode == 0 and "arlington: 6873 m, 5 signals, 1 STOP signs" in proc.stdout
