"""Landing reports: the time series as CSV, the summary as JSON and text, and the figures
(firmware_sim/figures.py) beside them."""
from __future__ import annotations

import json
import math
import pathlib

import numpy as np

from firmware_sim.figures import FIGURES, write_landing_figures
from firmware_sim.landing import INTEGER_COLUMNS, Landing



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
        for p in write_landing_figures(landing, outdir):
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
