"""Figures of a tripod landing, and its animation.

Each figure is built by a function that returns the matplotlib Figure (tests inspect its axes)
and saved by ``write_tripod_figures``; ``write_animation`` writes the GIF of ``--animate``.
What each must show:

- every panel has its x-axis label, the first touchdown marked and named in its legend (and a
  leg's first fault);
- body: the body's and the whole CoM's height, the tilt from the ground normal against the
  tip-over angle, and the body rates an IMU gives; the rest attitude in the title;
- feet: each foot's normal force (its peak marked) and lift (mm, the soft bound dashed), around
  the landing;
- torques: the six torques over the run and tens of milliseconds around the first touchdown,
  each leg's peaks marked, the actuator limits dashed;
- the animation: body and legs in 3D with the ground, at most MAX_FRAMES frames, the time and
  the slow-motion factor written on every frame.
"""
from __future__ import annotations

import math
import os
import pathlib

import numpy as np

from firmware_sim.plotting import pyplot, save_figure
from firmware_sim.leg.landing import Landing
from firmware_sim.plant.tripod import LEGS

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green")
TORQUE_ZOOM_S = (-0.01, 0.08)   # around the first touchdown, s (90 ms)
MAX_FRAMES = 300
FRAME_S = 0.1                   # each frame shown this long (10 frames/s)


def _finite(v) -> float | None:
    return v if v is not None and isinstance(v, (int, float)) and math.isfinite(v) else None


LEG_STYLES = ({"color": "tab:blue", "ls": "-"}, {"color": "tab:orange", "ls": "-"},
              {"color": "tab:green", "ls": (0, (4, 3))})  # leg 2 dashed: over a mirror-identical leg 1, both show
TIME_TICKS = (0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)


def _marks(ax, landing: Landing, legend_loc: str = "best", log_time: bool = True) -> None:
    """The first touchdown and a fault marked; the time axis linear to 1 s, then logarithmic (the
    impacts and the settling both show); the x label, a grid, a legend naming what is marked."""
    s = landing.summary
    t_td = _finite(s["touchdown_time_s"])
    if t_td is not None:
        ax.axvline(t_td, color="0.5", lw=0.8, ls="--", label=f"first touchdown (leg {s['first_leg_down']}) {t_td:.3f} s")
    t_fault = _finite(s.get("first_fault_time_s"))
    if t_fault is not None:
        ax.axvline(t_fault, color="tab:red", lw=0.8, ls=":",
                   label=f"leg {s['first_fault_leg']} FAULT {s['first_fault']} {t_fault:.3f} s")
    if log_time:
        ax.set_xscale("symlog", linthresh=1.0, linscale=1.0)
        t_end = float(landing.series["t_s"][-1])
        ticks = [v for v in TIME_TICKS if v <= t_end / 1.3 or v == 0.0] + [t_end]  # no two labels on one spot
        ax.set_xticks(ticks)
        ax.set_xticklabels([f"{v:g}" if v != t_end else f"{t_end:.0f}" for v in ticks], fontsize=7)
        ax.set_xlim(0.0, t_end)
    ax.set_xlabel("time [s] (linear to 1 s, then logarithmic)" if log_time else "time [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc=legend_loc)


def _settled(landing: Landing) -> bool:
    return _finite(landing.summary.get("settle_time_s")) is not None


def _end_words(landing: Landing) -> str:
    """'at rest' only for a landing that settled; otherwise what the end is: 'at the end'."""
    return "at rest" if _settled(landing) else "at the end (not at rest)"


def body(landing: Landing):
    """(a) heights, (b) tilt from the ground normal, (c) body rates (the IMU's gyro)."""
    plt, s, m = pyplot(), landing.series, landing.summary
    t = s["t_s"]
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(7, 9))
    ax1.plot(t, s["body_y_m"], lw=1.2, label="body CoM height")
    ax1.plot(t, s["com_y_m"], lw=1.0, label="whole lander's CoM height")
    h_td = _finite(m["touchdown_com_height_m"])
    if h_td is not None:
        ax1.axhline(h_td, color="0.3", lw=0.6, ls="-.", label=f"CoM at first touchdown {h_td:.3f} m")
        i = int(np.argmax(np.where(t >= m["touchdown_time_s"], s["com_y_m"], -np.inf)))
        ax1.plot(t[i], s["com_y_m"][i], "v", color="tab:red", ms=7,
                 label=f"largest CoM rise {m['max_com_rise_m'] * 1e3:.1f} mm at {t[i]:.2f} s")
    strike = _finite(m.get("body_strike_time_s"))
    if strike is not None:
        ax1.axvline(strike, color="tab:brown", lw=0.8, ls="-.", label=f"body strikes the ground {strike:.2f} s")
    ax1.set_ylabel("height [m]")
    ax1.set_title("(a) heights", fontsize=9)
    _marks(ax1, landing)
    ax2.plot(t, np.degrees(s["tilt_rad"]), lw=1.2, color="tab:purple", label="body axis from the ground normal")
    ax2.axhline(landing.scenario.scenario.verdict.tip_angle_deg, color="tab:red", lw=0.8, ls="--",
                label=f"tip-over angle {landing.scenario.scenario.verdict.tip_angle_deg:g} deg")
    ax2.set_ylabel("tilt [deg]")
    ax2.set_title(f"(b) tilt: at most {m['max_tilt_deg']:.1f} deg, {_end_words(landing)} {m['final_tilt_deg']:.2f} deg",
                  fontsize=9)
    _marks(ax2, landing)
    for axis, color in zip("xyz", LEG_COLORS):
        ax3.plot(t, s[f"rate_{axis}_radps"] * 1e3, lw=0.9, color=color, label=rf"$\omega_{axis}$ (body frame)")
    ax3.set_ylabel("body rate [mrad/s]")
    ax3.set_title("(c) what an IMU's gyro gives (logged; the law does not use it)", fontsize=9)
    _marks(ax3, landing)
    return fig


def _landing_window(landing: Landing) -> tuple[float, float]:
    t = landing.series["t_s"]
    t_td = _finite(landing.summary["touchdown_time_s"])
    return (t[0], t[-1]) if t_td is None else (max(t[0], t_td - 0.5), t[-1])


def feet(landing: Landing):
    """(a) each foot's normal force, its peak marked; (b) each foot's lift above its ground."""
    plt, s, m = pyplot(), landing.series, landing.summary
    t = s["t_s"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7.5))
    for i, style in enumerate(LEG_STYLES):
        f = s[f"leg{i}_f_normal_n"]
        ax1.plot(t, f, lw=1.0, **style, label=f"foot {i}")
        k = int(np.argmax(f))
        ax1.plot(t[k], f[k], "o", color=style["color"], ms=6 - i, label=f"foot {i} peak {f[k]:.0f} N at {t[k]:.3f} s")
    ax1.set_ylabel("normal force $f_{imp}$ [N]")
    ax1.set_title("(a) normal force on each foot", fontsize=9)
    _marks(ax1, landing)
    bound = landing.scenario.scenario.verdict.max_foot_lift_m * 1e3
    for i, style in enumerate(LEG_STYLES):
        ax2.plot(t, s[f"leg{i}_foot_lift_m"] * 1e3, lw=1.0, **style,
                 label=f"foot {i}: at most {m['max_foot_lift_m'][i] * 1e3:.1f} mm after its touchdown")
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.axhline(bound, color="tab:red", lw=0.8, ls="--", label=f"soft bound {bound:g} mm")
    # The range holds each foot's lift after its own touchdown: its descent before would squash the lifts.
    lifts = np.concatenate([s[f"leg{i}_foot_lift_m"][t >= m["foot_touchdown_time_s"][i]] for i in range(LEGS)
                            if _finite(m["foot_touchdown_time_s"][i]) is not None] or [np.zeros(1)]) * 1e3
    ax2.set_ylim(min(-5.0, 1.1 * lifts.min()), max(2 * bound, min(1.1 * lifts.max(), 20 * bound)))
    ax2.set_ylabel("foot lift [mm]")
    ax2.set_title("(b) each foot above its ground (< 0: in it); the range: each after its own touchdown", fontsize=9)
    _marks(ax2, landing)
    return fig


def torques(landing: Landing):
    """The six torques: hip and knee over the run with each leg's peak (a, b), and 90 ms around the
    first touchdown (c, d); an actuator limit drawn where a torque comes within half of it."""
    plt, s, m = pyplot(), landing.series, landing.summary
    t = s["t_s"]
    limits = landing.scenario.lander.torque_limits
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    t_td = _finite(m["touchdown_time_s"])
    for col, (joint, limit) in enumerate((("hip", limits.hip_nm), ("knee", limits.knee_nm))):
        peak = max(np.abs(s[f"leg{i}_tau_{joint}_nm"]).max() for i in range(LEGS))
        for row, zoomed in enumerate((False, True)):
            ax = axes[row][col]
            window = (t >= t_td + TORQUE_ZOOM_S[0]) & (t <= t_td + TORQUE_ZOOM_S[1]) if zoomed and t_td is not None \
                else np.ones_like(t, dtype=bool)
            for i, style in enumerate(LEG_STYLES):
                tau = s[f"leg{i}_tau_{joint}_nm"]
                ax.plot(t, tau, lw=1.0, **style, label=f"leg {i}")
                if window.any():
                    k = int(np.flatnonzero(window)[np.argmax(np.abs(tau[window]))])
                    ax.plot(t[k], tau[k], "o", color=style["color"], ms=6 - i,
                            label=f"leg {i} peak {tau[k]:.0f} N m at {t[k]:.3f} s"
                            + (" (in this window)" if zoomed else ""))
            if peak >= 0.5 * limit:
                for sign in (1, -1):
                    ax.axhline(sign * limit, color="tab:red", lw=0.8, ls="--",
                               label=f"actuator limit {limit:g} N m" if sign == 1 else None)
            ax.set_ylim(-1.25 * max(peak, 1.0, limit if peak >= 0.5 * limit else 0.0),
                        1.25 * max(peak, 1.0, limit if peak >= 0.5 * limit else 0.0))
            ax.set_ylabel(rf"$\tau_{{{joint}}}$ [N m]")
            note = "" if peak >= 0.5 * limit else f"; limit {limit:g} N m, not approached"
            if zoomed and t_td is not None:
                ax.set_xlim(t_td + TORQUE_ZOOM_S[0], t_td + TORQUE_ZOOM_S[1])
                ax.set_title(f"({'abcd'[2 * row + col]}) {joint}, 90 ms around the first touchdown{note}", fontsize=9)
                _marks(ax, landing, "lower right", log_time=False)
            else:
                ax.set_title(f"({'abcd'[2 * row + col]}) {joint}, the run{note}", fontsize=9)
                _marks(ax, landing, "upper right")
    return fig


TRIPOD_FIGURES = {
    "tripod_body": ("Tripod: body height, tilt and rates", body),
    "tripod_feet": ("Tripod: each foot's normal force and lift", feet),
    "tripod_torques": ("Tripod: the six joint torques", torques),
}


def _title(landing: Landing) -> str:
    m = landing.summary
    policy = m["leg_fault_policy"] or "the node's policy"  # null: a plant over CAN, which does not know it
    return (f"{m['scenario']}: {m['verdict']} ({policy}); {_end_words(landing)} tilted "
            f"{m['final_tilt_deg']:.2f} deg from the ground normal, CoM at {m['final_com_height_m']:.3f} m")


def write_tripod_figures(landing: Landing, outdir: pathlib.Path) -> list[pathlib.Path]:
    """Every figure of TRIPOD_FIGURES into outdir, as KEY.png."""
    return [save_figure(build(landing), caption, _title(landing), outdir / f"{key}.png")
            for key, (caption, build) in TRIPOD_FIGURES.items()]


# ---------------------------------------------------------------------- the animation
def _frames(landing: Landing) -> np.ndarray:
    """The ticks shown: at most MAX_FRAMES, evenly spaced in time from shortly before touchdown."""
    t = landing.series["t_s"]
    lo, hi = _landing_window(landing)
    start = int(np.searchsorted(t, lo))
    return np.unique(np.linspace(start, len(t) - 1, min(MAX_FRAMES, len(t) - start)).round().astype(int))


def slow_motion_factor(landing: Landing, frames: np.ndarray) -> float:
    """Playback time over simulated time (> 1: slow motion; < 1: faster than real time)."""
    t = landing.series["t_s"]
    simulated = (t[frames[-1]] - t[frames[0]]) / max(len(frames) - 1, 1)
    return FRAME_S / simulated if simulated > 0 else 1.0


def _points(landing: Landing, k: int, plant) -> np.ndarray:
    """[leg][hip, knee, foot][xyz] at tick k: the plant's own kinematics at the logged pose."""
    s = landing.series
    plant.reset([s[f"body_{a}_m"][k] for a in "xyz"], [s[f"attitude_{a}"][k] for a in "wxyz"],
                q=[s[f"leg{i}_q{j}_rad"][k] for i in range(LEGS) for j in (1, 2)])
    return plant.points()


class _Scene:
    """Body and legs drawn in 3D over the ground, in fixed axes that hold every frame."""

    def __init__(self, landing: Landing, ticks: np.ndarray):
        from firmware_sim.plant.tripod import TripodPlant

        s = landing.series
        plant = TripodPlant(landing.scenario.model())
        self.landing, self.ticks = landing, ticks
        self.points = np.array([_points(landing, k, plant) for k in ticks])
        # The drawing is the simulated lander: its feet are the logged ones.
        logged = np.array([[[s[f"leg{i}_foot_{a}_m"][k] for a in "xyz"] for i in range(LEGS)] for k in ticks])
        if not np.allclose(self.points[:, :, 2, :], logged, atol=1e-6):
            raise RuntimeError("the drawing's feet differ from the logged ones")
        every = self.points.reshape(-1, 3)
        self.span = np.ptp(every, axis=0).max() / 2 + 0.3
        self.centre = (every.max(axis=0) + every.min(axis=0)) / 2
        n = np.asarray(plant.model.ground_normal)
        c, h = self.centre, self.span
        self.gx, self.gz = np.meshgrid(np.linspace(c[0] - h, c[0] + h, 2), np.linspace(c[2] - h, c[2] + h, 2))
        self.gy = -(n[0] * self.gx + n[2] * self.gz) / n[1]

    def draw(self, ax, j: int, title: str) -> None:
        """The first frame: the ground, the axes, one line per leg and the body (later frames: update)."""
        c, h = self.centre, self.span
        ax.plot_surface(self.gx, self.gz, self.gy, color="0.75", alpha=0.35)  # matplotlib's z is up: (x, z, y)
        self.lines = [ax.plot([], [], [], color="k", lw=2.5, label="body (the hips)")[0]]
        self.lines += [ax.plot([], [], [], color=color, lw=2, marker="o", ms=3, label=f"leg {i}")[0]
                       for i, color in enumerate(LEG_COLORS)]
        ax.set_xlim(c[0] - h, c[0] + h)
        ax.set_ylim(c[2] - h, c[2] + h)
        ax.set_zlim(c[1] - h, c[1] + h)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        ax.set_zlabel("y, up [m]")
        ax.legend(fontsize=7, loc="upper left")
        self.update(ax, j, title)

    def update(self, ax, j: int, title: str) -> None:
        p = self.points[j]
        hips = np.vstack([p[:, 0], p[:1, 0]])
        self.lines[0].set_data_3d(hips[:, 0], hips[:, 2], hips[:, 1])
        for i in range(LEGS):
            self.lines[i + 1].set_data_3d(p[i, :, 0], p[i, :, 2], p[i, :, 1])
        ax.set_title(title, fontsize=9)


def write_animation(landing: Landing, path: pathlib.Path, progress: bool = False) -> pathlib.Path:
    """The landing as a GIF (Pillow): body and legs in 3D, the time and slow-motion factor on every frame."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    frames = _frames(landing)
    factor = slow_motion_factor(landing, frames)
    speed = f"slow motion x{factor:.1f}" if factor >= 1 else f"{1 / factor:.1f}x faster than real time"
    scene = _Scene(landing, frames)
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    t = landing.series["t_s"]

    def title(j: int) -> str:
        return f"{landing.summary['scenario']}: t = {t[frames[j]]:.2f} s ({speed})"

    scene.draw(ax, 0, title(0))
    anim = FuncAnimation(fig, lambda j: scene.update(ax, j, title(j)), frames=len(frames), blit=False)
    partial = path.with_name(f".{path.name}.{os.getpid()}.tmp.gif")
    try:
        bar = None
        if progress:
            from tqdm import tqdm

            from lander_rt.outputs import ProgressStream
            bar = tqdm(total=len(frames), unit="frame", desc="tripod.gif", leave=False, file=ProgressStream())
        anim.save(partial, writer=PillowWriter(fps=round(1 / FRAME_S)),
                  progress_callback=(lambda i, n: bar.update(1)) if bar is not None else None)
        if bar is not None:
            bar.close()
        os.replace(partial, path)
    finally:
        plt.close(fig)
        partial.unlink(missing_ok=True)
    return path


def write_still(landing: Landing, path: pathlib.Path, t_s: float) -> pathlib.Path:
    """One frame of the animation at t_s, as a PNG."""
    plt = pyplot()
    t = landing.series["t_s"]
    k = int(np.clip(np.searchsorted(t, t_s), 0, len(t) - 1))
    scene = _Scene(landing, np.array([k]))
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    scene.draw(ax, 0, f"t = {t[k]:.2f} s")
    return save_figure(fig, "Tripod", f"{landing.summary['scenario']}: {landing.summary['verdict']}", path)
