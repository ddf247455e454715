"""The figures show what matters: the tests read their axes, not just the files."""
from __future__ import annotations

import pathlib

import numpy as np
import pytest
import yaml

from firmware_sim.leg import figures

from firmware_sim.studies import sweep as sw

from firmware_sim.studies import sweep_figures

SWEEPS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "sweeps"


def legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    return [t.get_text() for t in legend.get_texts()] if legend is not None else []


@pytest.mark.parametrize("key", list(figures.FIGURES))
def test_every_panel_has_its_x_label_and_names_the_touchdown_line(landing, key):
    fig = figures.FIGURES[key][1](landing("case_a"))
    t_td = landing("case_a").summary["touchdown_time_s"]
    for ax in fig.axes:
        assert ax.get_xlabel() == "time [s]"
        assert f"touchdown {t_td:.3f} s" in legend_texts(ax)


def test_body_height_zooms_on_touchdown_so_the_rebound_shows(landing):
    run = landing("case_a")
    rise_mm = run.summary["max_body_rebound_m"] * 1e3
    assert 15.0 < rise_mm < 25.0  # the 18.9 mm rebound of docs/paper-comparison.md
    whole, zoom = figures.body_height(run).axes
    lo, hi = zoom.get_ylim()
    assert lo < 0.0 < rise_mm < hi and hi - lo < 5 * rise_mm  # the rebound spans a fifth of the axis or more
    lo_m, hi_m = whole.get_ylim()
    assert hi_m - lo_m > 100 * rise_mm / 1e3  # at run scale it would be invisible
    assert f"largest rise {rise_mm:.1f} mm" in " ".join(legend_texts(zoom))


def test_torques_zoom_to_tens_of_milliseconds_and_mark_each_peak_on_top(landing):
    run = landing("case_a")
    s = run.summary
    _, zoom = figures.torques(run).axes
    left, right = zoom.get_xlim()
    assert left < s["touchdown_time_s"] < right and right - left <= 0.1
    texts = legend_texts(zoom)
    for joint, label in (("hip", r"hip $\tau_1$"), ("knee", r"knee $\tau_2$")):
        peak, t_peak = s[f"peak_tau_{joint}_nm"], s[f"peak_tau_{joint}_time_s"]
        name = f"{label} peak {peak:.0f} at {t_peak:.3f} s"
        assert name in texts
        (marker,) = [ln for ln in zoom.get_lines() if ln.get_label() == name]
        assert marker.get_xdata()[0] == pytest.approx(t_peak) and abs(marker.get_ydata()[0]) == pytest.approx(peak)
        assert marker.get_zorder() > max(ln.get_zorder() for ln in zoom.get_lines() if ln.get_label() == label)
        assert left <= t_peak <= right
    assert s["peak_tau_hip_nm"] == pytest.approx(502, abs=1)  # the one-tick peak the run scale hid


@pytest.fixture(scope="module")
def map_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("map")
    data = yaml.safe_load((SWEEPS / "figure2_map.yaml").read_text())
    data.update({"scenario": str((SWEEPS / data["scenario"]).resolve()), "samples": 30,
                 "descent_velocities": [-0.4, -0.7, -1.2]})
    path = tmp / "map.yaml"
    path.write_text(yaml.safe_dump(data))
    sweep = sw.load_sweep(path)
    return sweep, sw.run_sweep(sweep, tmp / "out", workers=1, progress=False)


def test_verdicts_plot_the_deciding_value_mark_lower_bounds_and_draw_soft_on_top(map_sweep):
    sweep, rows = map_sweep
    verdicts = {r["verdict"] for r in rows}
    assert {"soft", "bounce", "escape"} <= verdicts and any(sweep_figures.censored(r) for r in rows)
    fig = sweep_figures.verdicts(rows, sweep)
    ax1, ax2 = fig.axes
    fig.canvas.draw()
    for ax in (ax1, ax2):  # the legend outside the data
        assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
        assert ax.get_xlabel() == "descent velocity at touchdown [m/s]"
    collections = {c.get_label().split(":")[0]: c for c in ax1.collections}
    soft = collections["soft"]
    assert soft.get_zorder() == max(c.get_zorder() for c in ax1.collections)
    escapes = [r for r in rows if r["verdict"] == "escape"]
    plotted = np.sort(collections["escape"].get_offsets()[:, 1])
    expected = np.sort([r["max_airborne_com_velocity_mps"] / r["escape_velocity_mps"] for r in escapes])
    np.testing.assert_allclose(plotted, expected)  # not the body rise an early verdict cut short
    lower_bounds = [r for r in rows if r["verdict"] == "bounce" and sweep_figures.censored(r)]
    label = f"bounce (stopped early: at least): {len(lower_bounds)}"
    assert label in legend_texts(ax1)
    limit = sweep.base.lander.torque_limits.hip_nm
    at_limit = sum(r["peak_tau_hip_nm"] >= limit * (1 - 1e-9) for r in rows)
    if at_limit:
        assert rf"hip $\tau_1$ at its limit (saturated): {at_limit}" in legend_texts(ax2)
    assert rf"hip $\tau_1$ limit {limit:g} N m" in legend_texts(ax2)


def test_sweep_figures_have_x_labels_and_legends_outside(map_sweep):
    sweep, rows = map_sweep
    for key in ("figure2", "figure3"):
        fig = sweep_figures.SWEEP_FIGURES[key][1](rows, sweep)
        fig.canvas.draw()
        for ax in fig.axes:
            assert ax.get_xlabel()
            assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
