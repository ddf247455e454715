"""Figures of a gain sweep (the paper's Figures 2-3, and the verdicts): each built by a function that
returns the matplotlib Figure (tests inspect its axes) and saved by ``write_sweep_figures``.

The verdicts' figure shows the value that decided each verdict over its threshold, values of runs
an early verdict stopped marked as lower bounds, soft points drawn on top, the legend outside the
data, and peak torques against the actuator limits.
"""
from __future__ import annotations

import pathlib
from typing import Callable

import numpy as np

from firmware_sim import verdicts as verdict_registry
from firmware_sim.plotting import pyplot, save_figure


def _column(rows: list[dict], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows])


def figure2(rows: list[dict], context=None):
    """Figure 2: the admissible ratios k_fy/k_fx and b_fy/b_fx, then k_fy and b_fy, against velocity."""
    plt = pyplot()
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
    plt = pyplot()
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
    plt = pyplot()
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
    return [save_figure(build(rows, sweep), caption, title, outdir / f"{key}.png")
            for key, (caption, build) in SWEEP_FIGURES.items()]
