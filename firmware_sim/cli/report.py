"""Landing reports: the time series as CSV, the summary as JSON and text, and the figures
(firmware_sim/leg/figures.py) beside them."""
from __future__ import annotations

import json
import math
import pathlib

import numpy as np

from firmware_sim.leg.figures import FIGURES, write_landing_figures
from firmware_sim.leg.landing import INTEGER_COLUMNS, Landing
from firmware_sim.tripod.scenario import direction_text



def write_series_csv(landing: Landing, path: pathlib.Path, integer_columns=INTEGER_COLUMNS) -> None:
    """Every tick, one row; column names carry their units (t_s, y_b_m, tau_hip_nm, ...)."""
    names = list(landing.series)
    data = np.column_stack([landing.series[n].astype(np.float64) for n in names])
    fmt = ["%d" if n in integer_columns else "%.10g" for n in names]
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt=fmt)


def read_series_csv(path: pathlib.Path) -> dict[str, np.ndarray]:
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {n: data[n] for n in data.dtype.names}


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    return v


def write_summary_json(landing: Landing, path: pathlib.Path) -> None:
    path.write_text(json.dumps({k: _json_value(v) for k, v in landing.summary.items()}, indent=2) + "\n")


def _quantity(s: dict, key: str, unit: str, fmt: str = ".4g") -> str:
    """A summary's value with its unit, '-' where there is none."""
    v = s[key]
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:{fmt}} {unit}"


def summary_text(landing: Landing) -> str:
    s = landing.summary

    def f(key: str, unit: str, fmt: str = ".4g") -> str:
        return _quantity(s, key, unit, fmt)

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
    lines += schedule_lines(s)
    return "\n".join(lines)


def schedule_lines(s: dict) -> list[str]:
    """A scheduled landing's line of summary.txt (none without a schedule)."""
    sched = s.get("schedule")
    if sched is None:
        return []
    latched = (f"band {sched['latched_band']} latched at {sched['latched_time_s']:.3f} s"
               if sched["latched_band"] is not None else "never latched")
    return [f"gain schedule       {sched['file']}: {latched}; band now {sched['band']}, "
            f"{sched['switches']} switch(es), {sched['refused']} request(s) refused, "
            f"{sched['out_of_table']} estimate(s) outside the table; the estimate off by "
            f"{sched['error_fraction'] * 100:+g} %, {sched['delay_ticks']} tick(s) late"]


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


def write_plant_run(landing: Landing | None, log: np.ndarray, plant_report: dict, outdir: pathlib.Path,
                    integer_columns=INTEGER_COLUMNS) -> None:
    """A plant emulator's run: log.npy (the exact rows, for comparisons), plant.json (the
    emulator's report and the landing's summary) and series.csv; without a landing (a run the
    node abandoned) no series and a null summary: no verdict. integer_columns: the series'
    (a tripod's are tripod_landing.INTEGER_COLUMNS)."""
    outdir.mkdir(parents=True, exist_ok=True)
    np.save(outdir / "log.npy", log)
    if landing is not None:
        write_series_csv(landing, outdir / "series.csv", integer_columns)
    summary = None if landing is None else {k: _json_value(v) for k, v in landing.summary.items()}
    out = {"plant": plant_report, "summary": summary}
    (outdir / "plant.json").write_text(json.dumps(out, indent=2, default=str) + "\n")


# ---------------------------------------------------------------------- a tripod's run
TRIPOD_FILES = ("series.csv", "summary.json", "summary.txt", "tripod.gif", "tripod_still.png",
                *(f"{k}.png" for k in ("tripod_body", "tripod_feet", "tripod_torques")))


def _legs(values, fmt: str, unit: str) -> str:
    return " / ".join("-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:{fmt}}" for v in values) \
        + f" {unit} (legs 0 / 1 / 2)"


def _finite(v) -> bool:
    """A number, not NaN, nor the null a summary read back from JSON has in its place."""
    return isinstance(v, (int, float)) and math.isfinite(v)


def tripod_summary_text(landing: Landing) -> str:
    s = landing.summary

    def f(key: str, unit: str, fmt: str = ".4g") -> str:
        return _quantity(s, key, unit, fmt)

    policy = s["leg_fault_policy"] or "the node's"  # null: a plant over CAN, which does not know the node's
    lines = [
        f"scenario            {s['scenario']} (tripod, {s['contact_law']}, leg fault policy {policy})",
        f"verdict             {s['verdict'].upper()}"
        + (f" at {f('diverged_at_s', 's', '.3f')}" if s["verdict"] == "diverged" else "")
        + (f" ({s['tip_over_rule']} at {f('tip_over_time_s', 's', '.2f')})" if s["verdict"] == "tip_over" else ""),
        f"release             body at {f('release_body_height_m', 'm')} (whole CoM {f('release_com_height_m', 'm')}), "
        f"velocity {s['release_velocity_mps']} m/s, "
        f"tilt {s['release_tilt_deg']:g} deg toward {direction_text(s['release_tilt_toward'])}, slope "
        f"{s['slope_deg']:g} deg" + (f" down toward azimuth {s['slope_azimuth_deg']:g} deg"
                                     if s.get("slope_azimuth_deg") else ""),
        f"first touchdown     leg {s['first_leg_down']} at {f('touchdown_time_s', 's', '.3f')}, CoM at "
        f"{f('descent_velocity_mps', 'm/s')}; feet at {_legs(s['foot_touchdown_time_s'], '.3f', 's')}",
        f"max CoM rise        {s['max_com_rise_m'] * 1e3:.1f} mm above its first-touchdown height",
        f"max foot lift       {_legs([v * 1e3 if v is not None else None for v in s['max_foot_lift_m']], '.1f', 'mm')}",
        f"liftoffs            {s['liftoffs']} per foot, {s['flights']} flight(s) with every foot up",
        f"tilt                at most {f('max_tilt_deg', 'deg', '.1f')} from the ground normal; CoM outside the "
        f"feet's triangle at most {f('max_outside_triangle_s', 's', '.2f')} at a stretch",
        f"slip                {_legs(s['max_slip_m'], '.3f', 'm')}",
        f"peak hip torque     {_legs(s['peak_tau_hip_nm'], '.0f', 'N m')}",
        f"peak knee torque    {_legs(s['peak_tau_knee_nm'], '.0f', 'N m')}",
        f"peak normal force   {_legs(s['peak_normal_force_n'], '.0f', 'N')}",
        f"settle time         {f('settle_time_s', 's', '.3f')} after the first touchdown",
        f"controller          active from {f('activation_time_s', 's', '.3f')}"
        + (f", leg {s['first_fault_leg']} FAULT {s['first_fault']} at {f('first_fault_time_s', 's', '.3f')}"
           if s["first_fault"] != "NONE" else ", no fault") + f", at the end {s['final_lifecycle']}",
        f"airborne CoM speed  {f('max_airborne_com_velocity_mps', 'm/s')} against escape "
        f"{f('escape_velocity_mps', 'm/s')} (H = {f('fall_height_m', 'm')})",
        f"{'rest' if _finite(s['settle_time_s']) else 'end (not at rest)'}".ljust(20)
        + f"tilted {f('final_tilt_deg', 'deg', '.2f')} from the ground normal "
        f"({f('final_tilt_from_vertical_deg', 'deg', '.2f')} from the vertical), CoM at {f('final_com_height_m', 'm')}, "
        f"|v| = {f('final_com_speed_mps', 'm/s', '.3g')}, |omega| = {f('final_rate_radps', 'rad/s', '.3g')}, feet down "
        f"{s['final_feet_down']}",
    ]
    lines += schedule_lines(s)
    if s["verdict"] != "soft" and s["not_soft_because"]:
        lines.append("not soft because    " + "; ".join(s["not_soft_because"]))
    return "\n".join(lines)


def write_tripod_all(landing: Landing, outdir: pathlib.Path, figures: bool = True,
                     animate: bool = False, progress: bool = False) -> dict[str, pathlib.Path]:
    """series.csv, summary.json, summary.txt, the figures and (animate) tripod.gif with a still."""
    from firmware_sim.tripod.figures import write_animation, write_still, write_tripod_figures
    from firmware_sim.tripod.landing import INTEGER_COLUMNS as TRIPOD_INTEGER_COLUMNS

    outdir.mkdir(parents=True, exist_ok=True)
    out = {"series": outdir / "series.csv", "summary": outdir / "summary.json", "text": outdir / "summary.txt"}
    write_series_csv(landing, out["series"], TRIPOD_INTEGER_COLUMNS)
    write_summary_json(landing, out["summary"])
    out["text"].write_text(tripod_summary_text(landing) + "\n")
    if figures:
        for p in write_tripod_figures(landing, outdir):
            out[p.stem] = p
    if animate:
        out["animation"] = write_animation(landing, outdir / "tripod.gif", progress)
        t_td = landing.summary["touchdown_time_s"]
        out["still"] = write_still(landing, outdir / "tripod_still.png",
                                   (t_td if math.isfinite(t_td) else 0.0) + 1.0)
    return out
