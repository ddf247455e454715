"""Landing reports: the time series as CSV, the summary as JSON and text, and figures like
the paper's Figures 4-8 (body height, foot position, joint torques, contact force).

The paper's figures survive only as captions (docs/model.md §12): these plot the same
quantities against time, SI axes, one figure per caption.
"""
from __future__ import annotations

import json
import math
import pathlib

import numpy as np

from firmware_sim.landing import INTEGER_COLUMNS, Landing

FIGURES = {
    "body_height": "Figures 4-5: position of the lander's main mass",
    "foot_position": "Figure 6: position of the foot",
    "torques": "Figure 7: controller's torques",
    "contact_force": "Figure 8: impact force during touchdown",
}


def write_series_csv(landing: Landing, path: pathlib.Path) -> None:
    """Every tick, one row; column names carry their units (t_s, y_b_m, tau_hip_nm, ...)."""
    names = list(landing.series)
    data = np.column_stack([landing.series[n].astype(np.float64) for n in names])
    fmt = ["%d" if n in INTEGER_COLUMNS else "%.10g" for n in names]
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt=fmt)


def read_series_csv(path: pathlib.Path) -> dict[str, np.ndarray]:
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {n: data[n] for n in data.dtype.names}


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def write_summary_json(landing: Landing, path: pathlib.Path) -> None:
    path.write_text(json.dumps({k: _json_value(v) for k, v in landing.summary.items()}, indent=2) + "\n")


def summary_text(landing: Landing) -> str:
    s = landing.summary

    def f(key: str, unit: str, fmt: str = ".4g") -> str:
        v = s[key]
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:{fmt}} {unit}"

    lines = [
        f"scenario            {s['scenario']} ({s['contact_law']})",
        f"verdict             {s['verdict'].upper()}"
        + (f" at {f('diverged_at_s', 's', '.3f')}" if s["verdict"] == "diverged" else ""),
        f"release             {f('release_height_m', 'm')} at {f('release_velocity_mps', 'm/s')}",
        f"touchdown           {f('touchdown_time_s', 's', '.3f')} at {f('descent_velocity_mps', 'm/s')}"
        " (the descent velocity)",
        f"max body rebound    {f('max_body_rebound_m', 'm')} above its touchdown height",
        f"max foot lift       {f('max_foot_lift_m', 'm')} ({s['liftoffs']} liftoff(s); "
        f"first {f('first_liftoff_time_s', 's', '.3f')}, last touchdown {f('last_touchdown_time_s', 's', '.3f')})",
        f"slip                {f('max_slip_m', 'm')}",
        f"peak hip torque     {f('peak_tau_hip_nm', 'N m', '.1f')} at {f('peak_tau_hip_time_s', 's', '.3f')}",
        f"peak knee torque    {f('peak_tau_knee_nm', 'N m', '.1f')} at {f('peak_tau_knee_time_s', 's', '.3f')}",
        f"peak contact force  {f('peak_normal_force_n', 'N', '.1f')} at {f('peak_normal_force_time_s', 's', '.3f')}"
        f" (most pulling {f('min_normal_force_n', 'N', '.2f')})",
        f"settle time         {f('settle_time_s', 's', '.3f')} after touchdown",
        f"controller          active from {f('activation_time_s', 's', '.3f')}"
        + (f", FAULT {s['first_fault']} at {f('first_fault_time_s', 's', '.3f')}" if s["first_fault"] != "NONE"
           else ", no fault"),
        f"airborne CoM speed  {f('max_airborne_com_velocity_mps', 'm/s')} against escape "
        f"{f('escape_velocity_mps', 'm/s')} (H = {f('fall_height_m', 'm')})",
        f"end                 body at {f('final_body_height_m', 'm')}, |dy_b| = {f('final_body_speed_mps', 'm/s')},"
        f" foot {'down' if s['final_foot_down'] else 'up'}",
    ]
    return "\n".join(lines)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _touchdown(landing: Landing) -> float | None:
    t_td = landing.summary["touchdown_time_s"]
    return t_td if t_td is not None and math.isfinite(t_td) else None


def _mark_touchdown(ax, t_td: float | None, landing: Landing | None = None) -> None:
    """The touchdown, and the controller's first fault if it latched one."""
    if t_td is not None:
        ax.axvline(t_td, color="0.6", lw=0.8, ls="--", label=f"touchdown {t_td:.3f} s")
    t_fault = landing.summary.get("first_fault_time_s") if landing is not None else None
    if t_fault is not None and math.isfinite(t_fault):
        ax.axvline(t_fault, color="tab:red", lw=0.8, ls=":", label=f"FAULT {landing.summary['first_fault']} "
                                                                     f"{t_fault:.3f} s")


def _save(plt, fig, caption: str, title: str, path: pathlib.Path) -> pathlib.Path:
    fig.suptitle(f"{caption}\n{title}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _save_landing(plt, fig, landing: Landing, key: str, outdir: pathlib.Path) -> pathlib.Path:
    title = f"{landing.summary['scenario']}: {landing.summary['verdict']}"
    return _save(plt, fig, FIGURES[key], title, outdir / f"{key}.png")


def body_height_figure(landing: Landing, outdir: pathlib.Path) -> pathlib.Path:
    """Figures 4-5: the body's height against time."""
    plt, s, t_td = _pyplot(), landing.series, _touchdown(landing)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(s["t_s"], s["y_b_m"], lw=1.2, label="body CoM $y_b$")
    _mark_touchdown(ax, t_td, landing)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("height [m]")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save_landing(plt, fig, landing, "body_height", outdir)


def foot_position_figure(landing: Landing, outdir: pathlib.Path) -> pathlib.Path:
    """Figure 6: the foot's slip (a) and height (b) against time, (b) from 2 s before touchdown."""
    plt, s, t_td = _pyplot(), landing.series, _touchdown(landing)
    t = s["t_s"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax1.plot(t, (s["x_f_m"] - s["x_f_m"][0]) * 1e3, lw=1.0)
    ax1.set_ylabel("foot $x_f - x_{f0}$ [mm]")
    ax1.set_title("(a) horizontal: slip", fontsize=9)
    ax2.plot(t, s["y_f_m"] * 1e3, lw=1.0)
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_ylabel("foot $y_f$ [mm]")
    ax2.set_title("(b) vertical: ground at 0", fontsize=9)
    ax2.set_xlabel("time [s]")
    if t_td is not None:
        ax2.set_xlim(max(t[0], t_td - 2.0), t[-1])
        after = s["y_f_m"][t >= t_td] * 1e3
        ax2.set_ylim(min(-1.0, 1.2 * after.min()), max(1.0, 1.2 * after.max()))
    for ax in (ax1, ax2):
        _mark_touchdown(ax, t_td, landing)
        ax.grid(alpha=0.3)
    return _save_landing(plt, fig, landing, "foot_position", outdir)


def _full_and_zoomed(landing: Landing, outdir: pathlib.Path, curves, ylabel: str, window_s: float,
                     key: str) -> pathlib.Path:
    """The whole run above, the first window_s after touchdown below."""
    plt, s, t_td = _pyplot(), landing.series, _touchdown(landing)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6))
    for ax, window in ((ax1, None), (ax2, window_s)):
        for column, label in curves:
            ax.plot(s["t_s"], s[column], lw=1.0, label=label)
        _mark_touchdown(ax, t_td, landing)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if window is not None and t_td is not None:
            ax.set_xlim(t_td - 0.05, t_td + window)
            ax.set_title(f"first {window:g} s after touchdown", fontsize=9)
    ax1.legend()
    ax2.set_xlabel("time [s]")
    return _save_landing(plt, fig, landing, key, outdir)


def torques_figure(landing: Landing, outdir: pathlib.Path) -> pathlib.Path:
    """Figure 7: the commanded joint torques."""
    return _full_and_zoomed(landing, outdir, [("tau_hip_nm", r"hip $\tau_1$"), ("tau_knee_nm", r"knee $\tau_2$")],
                            "torque [N m]", 2.0, "torques")


def contact_force_figure(landing: Landing, outdir: pathlib.Path) -> pathlib.Path:
    """Figure 8: the force on the foot."""
    return _full_and_zoomed(landing, outdir, [("f_normal_n", r"normal $f_{imp}$"), ("f_friction_n", r"friction $f_f$")],
                            "force on the foot [N]", 1.0, "contact_force")


def write_figures(landing: Landing, outdir: pathlib.Path) -> list[pathlib.Path]:
    """Every figure of FIGURES into outdir."""
    return [body_height_figure(landing, outdir), foot_position_figure(landing, outdir),
            torques_figure(landing, outdir), contact_force_figure(landing, outdir)]


# Every file a run's folder may hold (firmware_sim/run_folder.py): a simulation's, a plant emulator's.
SIMULATION_FILES = ("series.csv", "summary.json", "summary.txt", *(f"{k}.png" for k in FIGURES))
PLANT_FILES = ("log.npy", "series.csv", "plant.json", "node.json")  # node.json: the node's, as `demo` puts it beside


def write_all(landing: Landing, outdir: pathlib.Path, figures: bool = True) -> dict[str, pathlib.Path]:
    """Write series.csv, summary.json, summary.txt and the figures into outdir."""
    outdir.mkdir(parents=True, exist_ok=True)
    out = {"series": outdir / "series.csv", "summary": outdir / "summary.json", "text": outdir / "summary.txt"}
    write_series_csv(landing, out["series"])
    write_summary_json(landing, out["summary"])
    out["text"].write_text(summary_text(landing) + "\n")
    if figures:
        for p in write_figures(landing, outdir):
            out[p.stem] = p
    return out


def write_plant_run(landing: Landing | None, log: np.ndarray, plant_report: dict, outdir: pathlib.Path) -> None:
    """A plant emulator's run: log.npy (the exact rows, for comparisons), plant.json (the
    emulator's report and the landing's summary) and series.csv; without a landing (a run the
    node abandoned) no series and a null summary: no verdict."""
    outdir.mkdir(parents=True, exist_ok=True)
    np.save(outdir / "log.npy", log)
    if landing is not None:
        write_series_csv(landing, outdir / "series.csv")
    summary = None if landing is None else {k: _json_value(v) for k, v in landing.summary.items()}
    out = {"plant": plant_report, "summary": summary}
    (outdir / "plant.json").write_text(json.dumps(out, indent=2, default=str) + "\n")


# ---------------------------------------------------------------------- sweeps
SWEEP_FIGURES = {
    "figure2": "Figure 2: impedance parameters admissible against descent velocity (grey: not)",
    "figure3": "Figure 3: admissible descent velocities against the vertical stiffness k_fy",
    "verdicts": "Verdicts and peak torques against descent velocity",
}


def _column(rows: list[dict], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows])


def _save_sweep(plt, fig, key: str, title: str, outdir: pathlib.Path) -> pathlib.Path:
    return _save(plt, fig, SWEEP_FIGURES[key], title, outdir / f"{key}.png")


def figure2(rows: list[dict], outdir: pathlib.Path, title: str) -> pathlib.Path:
    """Figure 2: the admissible ratios k_fy/k_fx and b_fy/b_fx, then k_fy and b_fy, against velocity."""
    plt = _pyplot()
    v, ok = _column(rows, "descent_velocity_mps"), _column(rows, "admissible").astype(bool)
    k_fx, k_fy = _column(rows, "k_fx_npm"), _column(rows, "k_fy_npm")
    b_fx, b_fy = _column(rows, "b_fx_nspm"), _column(rows, "b_fy_nspm")
    fig, axes = plt.subplots(3, 1, figsize=(7, 9), sharex=True)
    panels = [
        (axes[0], [(k_fy / k_fx, "o", r"$k_{fy}/k_{fx}$"), (b_fy / b_fx, "x", r"$b_{fy}/b_{fx}$")], "ratio",
         "(a) ratios"),
        (axes[1], [(k_fy, "o", r"$k_{fy}$")], r"$k_{fy}$ [N/m]", "(b) vertical stiffness"),
        (axes[2], [(b_fy, "o", r"$b_{fy}$")], r"$b_{fy}$ [N s/m]", "(c) vertical damping"),
    ]
    for ax, series, ylabel, label in panels:
        for y, marker, name in series:
            ax.scatter(v[~ok], y[~ok], s=6, color="0.85", marker=marker)
            ax.scatter(v[ok], y[ok], s=14, marker=marker, label=f"{name}, admissible")
        ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[2].set_xlabel("descent velocity at touchdown [m/s]")
    return _save_sweep(plt, fig, "figure2", title, outdir)


def figure3(rows: list[dict], outdir: pathlib.Path, title: str) -> pathlib.Path:
    """Figure 3: admissible descent velocities against k_fy."""
    plt = _pyplot()
    v, ok, k_fy = _column(rows, "descent_velocity_mps"), _column(rows, "admissible").astype(bool), _column(rows, "k_fy_npm")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.scatter(k_fy[~ok], v[~ok], s=8, color="0.85", label="not admissible")
    ax.scatter(k_fy[ok], v[ok], s=18, label="admissible")
    ax.set_xscale("log")
    ax.set_xlabel(r"$k_{fy}$ [N/m]")
    ax.set_ylabel("descent velocity at touchdown [m/s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save_sweep(plt, fig, "figure3", title, outdir)


def verdicts_figure(rows: list[dict], outdir: pathlib.Path, title: str) -> pathlib.Path:
    """The body's largest rise by verdict, and the peak torques, against descent velocity."""
    plt = _pyplot()
    v, rise, verdicts = _column(rows, "descent_velocity_mps"), _column(rows, "max_body_rebound_m"), _column(rows, "verdict")
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    colors = {"soft": "tab:green", "bounce": "tab:orange", "escape": "tab:red", "no_touchdown": "k"}
    for verdict, c in colors.items():
        sel = verdicts == verdict
        if sel.any():
            ax1.scatter(v[sel], rise[sel], s=12, color=c, label=verdict)
    ax1.set_yscale("symlog", linthresh=1e-3)
    ax1.set_ylabel("max body rise [m]")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.scatter(v, _column(rows, "peak_tau_hip_nm"), s=10, label=r"hip $\tau_1$")
    ax2.scatter(v, _column(rows, "peak_tau_knee_nm"), s=10, label=r"knee $\tau_2$")
    ax2.set_ylabel("peak torque [N m]")
    ax2.set_xlabel("descent velocity at touchdown [m/s]")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    return _save_sweep(plt, fig, "verdicts", title, outdir)


def write_sweep_figures(rows: list[dict], outdir: pathlib.Path, title: str) -> list[pathlib.Path]:
    """Every figure of SWEEP_FIGURES into outdir."""
    return [figure2(rows, outdir, title), figure3(rows, outdir, title), verdicts_figure(rows, outdir, title)]
