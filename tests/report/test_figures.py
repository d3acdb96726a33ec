"""The Eco-Cruise figure (the paper's Figure 8): a valid non-blank PNG, written atomically, signs labelled."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from matplotlib.text import Text

from ecodrive.report.figures import eco_cruise_figure, plot_eco_cruise
from ecodrive.route import Route
from ecodrive.scenario import load_scenario

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@dataclass(frozen=True)
class Profile:
    """A synthetic stand-in for the DP result: 90 % of the limit, a stop at the STOP sign."""

    s_m: np.ndarray
    v_mps: np.ndarray


@pytest.fixture(scope="module")
def route() -> Route:
    return Route.from_scenario(load_scenario("arlington"))


@pytest.fixture(scope="module")
def profile(route: Route) -> Profile:
    s = np.linspace(0.0, route.length_m, 700)
    v = 0.9 * route.speed_limit_mps(s)
    v *= np.clip(np.abs(s - route.stop_signs[0].position_m) / 120.0, 0.0, 1.0)
    v *= np.clip(s / 120.0, 0.0, 1.0)
    return Profile(s, v)


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def test_plot_eco_cruise_writes_a_sensible_png(tmp_path: Path, route: Route, profile: Profile) -> None:
    import matplotlib.image
    import matplotlib.pyplot as plt

    open_before = plt.get_fignums()
    out = plot_eco_cruise(route, profile, tmp_path / "eco_cruise.png")
    assert out == tmp_path / "eco_cruise.png" and out.is_file()
    width, height = _png_size(out)
    assert 1000 <= width <= 4000 and 500 <= height <= 3000 and width > height
    assert 30_000 < out.stat().st_size < 2_000_000
    pixels = matplotlib.image.imread(out)[..., :3]
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # lines, labels, fill: not a blank canvas
    assert (pixels.mean(axis=2) < 0.99).mean() > 0.03  # a few per cent of the pixels are ink
    assert plt.get_fignums() == open_before  # nothing left in pyplot's global state
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eco_cruise.png"]  # no temporary file left


def test_figure_shows_every_sign_limit_and_profile(route: Route, profile: Profile) -> None:
    fig = eco_cruise_figure(route, profile, title="Arlington")
    ax_v, ax_z = fig.axes[:2]
    labels = {t.get_text() for t in ax_v.texts if isinstance(t, Text)}
    assert labels == {"tl1", "tl2", "tl3", "tl4", "tl5", "stop1"}
    vlines = sorted(
        {round(float(line.get_xdata()[0]), 6) for line in ax_z.lines if len(line.get_xdata()) == 2}
    )
    assert vlines == [650.0, 1900.0, 3100.0, 4200.0, 5400.0, 6300.0]
    speed_lines = {line.get_label(): line for line in ax_v.lines}
    np.testing.assert_allclose(sorted(set(speed_lines["speed limit"].get_ydata())), [25.0, 35.0, 45.0])
    np.testing.assert_allclose(speed_lines["Eco-Cruise (DP)"].get_ydata(), profile.v_mps / 0.44704)
    assert "mph" in ax_v.get_ylabel() and "elevation" in ax_z.get_ylabel()
    assert any("m/s" in child.get_ylabel() for child in ax_v.child_axes)
    legend = [t.get_text() for t in ax_v.get_legend().get_texts()]
    assert legend == ["speed limit", "Eco-Cruise (DP)", "traffic light", "STOP sign"]
    assert fig.get_suptitle() == "Arlington"
    assert ax_z.get_ylim()[0] < 236.0 and ax_z.get_ylim()[1] > 275.0  # the whole elevation range is visible


def test_overwrite_replaces_the_old_file(tmp_path: Path, route: Route, profile: Profile) -> None:
    target = tmp_path / "figs" / "eco.png"
    target.parent.mkdir()
    target.write_bytes(b"old")
    plot_eco_cruise(route, profile, target)
    assert target.read_bytes()[:8] == PNG_SIGNATURE
    assert [p.name for p in target.parent.iterdir()] == ["eco.png"]


def test_bad_profile_is_rejected_and_leaves_no_file(tmp_path: Path, route: Route) -> None:
    bad = Profile(np.linspace(0.0, 100.0, 10), np.ones(9))
    with pytest.raises(ValueError, match="equal length"):
        plot_eco_cruise(route, bad, tmp_path / "bad.png")
    with pytest.raises(ValueError, match="finite"):
        plot_eco_cruise(route, Profile(np.array([0.0, 1.0]), np.array([1.0, np.nan])), tmp_path / "bad.png")
    assert list(tmp_path.iterdir()) == []
