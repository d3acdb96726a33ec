"""Every malformed scenario file through the command line: exit code 2, exactly one stderr line naming the file,
the key and the reason, no traceback, and the --out folder never created."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ecodrive.cli import main

BAD_DIR = Path(__file__).parent.parent / "data" / "bad_scenarios"
BAD = sorted(BAD_DIR.glob("*.toml"))
COMMANDS: dict[str, list[str]] = {
    "simulate": ["simulate", "FILE", "--case", "1", "--backend", "kinematic", "--out", "OUT"],
    "eco-cruise": ["eco-cruise", "FILE", "--out", "OUT"],
}
"""The two commands that read a scenario file, with FILE and OUT as placeholders."""


def _expectation(path: Path) -> tuple[str, str]:
    """The ``# expect: <key> | <reason>`` first line of a bad scenario file."""
    first = path.read_bytes().split(b"\n", 1)[0].decode("ascii")
    key, _, reason = first.removeprefix("# expect:").partition("|")
    return key.strip(), reason.strip()


def _argv(command: str, path: Path, out: Path) -> list[str]:
    return [str(path) if a == "FILE" else str(out) if a == "OUT" else a for a in COMMANDS[command]]


def _check_one_line(stderr: str, path: Path) -> None:
    key, reason = _expectation(path)
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, f"{path.name}: expected one stderr line, got {stderr!r}"
    line = lines[0]
    assert "Traceback" not in stderr
    assert line.startswith("ecodrive: error: "), line
    assert str(path) in line, f"{path.name}: the file is not named: {line}"
    assert f": {key}: " in line, f"{path.name}: the key {key!r} is not named: {line}"
    assert reason in line, f"{path.name}: the reason {reason!r} is missing: {line}"


def test_the_suite_has_at_least_20_bad_files() -> None:
    assert len(BAD) >= 20


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_bad_scenario_exits_2_with_one_line_and_writes_nothing(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for i, path in enumerate(BAD):
        out = tmp_path / f"out{i}"
        code = main(_argv(command, path, out))
        captured = capsys.readouterr()
        assert code == 2, f"{path.name}: exit code {code}, stderr {captured.err!r}"
        _check_one_line(captured.err, path)
        assert captured.out == "", f"{path.name}: wrote to stdout: {captured.out!r}"
        assert not out.exists(), f"{path.name}: {out} was created"


@pytest.mark.parametrize(
    ("command", "name"),
    [("simulate", "not_utf8.toml"), ("eco-cruise", "typo_top_level.toml"), ("simulate", "not_toml.toml")],
)
def test_the_real_entry_point_behaves_the_same(command: str, name: str, tmp_path: Path) -> None:
    path = BAD_DIR / name
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "ecodrive", *_argv(command, path, out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 2, proc.stderr
    _check_one_line(proc.stderr, path)
    assert proc.stdout == ""
    assert not out.exists()
