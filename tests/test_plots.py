"""Figures: decimation, the standard set of one run (every axis labelled with units,
legends), overlays, the deadzone curves, deterministic files, and the arm's kinematics
used by the animation."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image

import neuroadapt as na
from neuroadapt.faces import plots
from neuroadapt.faces.animation import animate_arm, forward_kinematics


@pytest.fixture(scope="module")
def runs():
    over = {"simulation.horizon": 1.0, "simulation.dt": 1e-3}
    return {
        "MLNN": na.simulate(na.preset("thesis-2link", controller="mlnn", overrides=over)),
        "PID": na.simulate(na.preset("thesis-2link", controller="pid", overrides=over)),
    }


@pytest.mark.parametrize("n, m", [(1, 10), (10, 10), (11, 10), (100001, 2500), (7, 1)])
def test_decimate_keeps_at_most_m_samples_and_the_first(n, m):
    idx = np.arange(n)[plots.decimate(n, m)]
    assert 1 <= idx.size <= m and idx[0] == 0
    assert np.all(np.diff(idx) == (idx[1] - idx[0] if idx.size > 1 else 0))


def _check_axes(fig):
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert visible
    for ax in visible:
        assert "[" in ax.get_xlabel() and "[" in ax.get_ylabel(), (ax.get_title(), ax.get_ylabel())
        assert ax.get_legend() is not None, ax.get_title()
        for line in ax.get_lines():
            assert np.asarray(line.get_xdata()).size <= plots.MAX_POINTS


def test_plot_result_panels(runs):
    fig = runs["MLNN"].plot()
    _check_axes(fig)
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert any("Estimate" in t for t in titles) and any("weight" in t for t in titles)
    fig_pid = plots.plot_result(runs["PID"])  # no estimate, no weights
    titles = [ax.get_title() for ax in fig_pid.axes if ax.get_visible()]
    assert not any("Estimate" in t for t in titles) and len(titles) == 5
    _check_axes(fig_pid)
    # drawing on a given figure reuses it
    assert plots.plot_result(runs["PID"], fig=fig) is fig


def test_plot_result_draws_the_data(runs):
    res = runs["MLNN"]
    ax = plots.plot_result(res).axes[1]  # e per joint and ‖e‖
    norm = [ln for ln in ax.get_lines() if ln.get_label() == "‖e‖"][0]
    sl = plots.decimate(res.t.size)
    np.testing.assert_allclose(norm.get_ydata(), np.hypot(res.e[sl, 0], res.e[sl, 1]))


def test_overlay_keys(runs):
    figs = plots.plot_overlay(runs)
    assert {"tracking", "error_norm", "filtered_error_norm", "torque", "estimation_error",
            "weight_norm"} <= set(figs)
    for fig in figs.values():
        _check_axes(fig)
    labels = [ln.get_label() for ln in figs["estimation_error"].axes[0].get_lines()]
    assert labels == ["MLNN"]  # PID has no estimate
    with pytest.raises(ValueError):
        plots.plot_overlay({})


def test_deadzone_figure_is_the_law():
    fig = plots.plot_deadzone([0.3], [-0.1])
    line = [ln for ln in fig.axes[0].get_lines() if "d⁺ = 0.30" in ln.get_label()][0]
    u, y = line.get_xdata(), line.get_ydata()
    expected = np.where(u > 0.3, u - 0.3, np.where(u < -0.1, u + 0.1, 0.0))
    np.testing.assert_allclose(y, expected)
    fig2 = plots.plot_inverse_deadzone(0.4, -0.18, [0.4], [-0.18])
    chain = [ln for ln in fig2.axes[1].get_lines() if "d⁺ = 0.40" in ln.get_label()][0]
    # inverse built on the true widths cancels the deadzone exactly (τ = 0 not sampled)
    np.testing.assert_allclose(chain.get_ydata(), chain.get_xdata(), atol=1e-12)


def test_save_figure_is_deterministic(tmp_path, runs):
    a = plots.save_figure(plots.plot_tracking(runs["PID"], "t"), tmp_path / "a")
    b = plots.save_figure(plots.plot_tracking(runs["PID"], "t"), tmp_path / "b")
    assert [p.suffix for p in a] == [".png", ".svg"]
    for pa, pb in zip(a, b):
        assert pa.read_bytes() == pb.read_bytes()
    with Image.open(a[0]) as im:
        assert im.format == "PNG"
    assert ET.parse(a[1]).getroot().tag.endswith("svg")


def test_forward_kinematics():
    q = np.array([[0.0, 0.0], [math.pi / 2, 0.0], [0.0, math.pi / 2], [math.pi, math.pi]])
    elbow, tip = forward_kinematics(q, 1.0, 0.5)
    np.testing.assert_allclose(elbow, [[1, 0], [0, 1], [1, 0], [-1, 0]], atol=1e-12)
    np.testing.assert_allclose(tip, [[1.5, 0], [0, 1.5], [1, 0.5], [-0.5, 0]], atol=1e-12)
    # links keep their lengths for any angles
    rng = np.random.default_rng(1)
    q = rng.uniform(-4, 4, (50, 2))
    elbow, tip = forward_kinematics(q, 0.7, 1.3)
    np.testing.assert_allclose(np.linalg.norm(elbow, axis=1), 0.7)
    np.testing.assert_allclose(np.linalg.norm(tip - elbow, axis=1), 1.3)


def test_animation(tmp_path, runs):
    path = animate_arm(runs["MLNN"], tmp_path / "arm.gif", frames=12)
    with Image.open(path) as im:
        assert im.n_frames == 12
    one = na.simulate(na.preset("thesis-1link", overrides={"simulation.horizon": 0.1, "simulation.dt": 1e-3}))
    with pytest.raises(ValueError, match="two-link"):
        animate_arm(one, tmp_path / "x.gif")
