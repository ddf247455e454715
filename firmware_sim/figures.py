"""Figures of a landing (like the paper's Figures 4-8) and of a sweep (Figures 2-3, verdicts).

Each figure is built by a function that returns the matplotlib Figure (tests inspect its axes)
and saved by ``write_landing_figures`` / ``write_sweep_figures``. What each must show:

- every panel has its x-axis label, and its legend names the touchdown line (and a fault's);
- body height: the whole fall, and a panel zoomed on the touchdown height whose range shows the
  rebound (the largest rise above touchdown, marked);
- torques: the whole run, and tens of milliseconds around touchdown with each joint's peak
  marked and labelled (a one-tick peak is invisible at run scale), the actuator limits dashed;
- the sweep's verdicts: the value that decided each verdict over its threshold, values of runs
  an early verdict stopped marked as lower bounds, soft points drawn on top, the legend outside
  the data, and peak torques against the actuator limits.

The paper's figures survive only as captions (docs/model.md §12): these plot the same
quantities against time, SI axes, one figure per caption.
"""
from __future__ import annotations

import math
import os
import pathlib
from typing import Callable

import numpy as np

from firmware_sim import verdicts as verdict_registry
from firmware_sim.landing import Landing

TORQUE_ZOOM_S = (-0.01, 0.05)  # the torques' zoom around touchdown, s
FORCE_ZOOM_S = (-0.05, 1.0)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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
    plt, s, t_td = _pyplot(), landing.series, _touchdown(landing)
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
    plt, s, t_td = _pyplot(), landing.series, _touchdown(landing)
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
    plt, s, t_td = _pyplot(), landing.series, _touchdown(landing)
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


def _save(fig, caption: str, title: str, path: pathlib.Path) -> pathlib.Path:
    fig.suptitle(f"{caption}\n{title}", fontsize=10)
    fig.tight_layout()
    return save_png(fig, path, dpi=120, bbox_inches="tight")


def save_png(fig, path: pathlib.Path, **savefig) -> pathlib.Path:
    """Save and close a figure as PNG, whole or not at all (the previous one stays)."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fig.savefig(partial, format="png", **savefig)
        os.replace(partial, path)
    finally:
        _pyplot().close(fig)
        partial.unlink(missing_ok=True)
    return path


def write_landing_figures(landing: Landing, outdir: pathlib.Path) -> list[pathlib.Path]:
    """Every figure of FIGURES into outdir, as KEY.png."""
    title = f"{landing.summary['scenario']}: {landing.summary['verdict']}"
    return [_save(build(landing), caption, title, outdir / f"{key}.png") for key, (caption, build) in FIGURES.items()]


# ---------------------------------------------------------------------- a sweep
def _column(rows: list[dict], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows])


def figure2(rows: list[dict], context=None):
    """Figure 2: the admissible ratios k_fy/k_fx and b_fy/b_fx, then k_fy and b_fy, against velocity."""
    plt = _pyplot()
    v, ok = _column(rows, "descent_velocity_mps"), _column(rows, "admissible").astype(bool)
    k_fx, k_fy = _column(rows, "k_fx_npm"), _column(rows, "k_fy_npm")
    b_fx, b_fy = _column(rows, "b_fx_nspm"), _column(rows, "b_fy_nspm")
    fig, axes = plt.subplots(3, 1, figsize=(7, 9.5))
    panels = [
        (axes[0], [(k_fy / k_fx, "o", r"$k_{fy}/k_{fx}$"), (b_fy / b_fx, "x", r"$b_{fy}/b_{fx}$")], "ratio",
         "(a) ratios"),
        (axes[1], [(k_fy, "o", r"$k_{fy}$")], r"$k_{fy}$ [N/m]", "(b) vertical stiffness"),
        (axes[2], [(b_fy, "o", r"$b_{fy}$")], r"$b_{fy}$ [N s/m]", "(c) vertical damping"),
    ]
    for ax, series, ylabel, label in panels:
        for y, marker, name in series:
            ax.scatter(v[~ok], y[~ok], s=6, color="0.85", marker=marker, label=f"{name}, not admissible", zorder=1)
            ax.scatter(v[ok], y[ok], s=14, marker=marker, label=f"{name}, admissible", zorder=3)
        ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.set_xlabel("descent velocity at touchdown [m/s]")
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def figure3(rows: list[dict], context=None):
    """Figure 3: admissible descent velocities against k_fy."""
    plt = _pyplot()
    v, ok, k_fy = _column(rows, "descent_velocity_mps"), _column(rows, "admissible").astype(bool), _column(rows, "k_fy_npm")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.scatter(k_fy[~ok], v[~ok], s=8, color="0.85", label="not admissible", zorder=1)
    ax.scatter(k_fy[ok], v[ok], s=18, label="admissible", zorder=3)
    ax.set_xscale("log")
    ax.set_xlabel(r"$k_{fy}$ [N/m]")
    ax.set_ylabel("descent velocity at touchdown [m/s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


VERDICT_COLORS = {name: verdict_registry.COLOURS[name] for name in verdict_registry.LEG}  # drawn in this order: soft on top


def deciding_ratio(row: dict, criteria) -> float:
    """The value that decided a landing's verdict over its threshold (1 = on the threshold): for an
    escape, the airborne CoM velocity over the escape velocity; otherwise the larger of the body
    rise and the foot lift over their limits (a bounce below 1 did not settle in time)."""
    if row["verdict"] == "escape":
        return row["max_airborne_com_velocity_mps"] / row["escape_velocity_mps"]
    return max(row["max_body_rebound_m"] / criteria.max_body_rise_m, row["max_foot_lift_m"] / criteria.max_foot_lift_m)


def censored(row: dict) -> bool:
    """Whether the deciding value is a lower bound: a run an early bounce verdict stopped holds the
    rise or lift reached by then (an early escape is exact: the CoM is ballistic from liftoff on)."""
    return row["stop"] == "bounce"


def verdicts(rows: list[dict], context):
    """(a) the deciding value over its threshold by verdict, censored values marked, soft on top;
    (b) peak torques against the actuator limits, saturated ones marked."""
    plt = _pyplot()
    criteria, limits = context.config.criteria, context.base.lander.torque_limits
    v = _column(rows, "descent_velocity_mps")
    ratio = np.array([deciding_ratio(r, criteria) for r in rows])
    cens = np.array([censored(r) for r in rows])
    verdict = _column(rows, "verdict")
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7.5))
    # A log axis has no 0: a landing whose deciding value is 0 (no rise, no lift) is drawn on the floor
    # line, a decade below the smallest value above 0, with its own marker and count.
    positive = ratio[np.isfinite(ratio) & (ratio > 0.0)]
    floor = 10.0 ** np.floor(np.log10(min(positive.min(), 1.0) / 10.0)) if positive.size else 0.1
    zero = np.isfinite(ratio) & (ratio <= 0.0)
    shown = np.where(zero, floor, ratio)
    for zorder, (name, color) in enumerate(VERDICT_COLORS.items(), start=2):
        for is_cens, is_zero, marker, note in ((False, False, "o", ""), (True, False, "^", " (stopped early: at least)"),
                                               (False, True, "v", " at 0 (on the floor line)"),
                                               (True, True, "v", " at 0, stopped early")):
            sel = (verdict == name) & (cens == is_cens) & (zero == is_zero)
            if sel.any():
                ax1.scatter(v[sel], shown[sel], s=22 if name == "soft" else 12, marker=marker, zorder=zorder,
                            facecolors=color if not is_cens else "none", edgecolors=color,
                            label=f"{name}{note}: {sel.sum()}")
    ax1.axhline(1.0, color="0.3", lw=0.8, ls="--", label="threshold (1)")
    if zero.any():
        ax1.axhline(floor, color="0.6", lw=0.8, ls=":", label="floor line: a deciding value of 0")
    ax1.set_yscale("log")
    ax1.set_ylabel("deciding value / threshold")
    ax1.set_title("(a) escape: airborne CoM velocity / escape velocity; else max(body rise, foot lift) / limit",
                  fontsize=8)
    ax1.set_xlabel("descent velocity at touchdown [m/s]")
    ax1.grid(alpha=0.3, which="both")
    ax1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    for column, limit, name, color in (("peak_tau_hip_nm", limits.hip_nm, r"hip $\tau_1$", "tab:blue"),
                                       ("peak_tau_knee_nm", limits.knee_nm, r"knee $\tau_2$", "tab:orange")):
        peak = _column(rows, column)
        at_limit = peak >= limit * (1.0 - 1e-9)
        ax2.scatter(v[~at_limit], peak[~at_limit], s=10, color=color, label=f"{name} peak")
        if at_limit.any():
            ax2.scatter(v[at_limit], peak[at_limit], s=40, marker="s", facecolors="none", edgecolors=color,
                        label=f"{name} at its limit (saturated): {at_limit.sum()}")
        ax2.axhline(limit, color=color, lw=0.8, ls="-.", label=f"{name} limit {limit:g} N m")
    ax2.set_yscale("log")
    ax2.set_ylabel("peak |torque| [N m]")
    ax2.set_xlabel("descent velocity at touchdown [m/s]")
    ax2.set_title("(b) peak torques against the actuator limits", fontsize=8)
    ax2.grid(alpha=0.3, which="both")
    ax2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


SWEEP_FIGURES: dict[str, tuple[str, Callable]] = {
    "figure2": ("Figure 2: impedance parameters admissible against descent velocity (grey: not)", figure2),
    "figure3": ("Figure 3: admissible descent velocities against the vertical stiffness k_fy", figure3),
    "verdicts": ("Verdicts, and peak torques, against descent velocity", verdicts),
}


def write_sweep_figures(rows: list[dict], sweep, outdir: pathlib.Path) -> list[pathlib.Path]:
    """Every figure of SWEEP_FIGURES into outdir, as KEY.png (``sweep``: the criteria and limits)."""
    title = sweep.path.stem
    return [_save(build(rows, sweep), caption, title, outdir / f"{key}.png")
            for key, (caption, build) in SWEEP_FIGURES.items()]
