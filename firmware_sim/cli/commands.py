"""The ground side's subcommands of ``lander-rt``: simulate, sweep, sweep-query, plant, demo.

Each ``register_*`` adds one subcommand to the flight side's parser; pyproject.toml names
them in the ``lander_rt.commands`` entry-point group, which ``lander_rt.cli`` reads, so
that ``lander-rt`` offers them without the flight side importing this package. This module
imports only the standard library and ``lander_rt.cli`` at the top: the ground side's
modules (the compiled plant, numpy, matplotlib) load when a subcommand runs.

The figures need matplotlib and the progress bars tqdm, the ``[sim]`` extra
(``pip install '.[sim]'``); without it a subcommand that needs them says so in one line.
"""
from __future__ import annotations

import argparse
import importlib
import json
import pathlib
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time

from lander_rt.cli import (EXIT_FAULT, EXIT_PEER_LOST, CommandError, add_bus_arguments,
                           add_settings_arguments, bus_where, channel_list, check_outputs, config, finite_float,
                           open_transport, output_path,
                           positive_float, positive_int, say, settings_from, signal_exit, stop_on_signals)
from lander_rt.protocol.rejection import Rejection

EXTRA = "sim"


def require_extra(*modules: str) -> None:
    """CommandError, in one line, if a module of the [sim] extra is not installed."""
    missing = []
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise CommandError(f"needs the ground side's extra: pip install 'lander_rt[{EXTRA}]' "
                           f"(missing: {', '.join(missing)})")


def _figure_and_progress_modules(args: argparse.Namespace) -> list[str]:
    return ([] if args.no_figures else ["matplotlib"]) + ([] if args.no_progress else ["tqdm"])


# ---------------------------------------------------------------------- check, schema: the ground's kinds of file
def scenario_kind():
    """``lander-rt check scenario`` / ``schema scenario``: a scenario and the files it names."""
    from firmware_sim.leg.scenario import Scenario, load_scenario, release_foot_height_m
    from lander_rt.config import ConfigKind

    return ConfigKind(Scenario, load_scenario, lambda sc: f"lander {sc.scenario.lander}, gains {sc.scenario.gains}, "
                      f"ground {sc.scenario.ground}; foot {release_foot_height_m(sc):.4g} m above ground at release")


def tripod_kind():
    """``lander-rt check tripod`` / ``schema tripod``: the tripod's body, hips and segment inertias."""
    from firmware_sim.plant.tripod import TripodConfig, load_tripod
    from lander_rt.config import ConfigKind

    return ConfigKind(TripodConfig, load_tripod, lambda t: f"body {t.body.mass_kg:g} kg, inertia "
                      f"{', '.join(f'{v:.4g}' for v in t.body.principal_inertia())} kg m^2, hips at "
                      f"{t.hip_radius_m:g} m")


def tripod_scenario_kind():
    """``lander-rt check tripod-scenario`` / ``schema tripod-scenario``: a tripod scenario and its files."""
    from firmware_sim.tripod.scenario import TripodScenario, direction_text, load_tripod_scenario
    from lander_rt.config import ConfigKind

    def said(sc) -> str:
        r = sc.release()
        m_b, share = sc.lander.leg.body_mass_kg, sc.tripod.body.mass_kg / 3.0
        return (f"lander {sc.scenario.lander}, gains {sc.scenario.gains}, ground {sc.scenario.ground}, tripod "
                f"{sc.scenario.tripod}; body CoM released at {r['position'][1]:.4g} m, tilted "
                f"{sc.scenario.initial.tilt_deg:g} deg toward {direction_text(sc.scenario.initial.tilt_toward)}; each leg's model "
                f"carries m_b = {m_b:g} kg" + ("" if abs(m_b - share) <= 1e-9 * share else
                                               f", NOT the true body's third {share:g} kg (a model mismatch)"))

    return ConfigKind(TripodScenario, load_tripod_scenario, said)


def envelope_kind():
    """``lander-rt check envelope`` / ``schema envelope``: a tripod envelope and every point's scenario."""
    from firmware_sim.studies.envelope import EnvelopeConfig, load_envelope
    from lander_rt.config import ConfigKind

    return ConfigKind(EnvelopeConfig, load_envelope, lambda env: f"{len(env.config.x.grid())} {env.config.x.key} x "
                      f"{len(env.config.y.grid())} {env.config.y.key} = {len(env.points())} tripod landings")


def sweep_kind():
    """``lander-rt check sweep`` / ``schema sweep``: a sweep, its base scenario and every gain set it makes."""
    from firmware_sim.studies.sweep import SweepConfig, load_sweep
    from lander_rt.config import ConfigKind

    return ConfigKind(SweepConfig, load_sweep, lambda sw: f"{len(sw.gain_sets())} gain sets x "
                      f"{len(sw.velocities())} velocities = {len(sw.points())} landings")


# ---------------------------------------------------------------------- simulate
def register_simulate(sub) -> None:
    p = sub.add_parser("simulate", help="run a landing scenario in lockstep, with figures (ground side)")
    p.add_argument("scenario", type=pathlib.Path, help="a scenario YAML file (configs/scenarios/*.yaml)")
    p.add_argument("-o", "--output", type=output_path, default=None, help="output folder (default: out/SCENARIO)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures (default: write them)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a tqdm bar on stderr)")
    p.add_argument("--animate", action="store_true", help="a tripod scenario: also write tripod.gif (body and legs "
                   "in 3D, at most 300 frames) and a still (default: no animation)")
    p.add_argument("--leg-fault-policy", choices=("isolate", "all"), default=None, help="a tripod scenario: what one "
                   "leg's fault does to the others, instead of the lander file's tripod_lifecycle.leg_fault_policy "
                   "(default: the lander file's; the output folder then defaults to out/SCENARIO_POLICY)")
    add_duration_argument(p)
    p.set_defaults(func=cmd_simulate)


def add_duration_argument(p) -> None:
    p.add_argument("--duration-s", type=positive_float, default=None, help="simulate this long instead of the "
                   "scenario's duration_s, s (default: the scenario's)")


def cmd_simulate(args: argparse.Namespace) -> int:
    from firmware_sim.tripod.scenario import is_tripod_scenario

    if is_tripod_scenario(args.scenario):
        return simulate_tripod_command(args)
    for option, given in (("--animate", args.animate), ("--leg-fault-policy", args.leg_fault_policy is not None)):
        if given:
            raise CommandError(f"{option} needs a tripod scenario (one with a tripod: key, "
                               f"configs/scenarios/tripod_*.yaml); {args.scenario} is a single leg's")
    require_extra(*_figure_and_progress_modules(args))
    from firmware_sim.cli import report
    from firmware_sim.leg.scenario import load_scenario
    from firmware_sim.leg.simulate import simulate
    from lander_rt.loop import PERIOD_S

    sc = load_scenario(args.scenario)
    if args.duration_s is not None:
        sc = sc.with_duration(args.duration_s)
    outdir = args.output if args.output is not None else pathlib.Path("out") / sc.name
    folder = output_folder(outdir, report.SIMULATION_FILES)
    t0 = time.perf_counter()
    landing = simulate(sc, progress=not args.no_progress)
    wall = time.perf_counter() - t0
    written = folder.write(lambda staging: report.write_all(landing, staging, figures=not args.no_figures))
    paths = {key: outdir / p.name for key, p in written.items()}
    print(report.summary_text(landing))
    simulated_s = len(landing.series["t_s"]) * PERIOD_S
    print(f"simulated {simulated_s:g} s in {wall:.2f} s of wall clock ({simulated_s / wall:.0f}x real time)")
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    if landing.summary["verdict"] == "diverged":
        print(f"lander-rt simulate: {diverged_message(sc, landing.summary['diverged_at_s'])}", file=sys.stderr)
        return EXIT_FAULT
    return 0


def simulate_tripod_command(args: argparse.Namespace) -> int:
    """``simulate`` of a tripod scenario: the lockstep tripod, its figures and (--animate) its GIF."""
    require_extra(*_figure_and_progress_modules(args), *(["matplotlib", "PIL"] if args.animate else []))
    from firmware_sim.cli import report
    from firmware_sim.tripod.landing import simulate_tripod
    from firmware_sim.tripod.scenario import load_tripod_scenario
    from lander_rt.loop import PERIOD_S

    sc = load_tripod_scenario(args.scenario)
    if args.duration_s is not None:
        sc = sc.with_duration(args.duration_s)
    default_name = sc.name + (f"_{args.leg_fault_policy}" if args.leg_fault_policy else "")
    outdir = args.output if args.output is not None else pathlib.Path("out") / default_name
    folder = output_folder(outdir, report.TRIPOD_FILES)
    t0 = time.perf_counter()
    landing = simulate_tripod(sc, policy=args.leg_fault_policy, progress=not args.no_progress)
    wall = time.perf_counter() - t0
    written = folder.write(lambda staging: report.write_tripod_all(landing, staging, figures=not args.no_figures,
                                                                   animate=args.animate,
                                                                   progress=not args.no_progress))
    print(report.tripod_summary_text(landing))
    simulated_s = len(landing.series["t_s"]) * PERIOD_S
    print(f"simulated {simulated_s:g} s in {wall:.2f} s of wall clock ({simulated_s / wall:.0f}x real time)")
    print(f"wrote {', '.join(str(outdir / p.name) for p in written.values())}")
    if landing.summary["verdict"] == "diverged":
        print(f"lander-rt simulate: the integration diverged at {landing.summary['diverged_at_s']:.3f} s: not a "
              f"landing. Raise substeps_per_tick (now {sc.scenario.substeps_per_tick}) in {sc.path}", file=sys.stderr)
        return EXIT_FAULT
    return 0


def output_folder(path: pathlib.Path, names):
    """The run folder (firmware_sim/run_folder.py) at path, checked before the run (CommandError if unusable)."""
    from firmware_sim import run_folder

    return run_folder.prepare(path, names)


def diverged_message(sc, at_s: float) -> str:
    s, g = sc.scenario, sc.ground
    return (f"the integration diverged at {at_s:.3f} s (the state turned non-finite or left its physical bounds): "
            f"not a landing. Raise substeps_per_tick (now {s.substeps_per_tick}) or lower the ground's stiffness "
            f"(contact.stiffness_npm {g.contact.stiffness_npm:g}, damping_nspm {g.contact.damping_nspm:g}) in "
            f"{sc.path}")


# ---------------------------------------------------------------------- sweep, sweep-query
def register_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="the Section 4 parameter search, with Figures 2-3, or a tripod's landing "
                       "envelope (ground side)")
    p.add_argument("sweep", type=pathlib.Path, help="a sweep YAML file (configs/sweeps/*.yaml): a gain sweep, or a "
                   "tripod envelope (configs/sweeps/tripod_*_envelope.yaml)")
    p.add_argument("-o", "--output", type=output_path, default=None, help="output folder (default out/sweeps/NAME)")
    p.add_argument("--workers", type=positive_int, default=None, help="local processes (default: all cores)")
    p.add_argument("--scheduler", type=scheduler_address, default=None, help="a Dask scheduler address (tcp://host:8786); refused if it "
                   "does not answer within 5 s (default: local processes)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures (a previous run's are removed: "
                   "they would show another table; default: write them)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a tqdm bar on stderr)")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    from firmware_sim.studies.envelope import is_envelope

    require_extra(*_figure_and_progress_modules(args))
    if is_envelope(args.sweep):
        return envelope_command(args)
    from firmware_sim.studies import sweep as sw
    from firmware_sim.studies.sweep_figures import SWEEP_FIGURES, write_sweep_figures

    sweep = sw.load_sweep(args.sweep)
    outdir = args.output if args.output is not None else pathlib.Path("out") / "sweeps" / sweep.path.stem
    say(f"sweep {sweep.path.name}: {len(sweep.gain_sets())} gain sets x {len(sweep.velocities())} velocities = "
        f"{len(sweep.points())} landings -> {outdir}")
    rows, written = fly_table(args, outdir, lambda done, finish: sw.run_sweep(
        sweep, outdir, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress, report=done,
        finish=finish), lambda rows, wall_s: sw.sweep_summary(sweep, rows, wall_s),
        lambda rows, summary: write_sweep_figures(rows, sweep, outdir), [f"{key}.png" for key in SWEEP_FIGURES])
    if isinstance(rows, int):
        return rows
    summary, figures = written["summary"], written["figures"]
    say(f"{len(rows)} landings in {summary['wall_s']:.1f} s: {summary['verdicts']}; "
        f"{summary['admissible']} admissible")
    say(f"admissible descent velocities (any gains): {summary['admissible_velocities']} m/s")
    say(f"wrote {outdir}/landings.csv, summary.json" + "".join(f", {p.name}" for p in figures))
    return 0


STUDY_FILES = ("landings.csv", "landings.partial.csv", "sweep.lock", "summary.json")  # every table's study
STUDY_MARKERS = ("landings.csv", "landings.partial.csv", "sweep.lock")                  # ... that it wrote
STUDY_INPUTS = ("sweep", "study", "optimization", "comparison")  # the argument naming a study's file


def scheduler_address(text: str) -> str:
    """--scheduler's value (argparse type): not empty (an empty address is no scheduler)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("empty: give tcp://HOST:PORT (a Dask scheduler's address)")
    return text


def check_study_output(args: argparse.Namespace, outdir: pathlib.Path, names, markers=STUDY_MARKERS,
                       folders=()) -> None:
    """The study folder rule (run_folder.check_study_folder) with the run's inputs."""
    from firmware_sim import run_folder

    inputs = [getattr(args, name) for name in STUDY_INPUTS if isinstance(getattr(args, name, None), pathlib.Path)]
    run_folder.check_study_folder(outdir, names, markers, inputs, folders)


def fly_table(args: argparse.Namespace, outdir: pathlib.Path, fly, summarize, figures, figure_names: list[str],
              texts=lambda summary: {}, command: str = "sweep", resume: str | None = None,
              text_names: tuple[str, ...] = ()):
    """A table's command: ``fly(done, finish)`` (run_sweep, run_envelope, run_study), whose ``finish(rows)``
    writes, under the folder's lock, summary.json (``summarize(rows, wall_s)``), the ``texts(summary)``
    files and the figures (``figures(rows, summary)``; with --no-figures a previous run's, which would
    show another table, are removed). Returns (rows, {"summary", "figures"}), or (exit code, {}) as
    fly_resumably."""
    from firmware_sim.studies import engine
    from lander_rt.outputs import write_atomically

    check_study_output(args, outdir, (*STUDY_FILES, *figure_names, *text_names))
    t0 = time.perf_counter()
    done = engine.StudyProgress(on_estimate=say)
    written: dict = {}

    def finish(rows: list[dict]) -> None:
        written["summary"] = summary = summarize(rows, time.perf_counter() - t0)
        write_atomically(outdir / "summary.json", json.dumps(summary, indent=2) + "\n")
        for name, text in texts(summary).items():
            write_atomically(outdir / name, text)
        if args.no_figures:
            for name in figure_names:
                (outdir / name).unlink(missing_ok=True)
            written["figures"] = []
        else:
            written["figures"] = figures(rows, summary)

    rows = fly_resumably(args, outdir, done, lambda: fly(done, finish), command, resume)
    return rows, written


def fly_resumably(args: argparse.Namespace, outdir: pathlib.Path, done, fly, command: str = "sweep",
                  resume: str | None = None):
    """``fly()`` (a sweep's run_sweep / run_envelope / a study's run_study reporting into done): its
    rows, or on Ctrl-C or SIGTERM the exit code, with what was recorded and the command that resumes
    said (``resume``, default ``lander-rt sweep FILE [-o OUT]``); a torn last row and the reused landings said."""
    from lander_rt.cli import EXIT_INTERRUPTED, EXIT_TERMINATED
    from lander_rt.termination import Terminated

    try:
        rows = fly()
    except (KeyboardInterrupt, Terminated) as stop:
        resume = resume or " ".join(shlex.quote(str(a)) for a in ("lander-rt", "sweep", args.sweep,
                                                                  *(("-o", outdir) if args.output else ())))
        say(f"{command}: {'interrupted' if isinstance(stop, KeyboardInterrupt) else 'terminated'}: "
            f"{done.reused + done.flown} of {done.total} landings recorded in {outdir}/landings.partial.csv; "
            f"the same command resumes: {resume}")
        return EXIT_INTERRUPTED if isinstance(stop, KeyboardInterrupt) else EXIT_TERMINATED
    finally:
        if done.torn_row is not None:
            say(f"{command}: the record's last row was cut short ({done.torn_row!r}...): dropped; a landing it held "
                "is flown again")
    if done.reused:
        say(f"{command}: {done.reused} landings reused from {outdir}/landings.partial.csv (same key: the same "
            f"landing), {done.flown} flown")
    return rows


def envelope_command(args: argparse.Namespace) -> int:
    """``sweep`` of a tripod envelope file: verdicts over two release parameters, and their map."""
    from firmware_sim.studies import envelope as ts
    from firmware_sim.studies.envelope_figures import write_envelope_figures

    env = ts.load_envelope(args.sweep)
    outdir = args.output if args.output is not None else pathlib.Path("out") / "sweeps" / env.path.stem
    c = env.config
    say(f"envelope {env.path.name}: {len(c.x.grid())} {c.x.key} x {len(c.y.grid())} {c.y.key} = "
        f"{len(env.points())} tripod landings -> {outdir}")
    rows, written = fly_table(args, outdir, lambda done, finish: ts.run_envelope(
        env, outdir, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress, report=done,
        finish=finish), lambda rows, wall_s: ts.envelope_summary(env, rows, wall_s),
        lambda rows, summary: write_envelope_figures(rows, env, outdir), ["envelope.png"])
    if isinstance(rows, int):
        return rows
    summary = written["summary"]
    say(f"{len(rows)} landings in {summary['wall_s']:.1f} s: {summary['verdicts']}")
    say(f"wrote {outdir}/landings.csv, summary.json" + "".join(f", {p.name}" for p in written["figures"]))
    return 0


def register_sweep_query(sub) -> None:
    p = sub.add_parser("sweep-query", help="gains that land softly across a velocity interval (ground side)")
    p.add_argument("table", type=pathlib.Path, help="a sweep's landings.csv")
    p.add_argument("--v-min", type=finite_float, required=True, help="one end of the interval: a descent velocity, "
                   "m/s (e.g. -1.0)")
    p.add_argument("--v-max", type=finite_float, required=True, help="the other end, m/s (e.g. -0.5)")
    p.add_argument("--tau-hip-max", type=positive_float, default=None, help="hip torque limit, N m (default: the "
                   "sweep's criteria only)")
    p.add_argument("--tau-knee-max", type=positive_float, default=None, help="knee torque limit, N m (default: the "
                   "sweep's criteria only)")
    p.add_argument("--top", type=positive_int, default=10, help="print this many, best first (default 10)")
    p.set_defaults(func=cmd_sweep_query)


def cmd_sweep_query(args: argparse.Namespace) -> int:
    from firmware_sim.studies import sweep as sw
    from firmware_sim.studies.landing_table import LandingRecord, read_gain_sweep_table

    if args.table.name == LandingRecord.NAME:
        raise CommandError(f"{args.table}: a sweep's journal (its landings as they finish, possibly from an edited or "
                           f"unfinished sweep), not its table: query {args.table.with_name('landings.csv')} once the "
                           f"sweep has finished")
    rows = read_gain_sweep_table(args.table)
    lo, hi = sorted((args.v_min, args.v_max))
    swept = sw.check_query_table(rows, lo, hi, args.table)
    found = sw.robust_gains(rows, args.v_min, args.v_max, args.tau_hip_max, args.tau_knee_max)
    say(f"swept velocities in [{lo:g}, {hi:g}] m/s: {', '.join(f'{v:g}' for v in swept)}")
    say(f"gain sets admissible at every swept velocity in [{lo:g}, {hi:g}] m/s"
        + (f", hip <= {args.tau_hip_max:g} N m" if args.tau_hip_max else "")
        + (f", knee <= {args.tau_knee_max:g} N m" if args.tau_knee_max else "") + f": {len(found)}")
    for g in found[: args.top]:
        say("  " + ", ".join(f"{k} {g[k]:.4g}" for k in sw.GAIN_KEYS)
            + f" | {g['velocities']} velocities, worst hip {g['worst_tau_hip_nm']:.0f} N m,"
              f" knee {g['worst_tau_knee_nm']:.0f} N m, settle {g['worst_settle_time_s']:.1f} s")
    return 0 if found else 1


# ---------------------------------------------------------------------- plant, demo
def register_plant(sub) -> None:
    from firmware_sim.emulator.bus_plant import PlantSettings

    p = sub.add_parser("plant", help="the plant emulator on a CAN bus, a tripod's on three (ground side)")
    p.add_argument("scenario", type=pathlib.Path, help="a scenario YAML file (configs/scenarios/*.yaml); a tripod "
                   "scenario (tripod_*.yaml) needs --channels")
    add_bus_arguments(p)
    add_settings_arguments(p, PlantSettings)
    p.add_argument("--output", type=output_path, default=None, help="write series.csv, log.npy, plant.json into this "
                   "folder (default: none written)")
    p.add_argument("--no-rt", action="store_true", help="do not ask for SCHED_FIFO and mlockall (default: real time "
                   "asks, as the node does, and says what was granted)")
    add_duration_argument(p)
    p.set_defaults(func=cmd_plant)


def cmd_plant(args: argparse.Namespace) -> int:
    from firmware_sim.cli import report
    from firmware_sim.emulator.bus_plant import PlantEmulator, PlantSettings
    from firmware_sim.leg.scenario import load_scenario
    from firmware_sim.tripod.scenario import is_tripod_scenario, load_tripod_scenario
    from lander_rt.protocol.codec import default_protocol

    tripod = is_tripod_scenario(args.scenario)
    if tripod and not args.channels:
        example = ("239.74.163.2,239.74.163.3,239.74.163.4 --bus-option port=45001"
                   if args.interface == "udp_multicast" else "vcan0,vcan1,vcan2")
        raise CommandError(f"{args.scenario} is a tripod scenario: give its three buses, leg i on the i-th, with "
                           f"--channels (e.g. --channels {example})")
    if args.channels and not tripod:
        load_scenario(args.scenario)  # a missing or unreadable file, or another kind, is said as such first
        raise CommandError(f"--channels serves a tripod's three legs; {args.scenario} is a single leg's scenario "
                           f"(give its bus with --channel)")
    if tripod:
        from firmware_sim.emulator.tripod import TripodPlantEmulator
        from firmware_sim.tripod.landing import INTEGER_COLUMNS

        sc, emulator_class, files = load_tripod_scenario(args.scenario), TripodPlantEmulator, {
            "integer_columns": INTEGER_COLUMNS}
    else:
        sc, emulator_class, files = load_scenario(args.scenario), PlantEmulator, {}
    if args.duration_s is not None:
        sc = sc.with_duration(args.duration_s)
    settings = settings_from(PlantSettings, args)
    check_outputs(args)
    folder = output_folder(args.output, report.PLANT_FILES) if args.output else None
    stopping = stop_on_signals()
    with open_transport(args) as io:
        emulator = emulator_class(sc, io, default_protocol(), settings)
        if not args.lockstep and not args.no_rt:  # a HIL plant keeps 1 kHz as the node does
            from lander_rt.loop import request_realtime

            for note in request_realtime():
                say(f"plant: {note}")
        say(f"plant: ready on {bus_where(args)} ({'lockstep' if args.lockstep else 'real time'}), "
            f"{emulator.n_ticks} ticks")
        timeouts_said = [0]

        def stop() -> bool:
            if emulator.report.command_timeouts > timeouts_said[0]:
                timeouts_said[0] = emulator.report.command_timeouts
                say(f"plant: tick {emulator.report.ticks}: command timeout, zero torque")
            return bool(stopping)

        rep = emulator.run_lockstep(stop=stop) if args.lockstep else emulator.run_realtime(stop=stop)
        stop()
    if rep.ended_by == "peer_limit":  # no landing to judge: the run did not end
        if folder:
            folder.write(lambda staging: report.write_plant_run(None, emulator.log[: rep.ticks], rep.as_dict(), staging,
                                                                **files))
        say(f"plant: {rep.ticks} ticks, {rep.commands} commands; no command for {emulator.settings.peer_limit_s:g} s "
            f"(--peer-limit): zero torque{' on every leg' if tripod else ''}, no verdict")
        refused = {k: n for k, n in rep.rejected.by_frame().items() if k.startswith("TorqueCommand:")}
        if refused:  # a node was there, but no frame of its was one this plant could take
            say(f"plant: the TorqueCommand frames that came were refused ({refused}): a node "
                f"{'in real time, or one stepping with another plant' if args.lockstep else 'in lockstep'}, "
                f"or a bus that corrupts them")
        return EXIT_PEER_LOST
    if rep.ticks == 0 and folder and folder.path.exists():  # nothing flown: an earlier run's folder stays as it was
        say(f"plant: stopped before its first tick ({rep.ended_by}): {folder.path}, an earlier run's, left as it was")
        code = signal_exit(stopping)
        return 0 if code is None else code
    landing = emulator.landing()
    if folder:
        folder.write(lambda staging: report.write_plant_run(landing, emulator.log[: rep.ticks], rep.as_dict(), staging,
                                                            **files))
    say(f"plant: {rep.ticks} ticks, {rep.commands} commands, {rep.command_timeouts} command timeouts, "
        f"caught up {rep.caught_up_ticks}, verdict {landing.summary['verdict']}")
    conflicting = rep.rejected.of_reason(Rejection.CONFLICTING)
    if conflicting:
        say(f"plant: frames of ticks already taken came again with other contents ({conflicting}): a second "
            f"controller on the bus, or forged frames; the first of each tick was flown, whichever sent it")
    if rep.ended_by == "diverged":
        say(f"plant: {diverged_message(sc, landing.summary['diverged_at_s'])}" if not tripod else
            f"plant: the integration diverged at {landing.summary['diverged_at_s']:.3f} s: not a landing")
        return EXIT_FAULT
    if (code := signal_exit(stopping)) is not None:
        say(f"plant: stopped by {signal.Signals(stopping[0]).name} at tick {rep.ticks} of {emulator.n_ticks}: "
            f"the verdict judges the part flown")
        return code
    return 0


DEMO_GROUP = "239.74.163.2"  # python-can's IPv4 group for udp_multicast; the port is one free per demo
DEMO_GROUPS = ("239.74.163.2", "239.74.163.3", "239.74.163.4")  # a tripod's: bus i on port P + i


def register_demo(sub) -> None:
    p = sub.add_parser("demo", help="plant and node as two processes on one bus (a tripod: three), with figures "
                                    "(ground side)",
                       description="The node and the plant emulator as two processes on one bus, a tripod's on "
                                   "three (leg i on bus i): by default python-can's udp_multicast on this machine "
                                   "(no kernel CAN needed, free ports per demo so that two demos do not meet), or "
                                   "SocketCAN's vcan0 (a tripod: vcan0,vcan1,vcan2). The node runs armed and with "
                                   "--allow-fault; the exit status is the plant's (0: the run ended, whatever "
                                   "its verdict or the node's state: summary.txt and node.json say them).")
    p.add_argument("scenario", type=pathlib.Path, help="a scenario YAML file (configs/scenarios/*.yaml; tripod_*.yaml "
                   "for the tripod)")
    p.add_argument("--interface", default="udp_multicast", choices=["udp_multicast", "socketcan"],
                   help="udp_multicast (default: any machine) or socketcan (a vcan or can interface)")
    p.add_argument("--channel", default=None, help=f"the bus: a multicast group for udp_multicast (default "
                   f"{DEMO_GROUP}), an interface for socketcan (default vcan0)")
    p.add_argument("--channels", type=channel_list, default=None, metavar="CH0,CH1,CH2", help="a tripod's three "
                   f"buses (default: {','.join(DEMO_GROUPS)} for udp_multicast, vcan0,vcan1,vcan2 for socketcan)")
    p.add_argument("--lockstep", action="store_true", help="lockstep: the node drives time (default: real time)")
    p.add_argument("--lander", type=pathlib.Path, default=None, help="the node's lander file: its controller's model "
                   "(default: the scenario's lander:, as simulate flies it; the plant's true lander is the scenario's)")
    p.add_argument("--gains", type=pathlib.Path, default=None, help="the node's gains file (default: the scenario's gains:)")
    p.add_argument("--leg-fault-policy", choices=("isolate", "all"), default=None, help="a tripod: the node's "
                   "policy instead of the lander file's (default: the lander file's)")
    p.add_argument("--output", type=output_path, default=None, help="output folder (default out/demo, a tripod's "
                   "out/demo_tripod)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures (default: write them)")
    p.add_argument("--start-timeout", type=positive_float, default=60.0, help="s to wait for the node to be ready "
                   "(default 60)")
    add_duration_argument(p)
    p.add_argument("--arm-fresh", type=positive_int, default=None, help="the node arms once every input has been "
                   "fresh this many ticks (default: the lander file's supervisor.arm_fresh_ticks; docs/can.md, "
                   "\"Arming in real time over three buses\")")
    p.set_defaults(func=cmd_demo)


def _free_udp_port(n: int = 1) -> int:
    """A port P with P .. P + n - 1 free for UDP (a tripod's bus i uses P + i); CommandError if none."""
    from lander_rt.bus import free_udp_base_port

    try:
        return free_udp_base_port(n)
    except OSError as err:
        raise CommandError(str(err)) from None


def cmd_demo(args: argparse.Namespace) -> int:
    require_extra(*([] if args.no_figures else ["matplotlib"]))
    from firmware_sim.cli import report
    from firmware_sim.leg.landing import Landing
    from firmware_sim.tripod.scenario import is_tripod_scenario, load_tripod_scenario
    from firmware_sim.leg.scenario import load_scenario

    tripod = is_tripod_scenario(args.scenario)
    for option, given in (("--channels", args.channels), ("--leg-fault-policy", args.leg_fault_policy)):
        if given and not tripod:
            raise CommandError(f"{option} is a tripod's; {args.scenario} is a single leg's scenario")
    if tripod and args.channel:
        raise CommandError("a tripod scenario flies on three buses: give them with --channels, not --channel")
    sc = load_tripod_scenario(args.scenario) if tripod else load_scenario(args.scenario)
    if args.duration_s is not None:
        sc = sc.with_duration(args.duration_s)
    # The node flies the scenario's lander and gains, as simulate does, unless told otherwise.
    args.lander = args.lander or (sc.path.parent / sc.scenario.lander)
    args.gains = args.gains or (sc.path.parent / sc.scenario.gains)
    config.load_lander(args.lander)  # a bad file is refused here, in one line, not in a child process
    config.load_gains(args.gains)
    out = args.output or pathlib.Path("out") / ("demo_tripod" if tripod else "demo")
    figures = ([f"{k}.png" for k in ("tripod_body", "tripod_feet", "tripod_torques")] if tripod
               else [f"{k}.png" for k in report.FIGURES])
    folder = output_folder(out, (*report.PLANT_FILES, "node.json", "summary.txt", *figures))
    # The installed entry point: `python -m` from a source checkout would import the tree.
    exe = [shutil.which("lander-rt") or str(pathlib.Path(sys.executable).parent / "lander-rt")]
    if args.interface == "udp_multicast":
        where = ["--channels", ",".join(args.channels or DEMO_GROUPS)] if tripod else \
            ["--channel", args.channel or DEMO_GROUP]
        common = ["--interface", "udp_multicast", *where, "--bus-option", f"port={_free_udp_port(3 if tripod else 1)}"]
    else:
        where = ["--channels", ",".join(args.channels or ("vcan0", "vcan1", "vcan2"))] if tripod else \
            ["--channel", args.channel or "vcan0"]
        common = ["--interface", "socketcan", *where]
    mode = ["--lockstep"] if args.lockstep else []
    policy = ["--leg-fault-policy", args.leg_fault_policy] if args.leg_fault_policy else []
    arm = ["--arm-fresh", str(args.arm_fresh)] if args.arm_fresh else []
    duration = ["--duration-s", repr(args.duration_s)] if args.duration_s is not None else []
    schedule = ["--schedule", str(sc.schedule.path)] if getattr(sc, "schedule", None) is not None else []

    def fill(staging: pathlib.Path) -> int:
        node = subprocess.Popen([*exe, "node", *common, *mode, *policy, *arm, *schedule, "--arm", "--lander", str(args.lander),
                                 "--gains", str(args.gains), "--allow-fault", "--stats", str(staging / "node.json")],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        plant = None
        try:
            _wait_until_ready(node, args.start_timeout)
            relay = threading.Thread(target=lambda: [print(line, end="", flush=True) for line in node.stdout],
                                     daemon=True)
            relay.start()
            plant = subprocess.Popen([*exe, "plant", str(args.scenario), *common, *mode, *duration, "--output",
                                      str(staging / "plant")])
            if plant.wait() == 2:
                raise CommandError("the plant refused to run (its message is above)")
            if node.poll() is None:
                node.terminate()
            node.wait(timeout=60)
            relay.join(timeout=5)
        finally:  # Ctrl-C, a refusal, a timeout: neither process outlives the demo, and both are reaped
            for child in (plant, node):
                if child is not None and child.poll() is None:
                    child.kill()
                    child.wait()
        if (staging / "plant").is_dir():  # the plant's files beside the node's (the plant swaps in its own folder)
            for f in (staging / "plant").iterdir():
                f.rename(staging / f.name)
            (staging / "plant").rmdir()
        if (staging / "series.csv").exists():
            plant_json = json.loads((staging / "plant.json").read_text())
            summary = plant_json["summary"]
            if tripod:  # the plant does not know the node's policy; the node's report says it
                summary["leg_fault_policy"] = json.loads((staging / "node.json").read_text())["leg_fault_policy"]
            landing = Landing(sc, report.read_series_csv(staging / "series.csv"), summary)
            text = report.tripod_summary_text(landing) if tripod else report.summary_text(landing)
            (staging / "summary.txt").write_text(text + "\n")
            if not args.no_figures and tripod:
                from firmware_sim.tripod.figures import write_tripod_figures

                write_tripod_figures(landing, staging)
            elif not args.no_figures:
                report.write_landing_figures(landing, staging)
        return plant.returncode

    rc = folder.write(fill)
    written = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    say(f"demo: wrote {out}/: {', '.join(written) if written else 'nothing'}")
    return rc


def _wait_until_ready(node: subprocess.Popen, timeout_s: float) -> None:
    """Relay the node's lines until it says it is ready; CommandError if it ends or stays silent first."""
    ready = threading.Event()
    lines: list[str] = []

    def read() -> None:
        for line in node.stdout:
            print(line, end="", flush=True)
            lines.append(line)
            if "node: ready" in line:
                ready.set()
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout_s
    while not ready.wait(0.05):
        if not reader.is_alive() or node.poll() is not None:
            reader.join(timeout=1)
            if ready.is_set():
                return
            raise CommandError("the node did not start" + (": its message is above" if lines else ", and said nothing"))
        if time.monotonic() > deadline:
            raise CommandError(f"the node was not ready within {timeout_s:g} s (--start-timeout)")
    reader.join(timeout=1)
