"""Figures of a single leg's landing (like the paper's Figures 4-8); a sweep's are in
firmware_sim/studies/sweep_figures.py.

Each figure is built by a function that returns the matplotlib Figure (tests inspect its axes)
and saved by ``write_landing_figures``. What each must show:

- every panel has its x-axis label, and its legend names the touchdown line (and a fault's);
- body height: the whole fall, and a panel zoomed on the touchdown height whose range shows the
  rebound (the largest rise above touchdown, marked);
- torques: the whole run, and tens of milliseconds around touchdown with each joint's peak
  marked and labelled (a one-tick peak is invisible at run scale), the actuator limits dashed;

The paper's figures survive only as captions (docs/model.md §12): these plot the same
quantities against time, SI axes, one figure per caption.
"""
from __future__ import annotations

import math
import pathlib
from typing import Callable

import numpy as np

from firmware_sim.leg.landing import Landing
from firmware_sim.plotting import pyplot, save_figure

TORQUE_ZOOM_S = (-0.01, 0.05)  # the torques' zoom around touchdown, s
FORCE_ZOOM_S = (-0.05, 1.0)


# ---------------------------------------------------------------------- a landing
def _touchdown(landing: Landing) -> float | None:
    t_td = landing.summary["touchdown_time_s"]
    return t_td if t_td is not None and math.isfinite(t_td) else None


def _finish_panel(ax, landing: Landing, ylabel: str, legend_loc: str = "best") -> None:
    """The touchdown and a fault marked, the x label, a grid and a legend naming them."""
    t_td = _touchdown(landing)
    if t_td is not None:
        ax.axvline(t_td, color="0.5", lw=0.8, ls="--", label=f"touchdown {t_td:.3f} s")
    t_fault = landing.summary.get("first_fault_time_s")
    if t_fault is not None and math.isfinite(t_fault):
        ax.axvline(t_fault, color="tab:red", lw=0.8, ls=":",
                   label=f"FAULT {landing.summary['first_fault']} {t_fault:.3f} s")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc=legend_loc)


def body_height(landing: Landing):
    """Figures 4-5: (a) the body's height over the whole run, (b) zoomed on the touchdown height."""
    plt, s, t_td = pyplot(), landing.series, _touchdown(landing)
    t, y = s["t_s"], s["y_b_m"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7))
    ax1.plot(t, y, lw=1.2, label="body CoM $y_b$")
    ax1.set_title("(a) the whole run", fontsize=9)
    _finish_panel(ax1, landing, "height [m]")
    ax2.plot(t, (y - _touchdown_height(landing)) * 1e3, lw=1.2, label="$y_b$ - its touchdown height")
    if t_td is not None:
        after = t >= t_td
        rel = (y[after] - _touchdown_height(landing)) * 1e3
        rise = landing.summary["max_body_rebound_m"] * 1e3
        i = int(np.argmax(rel))
        ax2.axhline(0.0, color="0.3", lw=0.6)
        ax2.plot(t[after][i], rel[i], "v", color="tab:red", ms=7, zorder=5,
                 label=f"largest rise {rise:.1f} mm at {t[after][i]:.2f} s")
        lo, hi = min(rel.min(), 0.0), max(rel.max(), 0.0)
        pad = 0.15 * max(hi - lo, 1e-3)
        ax2.set_ylim(lo - pad, hi + pad)
        ax2.set_xlim(max(t[0], t_td - 0.05 * (t[-1] - t_td)), t[-1])
    ax2.set_title("(b) around touchdown: rise above the touchdown height", fontsize=9)
    _finish_panel(ax2, landing, "height above touchdown [mm]")
    return fig


def _touchdown_height(landing: Landing) -> float:
    h = landing.summary.get("touchdown_body_height_m")
    return h if h is not None and math.isfinite(h) else float(landing.series["y_b_m"][0])


def foot_position(landing: Landing):
    """Figure 6: the foot's slip (a) and height (b) against time, (b) from 2 s before touchdown."""
    plt, s, t_td = pyplot(), landing.series, _touchdown(landing)
    t = s["t_s"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6.5))
    ax1.plot(t, (s["x_f_m"] - s["x_f_m"][0]) * 1e3, lw=1.0, label="foot $x_f - x_{f0}$")
    ax1.set_title("(a) horizontal: slip", fontsize=9)
    _finish_panel(ax1, landing, "slip [mm]")
    ax2.plot(t, s["y_f_m"] * 1e3, lw=1.0, label="foot $y_f$")
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_title("(b) vertical: ground at 0", fontsize=9)
    if t_td is not None:
        ax2.set_xlim(max(t[0], t_td - 2.0), t[-1])
        after = s["y_f_m"][t >= t_td] * 1e3
        ax2.set_ylim(min(-1.0, 1.2 * after.min()), max(1.0, 1.2 * after.max()))
    _finish_panel(ax2, landing, "foot height [mm]")
    return fig


def _two_panels(landing: Landing, curves, ylabel: str, zoom_s: tuple[float, float], limits=None,
                mark_peaks: bool = False):
    """The whole run above, a window around touchdown below; peaks marked, limits dashed."""
    plt, s, t_td = pyplot(), landing.series, _touchdown(landing)
    t = s["t_s"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7))
    styles = [dict(color="tab:blue", lw=1.4, zorder=3), dict(color="tab:orange", lw=1.0, ls="-", zorder=2)]
    for ax, zoomed in ((ax1, False), (ax2, True)):
        for (column, label), style in zip(curves, styles):
            ax.plot(t, s[column], label=label, **style, marker="." if zoomed else None, ms=3)
            if mark_peaks:
                i = int(np.argmax(np.abs(s[column])))
                ax.plot(t[i], s[column][i], "o", mfc="none", mec=style["color"], ms=9, mew=1.5, zorder=6,
                        label=f"{label} peak {s[column][i]:.0f} at {t[i]:.3f} s")
        for value, name in limits or []:
            for sign in (1, -1):
                ax.axhline(sign * value, color="0.4", lw=0.7, ls="-.",
                           label=f"{name} limit ±{value:g}" if sign == 1 else None)
        if zoomed and t_td is not None:
            ax.set_xlim(t_td + zoom_s[0], t_td + zoom_s[1])
            inside = (t >= t_td + zoom_s[0]) & (t <= t_td + zoom_s[1])
            if inside.any():
                values = np.concatenate([s[c][inside] for c, _ in curves])
                lo, hi = min(values.min(), 0.0), max(values.max(), 0.0)
                pad = 0.1 * max(hi - lo, 1e-9)
                ax.set_ylim(lo - pad, hi + pad)
            ax.set_title(f"{zoom_s[0] * 1e3:+.0f} ms to {zoom_s[1] * 1e3:+.0f} ms around touchdown", fontsize=9)
        else:
            ax.set_title("the whole run", fontsize=9)
        _finish_panel(ax, landing, ylabel, legend_loc="upper right")
    return fig


def torques(landing: Landing):
    """Figure 7: the commanded joint torques, peaks marked, the actuator limits dashed."""
    lim, s = landing.scenario.lander.torque_limits, landing.series
    # a limit is drawn where a torque comes near it (else it would flatten the curves); the title says it
    near = [(value, name) for value, name, column in ((lim.hip_nm, "hip", "tau_hip_nm"), (lim.knee_nm, "knee",
            "tau_knee_nm")) if np.abs(s[column]).max() >= 0.5 * value]
    fig = _two_panels(landing, [("tau_hip_nm", r"hip $\tau_1$"), ("tau_knee_nm", r"knee $\tau_2$")],
                      "torque [N m]", TORQUE_ZOOM_S, limits=near, mark_peaks=True)
    fig.axes[0].set_title(f"the whole run (actuator limits: hip ±{lim.hip_nm:g}, knee ±{lim.knee_nm:g} N m)",
                          fontsize=9)
    return fig


def contact_force(landing: Landing):
    """Figure 8: the force on the foot, its peak marked."""
    return _two_panels(landing, [("f_normal_n", r"normal $f_{imp}$"), ("f_friction_n", r"friction $f_f$")],
                       "force on the foot [N]", FORCE_ZOOM_S, mark_peaks=True)


FIGURES: dict[str, tuple[str, Callable]] = {
    "body_height": ("Figures 4-5: position of the lander's main mass", body_height),
    "foot_position": ("Figure 6: position of the foot", foot_position),
    "torques": ("Figure 7: controller's torques", torques),
    "contact_force": ("Figure 8: impact force during touchdown", contact_force),
}


def write_landing_figures(landing: Landing, outdir: pathlib.Path) -> list[pathlib.Path]:
    """Every figure of FIGURES into outdir, as KEY.png."""
    title = f"{landing.summary['scenario']}: {landing.summary['verdict']}"
    return [save_figure(build(landing), caption, title, outdir / f"{key}.png") for key, (caption, build) in FIGURES.items()]
