"""The study's figures (the paper's Figures 11-14 and a time-space diagram) drawn from real runs: valid non-blank
PNGs written atomically, nothing left in pyplot, and what they show agrees with the trace and the route."""

from __future__ import annotations

import itertools
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection

from ecodrive.cases import get_case
from ecodrive.report import study_figures as sf
from ecodrive.report.metrics import red_light_violations
from ecodrive.route import Route
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import run_case

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def route() -> Route:
    return Route.from_scenario(load_scenario("arlington"))


@pytest.fixture(scope="module")
def kinematic_runs() -> dict[str, tuple[pd.DataFrame, dict[str, Any]]]:
    sc = load_scenario("arlington")
    out = {}
    for name in ("eco-cruise", "v2i"):
        r = run_case(sc, get_case(name), backend="kinematic")
        out[name] = (r.trace.to_pandas(), r.summary)
    return out


@pytest.fixture(scope="module")
def acc_run() -> tuple[pd.DataFrame, dict[str, Any]]:
    r = run_case(load_scenario("arlington"), get_case("acc"), backend="sumo")
    return r.trace.to_pandas(), r.summary


def _assert_sensible_png(path: Path, open_before: list[int]) -> None:
    import matplotlib.image
    import matplotlib.pyplot as plt

    assert path.is_file()
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE and head[12:16] == b"IHDR"
    width, height = struct.unpack(">II", head[16:24])
    assert 1200 <= width <= 4000 and 800 <= height <= 3000 and width > height
    assert 50_000 < path.stat().st_size < 3_000_000
    pixels = matplotlib.image.imread(path)[..., :3]
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # lines, labels, colours: not a blank canvas
    assert (pixels.mean(axis=2) < 0.99).mean() > 0.03  # a few per cent of the pixels are ink
    assert plt.get_fignums() == open_before  # nothing left in pyplot's global state
    assert [p.name for p in path.parent.iterdir() if p.name.endswith(".tmp")] == []


def _stopped_before_s(df: pd.DataFrame, position_m: float) -> float:
    """Time spent below 0.1 m/s within 30 m before a line (the figure's wait) [s]."""
    near = df[(df["s_m"] >= position_m - 30.0) & (df["s_m"] <= position_m) & (df["v_mps"] < 0.1)]
    return len(near) * float(np.median(np.diff(df["t_s"])))


def _crossing_by_interp(df: pd.DataFrame, position_m: float) -> float:
    s = df["s_m"].to_numpy(float)
    i = int(np.argmax(s >= position_m))
    t = df["t_s"].to_numpy(float)
    return float(np.interp(position_m, s[i - 1 : i + 1], t[i - 1 : i + 1]))


# ------------------------------------------------------------------------------------------ Figure 11


def test_v2i_comparison_writes_a_sensible_png(tmp_path: Path, route: Route, kinematic_runs: dict) -> None:
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    out = sf.plot_v2i_comparison(
        route, kinematic_runs["eco-cruise"][0], kinematic_runs["v2i"][0], tmp_path / "f11.png"
    )
    assert out == tmp_path / "f11.png"
    _assert_sensible_png(out, before)


def test_v2i_comparison_shows_both_runs_with_their_fuel(route: Route, kinematic_runs: dict) -> None:
    (df1, s1), (df2, s2) = kinematic_runs["eco-cruise"], kinematic_runs["v2i"]
    fig = sf.v2i_comparison_figure(route, df1, df2, labels=["case 1", "case 2"])
    ax_v = fig.axes[0]
    lines = {line.get_label(): line for line in ax_v.lines}
    # the legend's fuel is the run's summary fuel (same model, same step)
    assert f"case 1: {s1['fuel_g']:.1f} g" in lines and f"case 2: {s2['fuel_g']:.1f} g" in lines
    np.testing.assert_allclose(lines[f"case 1: {s1['fuel_g']:.1f} g"].get_ydata(), df1["v_mps"] / 0.44704)
    np.testing.assert_allclose(lines[f"case 2: {s2['fuel_g']:.1f} g"].get_xdata(), df2["s_m"])
    np.testing.assert_allclose(sorted(set(lines["speed limit"].get_ydata())), [25.0, 35.0, 45.0])
    assert "mph" in ax_v.get_ylabel() and any("m/s" in c.get_ylabel() for c in ax_v.child_axes)
    # the bottom panel ends at each run's total fuel
    ends = sorted(float(line.get_ydata()[-1]) for line in fig.axes[1].lines if len(line.get_ydata()) > 2)
    np.testing.assert_allclose(ends, sorted([s1["fuel_g"], s2["fuel_g"]]), rtol=1e-4)
    # every signal and the STOP sign is drawn where the route has it
    xs = {round(float(line.get_xdata()[0]), 6) for line in fig.axes[1].lines if len(line.get_xdata()) == 2}
    assert xs == {sig.position_m for sig in route.signals} | {st.position_m for st in route.stop_signs}
    # one box per signal and run: the state the route's signal had when that run crossed its line, and the
    # time the run stood still just before it
    texts = [t.get_text() for t in ax_v.texts]
    for sig in route.signals:
        for df in (df1, df2):
            t_cross = _crossing_by_interp(df, sig.position_m)
            box = [txt for txt in texts if txt.startswith(f"{sig.state_at(t_cross)} {t_cross:.0f} s")]
            assert len(box) == 1, (sig.id, t_cross, texts)
            assert ("wait" in box[0]) == (_stopped_before_s(df, sig.position_m) > 0.0), box
    n_red_boxes = sum(txt.startswith("R ") for txt in texts)
    assert n_red_boxes == s1["red_light_violations"] + s2["red_light_violations"]
    for st in route.stop_signs:
        for df in (df1, df2):
            box = [txt for txt in texts if txt.startswith(f"{_crossing_by_interp(df, st.position_m):.0f} s")]
            assert len(box) == 1 and (("no stop" in box[0]) == (_stopped_before_s(df, st.position_m) == 0.0))
    assert sum("no stop" in txt for txt in texts) <= s1["stop_sign_violations"] + s2["stop_sign_violations"]


def test_v2i_comparison_boxes_show_red_when_a_run_crosses_on_red(route: Route, kinematic_runs: dict) -> None:
    # the same trajectories, shifted in time so that some crossings fall in red
    df1, df2 = (kinematic_runs[n][0].assign(t_s=lambda d: d["t_s"] + 37.0) for n in ("eco-cruise", "v2i"))
    texts = [t.get_text() for t in sf.v2i_comparison_figure(route, df1, df2).axes[0].texts]
    expected = {
        (v["signal_id"], f"{v['t_s']:.0f}")
        for df in (df1, df2)
        for v in red_light_violations(route, df["t_s"].to_numpy(), df["s_m"].to_numpy())
    }
    assert expected  # the shift does put crossings in red
    red_boxes = {txt.split("\n")[0].split()[1] for txt in texts if txt.startswith("R ")}
    assert red_boxes == {t for _, t in expected}


def test_v2i_comparison_rejects_bad_input_and_writes_nothing(
    tmp_path: Path, route: Route, kinematic_runs: dict
) -> None:
    df1, df2 = kinematic_runs["eco-cruise"][0], kinematic_runs["v2i"][0]
    with pytest.raises(ValueError, match="labels"):
        sf.plot_v2i_comparison(route, df1, df2, tmp_path / "x.png", labels=["only one"])
    with pytest.raises(ValueError, match="v_mps"):
        sf.plot_v2i_comparison(route, df1, df2.drop(columns=["v_mps"]), tmp_path / "x.png")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------- time-space


def test_signal_phases_tile_the_window_with_the_signal_states(route: Route) -> None:
    for sig in route.signals:
        phases = sf.signal_phases(sig, 100.0, 700.0)
        assert phases[0][0] == 100.0 and phases[-1][1] == 700.0
        for (_, end, _), (start, _, _) in itertools.pairwise(phases):
            assert start == pytest.approx(end)  # contiguous, no gap, no overlap
        for a, b, state in phases:
            assert b > a and sig.state_at(0.5 * (a + b)) == state
        red = sum(b - a for a, b, st in phases if st == "R")
        assert red == pytest.approx(600.0 * sig.red_s / sig.cycle_s, abs=sig.red_s)


def test_time_space_writes_a_sensible_png(tmp_path: Path, route: Route, kinematic_runs: dict) -> None:
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    runs = {name: df for name, (df, _) in kinematic_runs.items()}
    out = sf.plot_time_space(route, runs, tmp_path / "ts.png")
    _assert_sensible_png(out, before)


def test_time_space_draws_runs_signal_phases_and_stop_signs(route: Route, kinematic_runs: dict) -> None:
    runs = {name: df for name, (df, _) in kinematic_runs.items()}
    fig = sf.time_space_figure(route, runs)
    ax = fig.axes[0]
    lines = {line.get_label(): line for line in ax.lines}
    for name, df in runs.items():
        np.testing.assert_allclose(lines[name].get_xdata(), df["t_s"])
        np.testing.assert_allclose(lines[name].get_ydata(), df["s_m"])
    bars = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(bars) == len(route.signals)
    colour_of = {k: np.array(_rgba(v)) for k, v in sf.SIGNAL_STATE_COLOURS.items()}
    for sig, bar in zip(route.signals, bars, strict=True):
        segments = bar.get_segments()
        assert all(np.allclose(seg[:, 1], sig.position_m) for seg in segments)
        for seg, colour in zip(segments, bar.get_colors(), strict=True):
            state = sig.state_at(0.5 * (seg[0, 0] + seg[1, 0]))
            np.testing.assert_allclose(colour, colour_of[state])
        covered = sum(seg[1, 0] - seg[0, 0] for seg in segments)
        assert covered == pytest.approx(ax.get_xlim()[1] - ax.get_xlim()[0])  # phases span the whole axis
    stop_lines = [line for line in ax.lines if line.get_linestyle() == "--"]
    assert sorted(float(line.get_ydata()[0]) for line in stop_lines) == [
        st.position_m for st in route.stop_signs
    ]
    assert ax.get_ylim()[0] <= 0.0 and ax.get_ylim()[1] >= route.length_m
    assert "time" in ax.get_xlabel() and "distance" in ax.get_ylabel()


def test_time_space_window_zooms_on_time_and_on_the_positions_reached(
    route: Route, kinematic_runs: dict
) -> None:
    runs = {name: df for name, (df, _) in kinematic_runs.items()}
    fig = sf.time_space_figure(route, runs, t_window=(300.0, 450.0))
    ax = fig.axes[0]
    assert ax.get_xlim() == pytest.approx((300.0, 450.0))
    inside = [df[(df["t_s"] >= 300.0) & (df["t_s"] <= 450.0)]["s_m"] for df in runs.values()]
    lo, hi = min(float(s.min()) for s in inside), max(float(s.max()) for s in inside)
    assert ax.get_ylim()[0] <= lo and ax.get_ylim()[1] >= hi
    assert ax.get_ylim()[1] - ax.get_ylim()[0] < 0.6 * route.length_m  # zoomed in, not the whole route
    with pytest.raises(ValueError, match="t_window"):
        sf.time_space_figure(route, runs, t_window=(450.0, 300.0))
    with pytest.raises(ValueError, match="runs"):
        sf.time_space_figure(route, {})


def _rgba(colour: str) -> tuple[float, float, float, float]:
    from matplotlib.colors import to_rgba

    return to_rgba(colour)


# ----------------------------------------------------------------------------------- Figures 12-14


def _mode_bar_seconds(fig: Any) -> dict[str, float]:
    """Total width of the bars in each row of the mode panel, by row label (without its "(... s)" suffix)."""
    ax_m = fig.axes[2]
    labels = {
        round(y): lab.get_text().split(" (")[0]
        for y, lab in zip(ax_m.get_yticks(), ax_m.get_yticklabels(), strict=True)
    }
    out: dict[str, float] = {}
    for coll in ax_m.collections:
        for path in coll.get_paths():
            xs, ys = path.vertices[:, 0], path.vertices[:, 1]
            row = labels[round(float(ys.mean()))]
            out[row] = out.get(row, 0.0) + float(xs.max() - xs.min())
    return out


def test_car_following_without_a_lead_says_so_and_shows_every_mode(
    tmp_path: Path, route: Route, kinematic_runs: dict
) -> None:
    import matplotlib.pyplot as plt

    df, summary = kinematic_runs["v2i"]
    before = plt.get_fignums()
    _assert_sensible_png(sf.plot_car_following(df, tmp_path / "cf.png", "case 2", route=route), before)
    fig = sf.car_following_figure(df, "case 2", route=route)
    ax_v, ax_g, _ = fig.axes[:3]
    assert "lead speed" not in {line.get_label() for line in ax_v.lines}
    assert any("no lead" in t.get_text() for t in ax_g.texts)
    seconds = _mode_bar_seconds(fig)
    assert set(seconds) == set(summary["mode_time_s"])
    for mode, t_s in summary["mode_time_s"].items():
        assert seconds[mode] == pytest.approx(t_s, abs=0.11)
    assert fig.get_suptitle() == "case 2"
    # every stop line the run crossed is marked at its crossing time
    labels = {t.get_text() for t in ax_v.texts}
    assert labels == {sig.id for sig in route.signals} | {st.id for st in route.stop_signs}


def test_safety_overrides_are_marked(route: Route, kinematic_runs: dict) -> None:
    df = kinematic_runs["v2i"][0].copy()
    rows = [1000, 1001, 1002, 2500]
    df.loc[rows, "safety_override"] = True
    fig = sf.car_following_figure(df, "overrides")
    ax_v, _, ax_m = fig.axes[:3]
    marks = [line for line in ax_v.lines if line.get_label().startswith("safety override")]
    assert len(marks) == 1 and "4 steps" in marks[0].get_label()
    np.testing.assert_allclose(marks[0].get_xdata(), df["t_s"].to_numpy()[rows])
    assert any(lab.get_text().startswith("safety override") for lab in ax_m.get_yticklabels())
    clean = sf.car_following_figure(kinematic_runs["v2i"][0], "no overrides")
    assert not any(line.get_label().startswith("safety override") for line in clean.axes[0].lines)


def test_car_following_rejects_a_trace_without_the_needed_columns(
    tmp_path: Path, kinematic_runs: dict
) -> None:
    df = kinematic_runs["v2i"][0].drop(columns=["gap_m", "mode"])
    with pytest.raises(ValueError, match="lacks column") as err:
        sf.plot_car_following(df, tmp_path / "x.png", "bad")
    assert "gap_m" in str(err.value) and "mode" in str(err.value)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.sumo
def test_car_following_with_traffic_shows_lead_gap_threshold_and_modes(
    tmp_path: Path, route: Route, acc_run: tuple[pd.DataFrame, dict[str, Any]]
) -> None:
    import matplotlib.pyplot as plt

    df, summary = acc_run
    before = plt.get_fignums()
    _assert_sensible_png(sf.plot_car_following(df, tmp_path / "fig12.png", "Figure 12", route=route), before)
    fig = sf.car_following_figure(df, "Figure 12", route=route)
    ax_v, ax_g, _ = fig.axes[:3]
    speed = {line.get_label(): line for line in ax_v.lines}
    has_lead = (df["lead_id"] != "").to_numpy()
    lead_mph = np.asarray(speed["lead speed"].get_ydata(), float)
    assert np.isfinite(lead_mph).sum() >= 0.9 * has_lead.sum()  # shown wherever there is a lead ...
    assert not np.isfinite(lead_mph[~has_lead]).any()  # ... and nowhere else
    gap_line = next(line for line in ax_g.lines if line.get_label() == "gap to lead")
    gap = np.asarray(gap_line.get_ydata(), float)
    shown = np.isfinite(gap)
    np.testing.assert_allclose(gap[shown], df["gap_m"].to_numpy()[shown])
    threshold = [line for line in ax_g.lines if line.get_linestyle() == "--"]
    assert [float(line.get_ydata()[0]) for line in threshold] == [50.0]
    assert ax_g.get_ylim()[1] <= sf.GAP_AXIS_CAP_M
    seconds = _mode_bar_seconds(fig)
    assert "acc" in seconds
    for mode, t_s in summary["mode_time_s"].items():
        assert seconds[mode] == pytest.approx(t_s, abs=0.11)
