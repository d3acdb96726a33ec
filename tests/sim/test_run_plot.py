"""RunResult.to_pandas and RunResult.plot: the trace as a DataFrame and the figure of a run (what it draws, not
its pixels)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from ecodrive.cases import get_case
from ecodrive.report.run_figure import MODE_BAND_GID, SIGNAL_BAND_GID, run_figure
from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import RunResult, run_case

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def v2i() -> RunResult:
    return run_case(load_scenario("arlington"), get_case("v2i"), backend="kinematic")


def _gids(fig: Figure) -> list[str]:
    return [a.get_gid() for ax in fig.axes for a in ax.get_children() if a.get_gid()]


def _legend_labels(fig: Figure) -> list[str]:
    return [t.get_text() for legend in fig.legends for t in legend.get_texts()]


def test_to_pandas_is_the_trace(v2i: RunResult) -> None:
    df = v2i.to_pandas()
    assert isinstance(df, pd.DataFrame)
    pd.testing.assert_frame_equal(df, v2i.trace.to_pandas())


def test_plot_writes_a_png_and_draws_the_modes_and_the_signals(v2i: RunResult, tmp_path: Path) -> None:
    path = tmp_path / "figs" / "run.png"
    fig = v2i.plot(path)
    assert isinstance(fig, Figure)
    data = path.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 20_000
    assert not list(path.parent.glob("*.tmp"))  # written atomically: no temporary file left
    route = v2i.route
    assert route is not None and route.signals and route.stop_signs
    gids = _gids(fig)
    # a mode band in both panels, the signal-state band in the time panel
    assert gids.count(MODE_BAND_GID) == 2 and gids.count(SIGNAL_BAND_GID) == 1
    bands = [a for ax in fig.axes for a in ax.get_children() if a.get_gid() == MODE_BAND_GID]
    assert all(isinstance(b, PolyCollection) for b in bands)
    # every stop line against distance, and the crossing of each against time
    for sig in route.signals:
        assert f"signal:{sig.id}" in gids and f"signal-crossing:{sig.id}" in gids
    for st in route.stop_signs:
        assert f"stop-sign:{st.id}" in gids and f"stop-sign-crossing:{st.id}" in gids
    labels = _legend_labels(fig)
    for expected in ("ego speed", "reference", "speed limit", "traffic light (stop line)", "STOP sign"):
        assert expected in labels
    for mode in set(v2i.to_pandas()["mode"]):
        assert f"mode: {mode}" in labels
    assert {"next light: green", "next light: yellow", "next light: red"} <= set(labels)
    axes_labels = [ax.get_xlabel() for ax in fig.axes] + [ax.get_ylabel() for ax in fig.axes]
    assert "distance along the route [m]" in axes_labels and "time [s]" in axes_labels
    assert "speed [mph]" in axes_labels


def test_plot_without_a_path_writes_nothing(
    v2i: RunResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    fig = v2i.plot()
    assert isinstance(fig, Figure)
    assert list(tmp_path.iterdir()) == []


def test_the_figure_draws_without_a_route_or_signal_states(v2i: RunResult) -> None:
    df = v2i.to_pandas().drop(columns=["signal_state"])
    fig = run_figure(df)
    gids = _gids(fig)
    assert gids.count(MODE_BAND_GID) == 2 and SIGNAL_BAND_GID not in gids
    assert not any(g.startswith("signal:") for g in gids)
    fig = run_figure(v2i.to_pandas(), Route.from_scenario(load_scenario("arlington")), title="a title")
    assert fig.get_suptitle() == "a title"


def test_the_figure_refuses_a_trace_without_the_columns_it_draws(v2i: RunResult) -> None:
    with pytest.raises(ValueError, match="mode"):
        run_figure(v2i.to_pandas().drop(columns=["mode"]))
