"""Gains chosen to land across the uncertainty: scipy's differential evolution over a robustness study.

An optimisation file (configs/robustness/optimize_*.yaml) names a robustness study (its scenario and
distributions), the draws the optimiser sees (``samples`` from ``seed``: common random numbers, the
same draws for every evaluation, and never the study's own, so that the study's 2000 are a fresh
sample to judge the result on), the impedance parameters to choose with their bounds (searched in
log10; m_fx and m_fy fixed at the start set's 10 kg as in the paper unless named), and the objective:

- ``maximize: p_soft``: the largest P(soft); ties (P(soft) moves in steps of 1/samples) broken toward
  a lower 95th percentile of the knee's peak torque, by less than one step, so a set with a higher
  P(soft) always wins;
- ``minimize: knee_torque_p95_nm`` with ``p_soft_at_least``: the lowest 95th percentile of the knee's
  peak torque among sets that reach the bound; below it, the shortfall ranks.

Why differential evolution (scipy.optimize.differential_evolution, no new dependency): it only
compares a trial with its parent (``<=``), never a gradient, so the piecewise-constant objective that
common random numbers give is no obstacle; a tie accepts the trial, so the population keeps moving
across a plateau; a whole generation is evaluated at once (``updating='deferred'``), which is how
the sweep's engine flies it in parallel. Polishing is off (L-BFGS-B sees a zero gradient on a
plateau). The start set is the initial population's first member (``x0``), so the result is never
worse than it on the optimiser's draws. Every landing goes into the folder's record: an interrupted
run resumes (the optimiser is seeded, so it asks for the same landings again and they are reused).
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from firmware_sim.studies import budget

from firmware_sim.studies import engine
from firmware_sim.studies import robustness as rb
from firmware_sim.studies import tripod_robustness as trb
from firmware_sim.leg.scenario import load_named
from lander_rt import config
from lander_rt.config import Schema, quantity

SEARCHABLE = tuple(k for k, f in config.GainsConfig.model_fields.items() if f.annotation is float)  # every gain of the schema


class Bound(Schema):
    """A searched parameter's range, searched uniformly in log10."""

    min: float = quantity("-", "lowest value (> 0)", gt=0.0, le=1e9)
    max: float = quantity("-", "highest value", gt=0.0, le=1e9)

    @model_validator(mode="after")
    def _ordered(self) -> "Bound":
        if not self.min < self.max:
            raise ValueError(f"min = {self.min:g} must be below max = {self.max:g}")
        return self


class Objective(Schema):
    """maximize: p_soft; or minimize: knee_torque_p95_nm with p_soft_at_least."""

    maximize: Literal["p_soft"] | None = Field(None, description="p_soft: the largest P(soft)")
    minimize: Literal["knee_torque_p95_nm"] | None = Field(
        None, description="knee_torque_p95_nm: the 95th percentile of the knee's peak |tau_2| over the draws")
    p_soft_at_least: float | None = quantity("1", "minimize: the P(soft) a set must reach", default=None, gt=0.0, le=1.0)

    @model_validator(mode="after")
    def _one(self) -> "Objective":
        if (self.maximize is None) == (self.minimize is None):
            raise ValueError("name one of maximize: p_soft or minimize: knee_torque_p95_nm")
        if self.minimize is not None and self.p_soft_at_least is None:
            raise ValueError("minimize needs p_soft_at_least (the P(soft) bound)")
        if self.maximize is not None and self.p_soft_at_least is not None:
            raise ValueError("p_soft_at_least goes with minimize, not maximize")
        return self


class Optimizer(Schema):
    """Differential evolution's budget."""

    evaluations: int = quantity("1", "gain sets evaluated at most (population x generations)", default=240,
                                ge=4, le=100_000)
    population: int = quantity("1", "gain sets per generation", default=24, ge=4, le=10_000)
    seed: int = quantity("1", "the optimiser's seed (mutation, crossover, initial population)", default=0,
                         ge=0, le=2**32 - 1)


KNOWN_UNCERTAIN = tuple(dict.fromkeys((*rb.PARAMETERS, *trb.PARAMETERS)))  # either kind's uncertain quantities


def study_kind(study: rb.Study):
    """The module that flies a study of this kind: robustness (a single leg's) or tripod_robustness."""
    return trb if study.kind == "tripod" else rb


def load_study(path: pathlib.Path) -> rb.Study:
    """A robustness file of either kind (a tripod's names tripod_scenario:)."""
    return trb.load_study(path) if trb.is_tripod_study(path) else rb.load_study(path)


class OptimizeConfig(Schema):
    """configs/robustness/optimize_*.yaml. Paths are relative to this file."""

    description: str = Field("", description="what the optimisation is for")
    study: str = Field(..., description="the robustness study whose scenario and distributions are optimised over "
                       "(a single leg's or a tripod's: then the gains of every leg)")
    start: str = Field(..., description="the gains file the search starts from; parameters not searched keep its values")
    samples: int = quantity("1", "draws each evaluation flies (the same for every evaluation)", default=200,
                            ge=1, le=10**6)
    seed: int = quantity("1", "seed of the optimiser's draws (must differ from the study's)", default=1,
                         ge=0, le=2**32 - 1)
    parameters: dict[str, Bound] = Field(..., min_length=1, description=f"searched: any of {', '.join(SEARCHABLE)}")
    uncertainty: dict[str, rb.Distribution] = Field(
        default_factory=dict, description="distributions replacing the study's (e.g. one band's descent velocities "
        "for a gain schedule)")
    objective: Objective = Field(default_factory=lambda: Objective(maximize="p_soft"), description="what is optimised")
    optimizer: Optimizer = Field(default_factory=Optimizer, description="the budget")

    @model_validator(mode="after")
    def _known(self) -> "OptimizeConfig":
        config.require_known_keys(self.parameters, SEARCHABLE, "parameters")
        config.require_known_keys(self.uncertainty, KNOWN_UNCERTAIN, "uncertainty")  # the study's kind: at load
        return self


@dataclass(frozen=True)
class Optimization:
    path: pathlib.Path
    config: OptimizeConfig
    study: rb.Study               # the optimiser's draws (samples, seed of this file), no candidates of its own
    start: config.GainsConfig

    @property
    def names(self) -> list[str]:
        return [k for k in SEARCHABLE if k in self.config.parameters]

    def bounds(self) -> list[tuple[float, float]]:
        return [(math.log10(self.config.parameters[k].min), math.log10(self.config.parameters[k].max))
                for k in self.names]

    def gains(self, x: np.ndarray) -> config.GainsConfig:
        """The gain set of a point in the search space (log10 of each searched parameter)."""
        start = self.start.model_dump()
        # The start set itself stays exact (10 ** log10(8) is 7.999999999999999).
        values = {**start, **{k: start[k] if start[k] > 0 and v == math.log10(start[k]) else float(10.0 ** v)
                              for k, v in zip(self.names, x)}}
        return config.parse(config.GainsConfig, values, f"{self.path} (a searched set)")

    def start_point(self) -> np.ndarray:
        lo_hi = self.bounds()
        x = [math.log10(getattr(self.start, k)) for k in self.names]
        return np.array([min(max(v, lo), hi) for v, (lo, hi) in zip(x, lo_hi)])


def load_optimization(path: str | pathlib.Path) -> Optimization:
    path = pathlib.Path(path)
    cfg = config.load(OptimizeConfig, path)
    budget.check_landings(path, f"{cfg.optimizer.evaluations:,} evaluations x {cfg.samples:,} draws",
                          cfg.optimizer.evaluations * cfg.samples, "optimizer.evaluations or samples")
    study = load_named(path, "study", cfg.study, load_study)
    kind = study_kind(study)
    start = load_named(path, "start", cfg.start, config.load_gains)
    if cfg.seed == study.config.seed:
        raise config.ConfigError(str(path), [
            f"seed: {cfg.seed} is the study's own seed ({study.path.name}): the study's draws would include the "
            "optimiser's, and could not judge its result on a fresh sample; choose another seed"])
    for k, b in cfg.parameters.items():
        for end in ("min", "max"):
            config.parse(config.GainsConfig, {**start.model_dump(), k: getattr(b, end)},
                         f"{path} (parameters.{k}.{end})")
        if not b.min <= getattr(start, k) <= b.max:  # the search starts from the start, and is never worse
            raise config.ConfigError(str(path), [
                f"parameters.{k}: the start's value {getattr(start, k):g} ({cfg.start}) lies outside the range "
                f"[{b.min:g}, {b.max:g}]; the search starts from the start and reports its P(soft): widen the range "
                f"to include it, or give a start inside it"])
    if cfg.uncertainty:
        unknown = [k for k in cfg.uncertainty if k not in kind.PARAMETERS]
        if unknown:
            raise config.ConfigError(str(path), [
                f"uncertainty: {', '.join(map(repr, unknown))} is not uncertain in a {study.kind} study "
                f"({study.path.name}); allowed: {', '.join(kind.PARAMETERS)}"])
        data = study.config.model_dump()
        data["uncertainty"].update({k: d.model_dump() for k, d in cfg.uncertainty.items()})
        study = dataclasses.replace(study, config=config.parse(type(study.config), data, f"{path} (uncertainty)"))
        rb.check_supports(study, kind.landing_scenario)
    study = dataclasses.replace(study, candidates={}).with_draws(cfg.samples, cfg.seed)
    return Optimization(path, cfg, study, start)


# ---------------------------------------------------------------------- the objective
def score(opt: Optimization, rows: list[dict]) -> tuple[float, float, float]:
    """(objective to minimise, P(soft), knee torque p95 N m) of one gain set's rows."""
    n = len(rows)
    p_soft = sum(bool(r["soft"]) for r in rows) / n
    knee = float(np.percentile([r["peak_tau_knee_nm"] for r in rows], 95))
    scale = max(opt.study.base.lander.torque_limits.knee_nm, 1e-9)
    o = opt.config.objective
    if o.maximize is not None:
        # Less than one step of P(soft) (1/n): a higher P(soft) always wins, a tie goes to the lower torque.
        return -p_soft + 0.5 / n * min(knee / scale, 1.0), p_soft, knee
    if p_soft >= o.p_soft_at_least:
        return knee / scale, p_soft, knee
    return 2.0 + (o.p_soft_at_least - p_soft), p_soft, knee


@dataclass
class Evaluation:
    number: int
    generation: int
    gains: dict
    objective: float
    p_soft: float
    knee_torque_p95_nm: float


class Evaluator:
    """Differential evolution's ``workers``: a whole generation flown at once on the sweep's engine,
    into one record (resumable), each landing keyed as a robustness landing is."""

    def __init__(self, opt: Optimization, outdir: pathlib.Path, workers=None, scheduler=None, say=lambda *_: None,
                 report: engine.StudyProgress | None = None, planned_landings: int = 0):
        self.opt, self.outdir, self.workers, self.scheduler, self.say = opt, outdir, workers, scheduler, say
        self.history: list[Evaluation] = []
        self.report = report if report is not None else engine.StudyProgress()
        self.generation = 0
        self.planned_landings = planned_landings  # the whole optimisation's, for its cost said up front

    def _say_cost(self, part: engine.StudyProgress) -> None:
        """Once the first landing has flown: what the whole optimisation will cost at its pace."""
        left = max(self.planned_landings - part.reused - 1, 0)
        self.say(engine.estimate(engine.StudyProgress(), part.first_landing_s, left, self.workers, self.scheduler))

    def __call__(self, _func, xs) -> list[float]:
        xs = [np.asarray(x) for x in xs]
        budget = self.opt.config.optimizer.evaluations - len(self.history)
        if budget <= 0:
            return [math.inf] * len(xs)
        sets = {f"e{len(self.history) + i:05d}": self.opt.gains(x) for i, x in enumerate(xs[:budget])}
        study = self.opt.study.with_candidates(sets)
        part = engine.StudyProgress()
        if self.generation == 0:
            part.on_estimate = lambda _text: self._say_cost(part)
        try:
            rows = study_kind(study).run_study(study, self.outdir, workers=self.workers, scheduler=self.scheduler,
                                               progress=False, report=part)
        finally:  # an interruption's count too: what the record holds
            self.report.total += part.total
            self.report.reused += part.reused
            self.report.flown += part.flown
            self.report.torn_row = self.report.torn_row or part.torn_row
        groups = rb.by_candidate(rows)
        out = []
        for name, g in sets.items():
            objective, p, knee = score(self.opt, groups[name])
            self.history.append(Evaluation(len(self.history), self.generation, g.model_dump(), objective, p, knee))
            out.append(objective)
        best = min(self.history, key=lambda e: e.objective)
        self.say(f"generation {self.generation}: {len(self.history)} of {self.opt.config.optimizer.evaluations} "
                 f"evaluations, best P(soft) {best.p_soft:.3f} (knee p95 {best.knee_torque_p95_nm:.0f} N m)")
        self.generation += 1
        return out + [math.inf] * (len(xs) - len(out))


def optimize(opt: Optimization, outdir: pathlib.Path, workers=None, scheduler=None, say=lambda *_: None,
             report: engine.StudyProgress | None = None) -> tuple[Evaluation, list[Evaluation]]:
    """Run differential evolution within the evaluation budget; the best evaluation and all of them."""
    from scipy.optimize import differential_evolution

    c = opt.config.optimizer
    dim = len(opt.names)
    popsize = max(1, math.ceil(c.population / dim))  # scipy's population is popsize x dimensions
    members = popsize * dim
    maxiter = max(0, c.evaluations // members - 1)
    planned = min(c.evaluations, members * (maxiter + 1))
    evaluator = Evaluator(opt, pathlib.Path(outdir) / "evaluations", workers, scheduler, say, report,
                          planned_landings=planned * opt.config.samples)
    say(f"differential evolution: a population of {members} ({popsize} x {dim} parameters), {maxiter + 1} "
        f"generation(s): {planned} evaluations" + (f" of the budget's {c.evaluations}" if planned < c.evaluations else "")
        + (" (the first generation cut short by the budget)" if c.evaluations < members else ""))
    differential_evolution(lambda x: 0.0, opt.bounds(), popsize=popsize, maxiter=maxiter, seed=c.seed,
                           polish=False, updating="deferred", workers=evaluator, x0=opt.start_point(),
                           init="latinhypercube", tol=0.0, atol=0.0)
    best = min(evaluator.history, key=lambda e: (e.objective, e.number))
    return best, evaluator.history


def gains_yaml(opt: Optimization, best: Evaluation, evaluations: int, command: str) -> str:
    """The chosen set as a gains file, saying how it was found."""
    replaced = "".join(f", {k} {d.family} [{d.support()[0]:g}, {d.support()[1]:g}]"
                       for k, d in opt.config.uncertainty.items())
    lines = [f"# Chosen by `{command}`:",
             f"# differential evolution over {opt.study.path.name}'s uncertainty{replaced and ' (but' + replaced[1:] + ')'}, "
             f"{opt.config.samples} draws (seed {opt.config.seed}),",
             f"# evaluation {best.number} of {evaluations}: P(soft) {best.p_soft:.4f} on those draws, knee peak "
             f"torque p95 {best.knee_torque_p95_nm:.1f} N m.",
             f"# Judge it on a fresh sample: lander-rt robustness {opt.study.path.name} --gains NAME=<this file>"]
    lines += [f"{k}: {v!r}" for k, v in best.gains.items()]
    return "\n".join(lines) + "\n"


def optimization_summary(opt: Optimization, best: Evaluation, history: list[Evaluation], wall_s: float) -> dict:
    start = history[0] if history else None
    return {
        "optimization": str(opt.path), "study": str(opt.study.path), "samples": opt.config.samples,
        "seed": opt.config.seed, "objective": opt.config.objective.model_dump(exclude_none=True),
        "searched": {k: opt.config.parameters[k].model_dump() for k in opt.names},
        "optimizer": {"method": "scipy.optimize.differential_evolution", **opt.config.optimizer.model_dump()},
        "uncertainty_replaced": {k: d.model_dump(exclude_none=True) for k, d in opt.config.uncertainty.items()},
        "evaluations": len(history), "wall_s": wall_s,
        "start": dataclasses.asdict(start) if start else None, "best": dataclasses.asdict(best),
        "history": [dataclasses.asdict(e) for e in history],
    }
