"""A gain schedule against fixed gain sets over a range of descent velocities, with the navigation
estimate exact and off by given fractions (``lander-rt compare-schedule``, docs/schedule.md).

A comparison file (configs/schedules/compare_*.yaml) names a base scenario, the fixed gain sets,
the schedule, the descent velocities and the estimate's errors. Each landing is the robustness
study's (firmware_sim/studies/robustness.py, ``landing_scenario``) with every other quantity at the base
scenario's value: released ``release_gap_m`` above contact so as to touch down at the velocity,
run for the settle window, judged by the scenario's verdicts. A fixed set ignores the estimate, so
it flies each velocity once; the schedule flies each velocity with each error. Landings run on the
sweep's engine (resumable, on all cores or a Dask cluster).
"""
from __future__ import annotations

import functools
import hashlib
import json
import pathlib
from dataclasses import dataclass
from typing import Annotated

from pydantic import Field, model_validator

from firmware_sim.studies import budget

from firmware_sim.studies import engine

from firmware_sim import verdicts
from firmware_sim.studies import robustness as rb
from firmware_sim.studies import sweep as gain_sweep
from firmware_sim.leg.scenario import load_named, load_scenario
from firmware_sim.leg.simulate import EarlyVerdict, LockstepRun
from firmware_sim.studies.sweep import DescentVelocities, range_values
from lander_rt import config
from lander_rt.config import Schema, quantity
from lander_rt.loop import PERIOD_S
from lander_rt.schedule import load_schedule

SCHEDULE = "schedule"


class CompareConfig(Schema):
    """configs/schedules/compare_*.yaml. Paths are relative to this file."""

    description: str = Field("", description="what the comparison is for")
    scenario: str = Field(..., description="the base scenario (lander, ground, gravity, sensors, pose)")
    fixed: dict[str, str] = Field(..., min_length=1, max_length=16, description="fixed gain sets: name -> gains file")
    schedule: str = Field(..., description="the gain schedule file")
    descent_velocities: DescentVelocities = Field(..., description="velocities at touchdown: a list or a range "
                                                  "{start_mps, stop_mps, step_mps}")
    error_fractions: list[Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-0.9, le=10.0)]] = Field(
        [0.0], min_length=1, max_length=32, description="the estimate's relative errors the schedule flies (0: exact), "
        "each in [-0.9, 10] (+0.1: the estimate reads 10 % fast)")
    settle_window: rb.SettleWindow = Field(default_factory=rb.SettleWindow, description="time to come to rest")
    release_gap_m: float = quantity("m", "released this far above contact", default=0.01, gt=0.0, le=100.0)
    fall_height_m: float = quantity("m", "H of the escape velocity sqrt(2 g H)", default=10.0, gt=0.0, le=1e7)
    settle_hold_s: float = quantity("s", "early verdict: settled this long ends a landing", default=2.0, gt=0.0, le=1e4)

    @model_validator(mode="after")
    def _distinct_errors(self) -> "CompareConfig":
        try:
            config.distinct(self.error_fractions, "error")
        except ValueError as err:
            raise ValueError(f"error_fractions{err} (a repeat would count its landings twice)") from None
        return self


@dataclass(frozen=True)
class Comparison:
    path: pathlib.Path
    config: CompareConfig
    study: rb.Study              # a one-draw study at the base's values, holding every candidate

    def velocities(self) -> list[float]:
        v = self.config.descent_velocities
        return [float(x) for x in v] if isinstance(v, list) else range_values(v.start_mps, v.stop_mps, v.step_mps)

    def variants(self) -> list[tuple[str, float]]:
        """(candidate, error fraction): each fixed set once (error 0), the schedule with each error."""
        return [(name, 0.0) for name in self.config.fixed] + [(SCHEDULE, e) for e in self.config.error_fractions]

    def points(self) -> list[tuple[int, str, float, float]]:
        return [(i, name, e, v) for i, ((name, e), v) in
                enumerate((ve, v) for ve in self.variants() for v in self.velocities())]

    def draw(self, v: float, error: float) -> dict[str, float]:
        return {**rb.nominal_values(self.study.base), "descent_velocity_mps": v, "navigation_error_fraction": error}


def load_comparison(path: str | pathlib.Path) -> Comparison:
    path = pathlib.Path(path)
    cfg = config.load(CompareConfig, path)
    v = cfg.descent_velocities
    velocities = len(v) if isinstance(v, list) else budget.range_count(v.start_mps, v.stop_mps, v.step_mps)
    variants = len(cfg.fixed) + len(cfg.error_fractions)
    budget.check_landings(path, f"{variants} variants x {velocities:,} velocities", variants * velocities,
                          "the velocities (a larger step_mps)")
    base = load_named(path, "scenario", cfg.scenario, load_scenario)
    candidates = {name: load_named(path, f"fixed.{name}", f, config.load_gains) for name, f in cfg.fixed.items()}
    if SCHEDULE in candidates:
        raise config.ConfigError(str(path), [f"fixed.{SCHEDULE}: the name is the schedule's; name the set otherwise"])
    candidates[SCHEDULE] = load_named(path, "schedule", cfg.schedule, load_schedule)
    study_cfg = config.parse(rb.RobustnessConfig, {
        "scenario": str(base.path), "candidates": {k: "-" for k in candidates}, "samples": 1,
        "settle_window": cfg.settle_window.model_dump(), "release_gap_m": cfg.release_gap_m,
        "fall_height_m": cfg.fall_height_m, "settle_hold_s": cfg.settle_hold_s}, str(path))
    comparison = Comparison(path, cfg, rb.Study(path, study_cfg, base, candidates))
    g = base.scenario.gravity_mps2
    for v in comparison.velocities():
        if not v < 0.0 or v * v <= 2.0 * g * cfg.release_gap_m:
            raise config.ConfigError(str(path), [f"descent_velocities: {v:g} m/s cannot be the touchdown velocity of "
                                                 f"a release {cfg.release_gap_m:g} m above contact under gravity {g:g}"])
    return comparison


COLUMNS = ("index", "candidate", "error_fraction", "descent_velocity_mps", "verdict", "soft", "gain_band",
           "peak_tau_hip_nm", "peak_tau_knee_nm", "max_body_rebound_m", "max_foot_lift_m", "settle_time_s",
           "schedule_refused", "stop", "simulated_s", "landing_key")


def run_point(comp: Comparison, index: int, name: str, error: float, v: float) -> dict:
    study = comp.study
    c = study.config
    sc = rb.landing_scenario(study, comp.draw(v, error), study.candidates[name], 0,
                             f"{comp.path} ({name}, {v:g} m/s, error {error:g})")
    run = LockstepRun(sc, EarlyVerdict(c.fall_height_m, sc.scenario.verdict.max_foot_lift_m,
                                       sc.scenario.verdict.max_body_rise_m, c.settle_hold_s))
    run.run(run.n_ticks)
    s = run.summary()
    sched = s.get("schedule") or {}
    band = sched.get("latched_band")
    return {"index": index, "candidate": name, "error_fraction": error, "descent_velocity_mps": v,
            "verdict": s["verdict"], "soft": s["verdict"] == "soft",
            "gain_band": float("nan") if band is None else float(band),
            "peak_tau_hip_nm": s["peak_tau_hip_nm"], "peak_tau_knee_nm": s["peak_tau_knee_nm"],
            "max_body_rebound_m": s["max_body_rebound_m"], "max_foot_lift_m": s["max_foot_lift_m"],
            "settle_time_s": s["settle_time_s"], "schedule_refused": float(sched.get("refused", 0)),
            "stop": run.stop, "simulated_s": run.ticks * PERIOD_S}


def landing_key(comp: Comparison, name: str, error: float, v: float) -> str:
    study = comp.study
    c = study.config
    resolved = {"base": study.base.scenario.model_dump(exclude={"description", "lander", "gains", "ground"}),
                "lander": study.base.lander.model_dump(), "ground": study.base.ground.model_dump(),
                "candidate": rb.candidate_record(study.candidates[name]), "draw": comp.draw(v, error),
                "settings": [c.settle_window.model_dump(), c.release_gap_m, c.fall_height_m, c.settle_hold_s],
                "engine": [rb.ENGINE_VERSION, gain_sweep.ENGINE_VERSION, engine.package_version()]}
    return hashlib.sha256(json.dumps(resolved, sort_keys=True, default=repr).encode()).hexdigest()[:20]


@functools.lru_cache(maxsize=8)
def _cached(path: str) -> Comparison:
    return load_comparison(path)


def run_chunk(path: str, points: list[tuple]) -> list[dict]:
    comp = _cached(path)
    return [run_point(comp, *p) for p in points]


def run_comparison(comp: Comparison, outdir: pathlib.Path, workers=None, scheduler=None, progress=True,
                   report=None, finish=None) -> list[dict]:
    points = comp.points()
    keys = [landing_key(comp, name, e, v) for _, name, e, v in points]

    def table(known: dict[str, dict]) -> list[dict]:
        return [{**known[k], "index": i, "candidate": name, "error_fraction": e, "descent_velocity_mps": v}
                for (i, name, e, v), k in zip(points, keys)]

    return engine.fly(outdir, str(comp.path), points, keys, COLUMNS, table, run=run_chunk, workers=workers,
                          scheduler=scheduler, progress=progress, report=report, finish=finish)


def variant_label(name: str, error: float) -> str:
    return name if name != SCHEDULE else ("schedule, exact estimate" if error == 0.0 else
                                          f"schedule, estimate {error:+.0%}")


def comparison_summary(comp: Comparison, rows: list[dict], wall_s: float) -> dict:
    velocities = comp.velocities()
    out = {}
    for name, e in comp.variants():
        rs = [r for r in rows if r["candidate"] == name and r["error_fraction"] == e]
        soft = [r["descent_velocity_mps"] for r in rs if r["soft"]]
        out[variant_label(name, e)] = {
            "candidate": name, "error_fraction": e, "landings": len(rs), "soft": len(soft),
            "soft_velocities": gain_sweep.velocity_set_text(soft, velocities),
            "verdicts": {v: sum(r["verdict"] == v for r in rs) for v in verdicts.TABLE_ORDER},
            "max_peak_tau_knee_nm": max((r["peak_tau_knee_nm"] for r in rs), default=float("nan")),
            "refused": int(sum(r["schedule_refused"] for r in rs))}
    sched = comp.study.candidates[SCHEDULE]
    return {"comparison": str(comp.path), "velocities": [velocities[0], velocities[-1], len(velocities)],
            "band_edges_mps": sched.edges, "variants": out, "wall_s": wall_s}


def comparison_table(summary: dict) -> str:
    lines = ["| gains | soft / landings | soft descent velocities (m/s) | bounce | escape | peak knee torque (N m) |",
             "|---|---|---|---|---|---|"]
    for label, v in summary["variants"].items():
        lines.append(f"| {label} | {v['soft']} / {v['landings']} | {v['soft_velocities']} | {v['verdicts']['bounce']} "
                     f"| {v['verdicts']['escape']} | {v['max_peak_tau_knee_nm']:.0f} |")
    return "\n".join(lines) + "\n"


def comparison_figure(summary: dict, rows: list[dict]):
    """Top: each variant's verdict at each descent velocity; bottom: its peak knee torque. The
    schedule's band edges dashed."""
    from firmware_sim.plotting import pyplot

    plt = pyplot()
    labels = list(summary["variants"])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(12, 8), sharex=True,
                                      gridspec_kw={"height_ratios": [1.1, 1.0]})
    seen = set()
    for y, label in enumerate(labels):
        v = summary["variants"][label]
        rs = [r for r in rows if r["candidate"] == v["candidate"] and r["error_fraction"] == v["error_fraction"]]
        for verdict in verdicts.TABLE_ORDER:
            xs = [r["descent_velocity_mps"] for r in rs if r["verdict"] == verdict]
            if xs:
                top.scatter(xs, [y] * len(xs), color=verdicts.COLOURS[verdict], s=40, marker="s",
                            label=verdict if verdict not in seen else None)
                seen.add(verdict)
        line, = bottom.plot([r["descent_velocity_mps"] for r in rs], [r["peak_tau_knee_nm"] for r in rs],
                            marker=".", label=label)
    top.set_yticks(range(len(labels)), labels)
    top.set_ylim(-0.6, len(labels) - 0.4)
    top.invert_yaxis()
    top.set_title("verdict at each descent velocity (every other quantity at the base scenario's value)")
    top.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small")
    bottom.set_ylabel("peak knee torque |tau_2| (N m)")
    bottom.set_xlabel("descent velocity at touchdown (m/s)")
    bottom.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small")
    bottom.grid(alpha=0.3)
    for ax in (top, bottom):
        for i, e in enumerate(summary["band_edges_mps"]):
            ax.axvline(e, color="gray", ls="--", lw=0.8, label="schedule's band edges" if ax is bottom and i == 0 else None)
    bottom.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small")
    fig.suptitle(f"A gain schedule against fixed gains: {pathlib.Path(summary['comparison']).name}")
    fig.tight_layout()
    return fig
