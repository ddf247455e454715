"""The ground side's studies of gains under uncertainty: ``lander-rt robustness`` and ``lander-rt optimize``.

Registered like firmware_sim/cli/commands.py's subcommands (the ``lander_rt.commands`` entry-point group);
the modules they run load when a subcommand runs.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import shlex
import time

from firmware_sim.studies import engine
from firmware_sim.cli.commands import (STUDY_FILES, STUDY_MARKERS, _figure_and_progress_modules, check_study_output,
                              fly_resumably, fly_table, require_extra, scheduler_address)
from lander_rt.cli import CommandError, output_path, positive_int, say


def robustness_kind():
    """``lander-rt check robustness`` / ``schema robustness``: a study and the files it names."""
    from firmware_sim.studies.robustness import RobustnessConfig, load_study
    from lander_rt.config import ConfigKind

    return ConfigKind(RobustnessConfig, load_study, lambda st: f"{len(st.candidates)} gain sets x "
                      f"{st.config.samples} draws of {len(st.drawn())} uncertain quantities")


def tripod_robustness_kind():
    """``lander-rt check tripod-robustness`` / ``schema tripod-robustness``: a tripod's study and its files."""
    from firmware_sim.studies.tripod_robustness import TripodRobustnessConfig, load_study
    from lander_rt.config import ConfigKind

    return ConfigKind(TripodRobustnessConfig, load_study, lambda st: f"{len(st.candidates)} gain sets x "
                      f"{st.config.samples} draws of {len(st.drawn())} uncertain quantities = "
                      f"{st.config.samples * len(st.candidates):,} tripod landings")


def _gains_option(text: str) -> tuple[str, pathlib.Path]:
    from firmware_sim.studies.robustness import NAME

    name, sep, path = text.partition("=")
    if not sep or not NAME.match(name) or not path:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=GAINS.yaml (NAME: a letter, then letters, digits or _)")
    return name, pathlib.Path(path)


def add_engine_arguments(p) -> None:
    p.add_argument("--workers", type=positive_int, default=None, help="local processes (default: all cores)")
    p.add_argument("--scheduler", type=scheduler_address, default=None, help="a Dask scheduler address (tcp://host:8786); refused if it "
                   "does not answer within 5 s (default: local processes)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figure (a previous run's is removed; default: write it)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a tqdm bar on stderr)")


# ---------------------------------------------------------------------- robustness
def register_robustness(sub) -> None:
    p = sub.add_parser("robustness", help="P(soft) of gain sets under uncertainty (Monte Carlo, common random "
                       "numbers, Wilson intervals, McNemar's test)")
    p.add_argument("study", type=pathlib.Path, help="a robustness YAML file (configs/robustness/*.yaml; one that "
                   "names tripod_scenario: is a tripod's study)")
    p.add_argument("-o", "--output", type=output_path, default=None, help="output folder (default out/robustness/NAME)")
    p.add_argument("--gains", type=_gains_option, action="append", default=[], metavar="NAME=GAINS.yaml",
                   help="another candidate (repeatable): a gains file (e.g. an optimised set) or a gain schedule, "
                   "beside the file's (default: the file's candidates only)")
    p.add_argument("--samples", type=positive_int, default=None, help="draws (default: the file's samples)")
    p.add_argument("--seed", type=int, default=None, help="seed of the draws (default: the file's; another seed "
                   "is a fresh sample)")
    add_engine_arguments(p)
    p.set_defaults(func=cmd_robustness)


def load_study_with(args: argparse.Namespace):
    """The study of args.study with --samples, --seed and --gains applied (CommandError on a clash)."""
    from firmware_sim.studies import robustness as rb
    from firmware_sim.studies import tripod_robustness as trb

    kind = trb if trb.is_tripod_study(args.study) else rb
    study = kind.load_study(args.study)
    if args.seed is not None and not 0 <= args.seed <= 2**32 - 1:
        raise CommandError(f"--seed {args.seed}: allowed 0 to {2**32 - 1}")
    study = study.with_draws(args.samples, args.seed)
    extra = {}
    for name, path in args.gains:
        if name in study.candidates or name in extra:
            where = "the study's candidates" if name in study.candidates else "an earlier --gains"
            raise CommandError(f"--gains {name}=...: {where} already name a candidate {name!r}; name it otherwise")
        if not path.exists():
            raise CommandError(f"--gains {name}={path}: no such file")
        extra[name] = rb.load_candidate(path)
    study = study.with_candidates(extra)
    study.check_size()
    return study


def resume_command(args: argparse.Namespace, outdir: pathlib.Path, command: str, positional: pathlib.Path) -> str:
    parts = ["lander-rt", command, str(positional), "-o", str(outdir)]
    for name, path in getattr(args, "gains", []):
        parts += ["--gains", f"{name}={path}"]
    for opt in ("samples", "seed", "evaluations"):
        if getattr(args, opt, None) is not None:
            parts += [f"--{opt}", str(getattr(args, opt))]
    return " ".join(shlex.quote(p) for p in parts)


def cmd_robustness(args: argparse.Namespace) -> int:
    require_extra(*_figure_and_progress_modules(args))
    from firmware_sim.studies import robustness as rb
    from firmware_sim.studies import tripod_robustness as trb
    from firmware_sim.studies.robustness_figures import write_robustness_figures

    study = load_study_with(args)
    kind = trb if study.kind == "tripod" else rb
    outdir = args.output if args.output is not None else pathlib.Path("out") / "robustness" / study.path.stem
    say(f"robustness {study.path.name}: {len(study.candidates)} gain sets ({', '.join(study.candidates)}) x "
        f"{study.config.samples} draws (seed {study.config.seed}) = {len(study.points())} "
        f"{'tripod ' if study.kind == 'tripod' else ''}landings -> {outdir}")
    rows, written = fly_table(args, outdir, lambda done, finish: kind.run_study(
        study, outdir, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress, report=done,
        finish=finish), lambda rows, wall_s: rb.study_summary(study, rows, wall_s),
        lambda rows, summary: write_robustness_figures(summary, rows, outdir), ["robustness.png"],
        lambda summary: {"robustness.md": rb.summary_table(summary)}, "robustness",
        resume_command(args, outdir, "robustness", args.study), text_names=("robustness.md",))
    if isinstance(rows, int):
        return rows
    summary = written["summary"]
    print(rb.summary_table(summary), end="")
    say(f"{len(rows)} landings in {summary['wall_s']:.1f} s ({summary['simulated_s']:.0f} s simulated)")
    say(f"wrote {outdir}/landings.csv, summary.json, robustness.md" + "".join(f", {p.name}" for p in written["figures"]))
    return 0


# ---------------------------------------------------------------------- optimize
def optimize_kind():
    """``lander-rt check optimize`` / ``schema optimize``: an optimisation and the study it names."""
    from firmware_sim.studies.optimize import OptimizeConfig, load_optimization
    from lander_rt.config import ConfigKind

    return ConfigKind(OptimizeConfig, load_optimization, lambda o: f"{', '.join(o.names)} over {o.study.path.name}, "
                      f"{o.config.samples} draws x at most {o.config.optimizer.evaluations} evaluations")


def register_optimize(sub) -> None:
    p = sub.add_parser("optimize", help="impedance gains that maximise P(soft) over a robustness study's "
                       "uncertainty (differential evolution), as a gains YAML and its C header")
    p.add_argument("optimization", type=pathlib.Path, help="an optimisation YAML file (configs/robustness/optimize_*.yaml)")
    p.add_argument("-o", "--output", type=output_path, default=None, help="output folder (default out/optimize/NAME)")
    p.add_argument("--samples", type=positive_int, default=None, help="draws per evaluation (default: the file's)")
    p.add_argument("--evaluations", type=positive_int, default=None, help="evaluation budget (default: the file's)")
    add_engine_arguments(p)
    p.set_defaults(func=cmd_optimize)


OPTIMIZE_FILES = ("gains.yaml", "gains.h", "optimize.json", "optimize.png", "evaluations")  # an optimisation's folder


def cmd_optimize(args: argparse.Namespace) -> int:
    require_extra(*_figure_and_progress_modules(args))
    import dataclasses

    from firmware_sim.studies import optimize as om
    from lander_rt import c_headers, config
    from lander_rt.outputs import write_atomically

    opt = om.load_optimization(args.optimization)
    if args.samples is not None or args.evaluations is not None:
        data = opt.config.model_dump()
        if args.samples is not None:
            data["samples"] = args.samples
        if args.evaluations is not None:
            data["optimizer"]["evaluations"] = args.evaluations
        cfg = config.parse(om.OptimizeConfig, data, f"{opt.path} (overridden)")
        opt = dataclasses.replace(opt, config=cfg, study=opt.study.with_draws(cfg.samples, cfg.seed))
    outdir = args.output if args.output is not None else pathlib.Path("out") / "optimize" / opt.path.stem
    c = opt.config
    say(f"optimize {opt.path.name}: {', '.join(opt.names)} over {opt.study.path.name}'s uncertainty, "
        f"{c.samples} draws (seed {c.seed}) x at most {c.optimizer.evaluations} evaluations -> {outdir}")
    check_study_output(args, outdir, OPTIMIZE_FILES, markers=("evaluations", "optimize.json"), folders=("evaluations",))
    check_study_output(args, outdir / "evaluations", STUDY_FILES, STUDY_MARKERS)
    t0 = time.perf_counter()
    done = engine.StudyProgress()
    resume = resume_command(args, outdir, "optimize", args.optimization)
    result = fly_resumably(args, outdir / "evaluations", done, lambda: om.optimize(
        opt, outdir, workers=args.workers, scheduler=args.scheduler, say=say, report=done), "optimize", resume)
    if isinstance(result, int):
        return result
    best, history = result
    summary = om.optimization_summary(opt, best, history, time.perf_counter() - t0)
    gains = config.GainsConfig(**best.gains)
    gains_path, header_path = outdir / "gains.yaml", outdir / "gains.h"
    write_atomically(gains_path, om.gains_yaml(opt, best, len(history), resume))
    write_atomically(header_path, c_headers.gains_header(gains, str(gains_path)))
    summary["gains_crc32"] = f"0x{c_headers.gains_crc32(gains):08X}"
    write_atomically(outdir / "optimize.json", json.dumps(summary, indent=2) + "\n")
    figures = []
    if args.no_figures:
        (outdir / "optimize.png").unlink(missing_ok=True)
    else:
        from firmware_sim.studies.robustness_figures import optimization_figure, write_figure

        figures.append(write_figure(optimization_figure(summary), outdir / "optimize.png"))
    start = history[0]
    say(f"start ({pathlib.Path(c.start).name}): P(soft) {start.p_soft:.3f}, knee p95 {start.knee_torque_p95_nm:.0f} N m")
    say(f"chosen (evaluation {best.number}): P(soft) {best.p_soft:.3f}, knee p95 {best.knee_torque_p95_nm:.0f} N m: "
        + ", ".join(f"{k} {best.gains[k]:.4g}" for k in opt.names))
    say(f"{len(history)} evaluations, {done.flown} landings flown, {done.reused} reused, in {summary['wall_s']:.1f} s")
    say(f"wrote {gains_path}, {header_path} (CRC-32 {summary['gains_crc32']}), optimize.json"
        + "".join(f", {p.name}" for p in figures))
    say(f"judge it on the study's own draws (a fresh sample): lander-rt robustness {shlex.quote(str(opt.study.path))} "
        f"--gains {shlex.quote(f'optimised={gains_path}')}")
    return 0


# ---------------------------------------------------------------------- compare-schedule
def comparison_kind():
    """``lander-rt check compare-schedule``: a schedule-against-fixed-gains comparison."""
    from firmware_sim.studies.schedule_study import CompareConfig, load_comparison
    from lander_rt.config import ConfigKind

    return ConfigKind(CompareConfig, load_comparison, lambda c: f"{len(c.variants())} variants x "
                      f"{len(c.velocities())} descent velocities = {len(c.points())} landings")


def register_compare_schedule(sub) -> None:
    p = sub.add_parser("compare-schedule", help="a gain schedule against fixed gains over descent velocities, "
                       "with the navigation estimate exact and off (figure and table)")
    p.add_argument("comparison", type=pathlib.Path, help="a comparison YAML file (configs/schedules/compare_*.yaml)")
    p.add_argument("-o", "--output", type=output_path, default=None,
                   help="output folder (default out/schedules/NAME)")
    add_engine_arguments(p)
    p.set_defaults(func=cmd_compare_schedule)


def cmd_compare_schedule(args: argparse.Namespace) -> int:
    require_extra(*_figure_and_progress_modules(args))
    from firmware_sim.studies import schedule_study as ss
    from firmware_sim.studies.robustness_figures import write_figure

    comp = ss.load_comparison(args.comparison)
    outdir = args.output if args.output is not None else pathlib.Path("out") / "schedules" / comp.path.stem
    say(f"compare-schedule {comp.path.name}: {len(comp.variants())} variants x {len(comp.velocities())} descent "
        f"velocities = {len(comp.points())} landings -> {outdir}")
    rows, written = fly_table(args, outdir, lambda done, finish: ss.run_comparison(
        comp, outdir, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress, report=done,
        finish=finish), lambda rows, wall_s: ss.comparison_summary(comp, rows, wall_s),
        lambda rows, summary: [write_figure(ss.comparison_figure(summary, rows), outdir / "compare.png")],
        ["compare.png"], lambda summary: {"compare.md": ss.comparison_table(summary)}, "compare-schedule",
        resume_command(args, outdir, "compare-schedule", args.comparison), text_names=("compare.md",))
    if isinstance(rows, int):
        return rows
    print(ss.comparison_table(written["summary"]), end="")
    say(f"wrote {outdir}/landings.csv, summary.json, compare.md" + "".join(f", {p.name}" for p in written["figures"]))
    return 0
