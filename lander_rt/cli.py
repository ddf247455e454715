"""``lander-rt``: the command line.

The flight side's subcommands are here:

  node          the controller node on a CAN bus (real time at 1 kHz, or lockstep)
  command       a ground station's request to the node (arm, disarm, reset), with its challenge
  bus-load      worst-case bus load of the DBC's cyclic frames
  torque        evaluate the impedance law at one joint state and foot force
  export-gains  write a gains YAML file as a C header for a flight build
  export-lander write a lander file's controller, supervisor and lifecycle as a C header
  check         validate configuration files against the schema
  schema        list every configuration key with its unit, range and meaning

The ground side's (simulate, sweep, sweep-query, plant, demo: ``firmware_sim/cli/commands.py``)
join them through the ``lander_rt.commands`` entry-point group, so this module never
imports ``firmware_sim``: an installation without the ground side offers the flight
subcommands alone, and names what is missing when a ground subcommand is asked for.

Configuration and other user errors print one line per problem and exit with status 2;
no output file is created or changed then.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pathlib
import signal
import sys
from importlib.metadata import entry_points

from lander_rt import config
from lander_rt.errors import CommandError
from lander_rt.outputs import check_output_file, current_folder_gone, same_path, write_atomically
from lander_rt.shipped import shipped_config
from lander_rt.termination import Terminated, Termination

EXIT_CONFIG = 2      # a user error: one line naming what is wrong
EXIT_FAULT = 3       # the node ended in FAULT (without --allow-fault); a simulation diverged
EXIT_PEER_LOST = 4   # the peer fell silent for --peer-limit
EXIT_OUT_OF_STEP = 5  # lockstep broke: the plant took a command this node did not send, or a second plant answers
EXIT_INTERRUPTED = 130  # Ctrl-C (SIGINT)
EXIT_TERMINATED = 143   # SIGTERM
EXIT_BROKEN_PIPE = 141  # the output's reader closed it (128 + SIGPIPE, as a shell reports it)
COMMANDS_GROUP = "lander_rt.commands"
DEFAULT_LANDER = "lander.yaml"          # shipped configuration files (lander_rt/shipped.py)
DEFAULT_GAINS = "gains/case_a.yaml"


def say(*parts) -> None:
    print(*parts, flush=True)


def stop_on_signals() -> list:
    """A list that SIGINT and SIGTERM append their number to: a long-running loop (the node, the plant)
    polls it and ends its run cleanly, writes what it owes, then exits with ``signal_exit(stopping)``."""
    stopping: list = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda number, _frame: stopping.append(number))
    return stopping


def signal_exit(stopping: list) -> int | None:
    """The exit code of a run that a signal ended (130 SIGINT, 143 SIGTERM), None if none did."""
    if not stopping:
        return None
    return EXIT_INTERRUPTED if stopping[0] == signal.SIGINT else EXIT_TERMINATED


# ---------------------------------------------------------------------- shared arguments
def positive_int(text: str) -> int:
    """argparse type: an integer of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not at least 1")
    return value


def _number(text: str, ok, needed: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and ok(value)):
        raise argparse.ArgumentTypeError(f"{text} is not {needed}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number above 0."""
    return _number(text, lambda v: v > 0.0, "a finite number above 0")


def wait_seconds(text: str) -> float:
    """argparse type: a wait, s: above 0 and at most an hour (the node's own longest, node.MAX_WAIT_S)."""
    return _number(text, lambda v: 0.0 < v <= 3600.0, "a number of seconds above 0 and at most 3600")


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    return _number(text, lambda v: True, "a finite number")


def input_paths(args: argparse.Namespace) -> dict:
    """The files a run reads, by option (an output may be none of them)."""
    return {option: getattr(args, name, None) for option, name in
            (("--lander", "lander"), ("--gains", "gains"), ("--schedule", "schedule"), ("--replay", "replay"),
             ("the scenario", "scenario"))}


def check_outputs(args: argparse.Namespace) -> None:
    """--record and --stats, checked before a run starts (one line): neither an input nor the other."""
    from lander_rt.recording import check_record_path

    inputs = input_paths(args)
    if getattr(args, "record", None):
        check_record_path(args.record, inputs)
    if getattr(args, "stats", None):
        check_output_file(args.stats, "--stats", inputs)
        if getattr(args, "record", None) and same_path(pathlib.Path(args.stats), pathlib.Path(args.record)):
            raise CommandError(f"--stats {args.stats}: is also the --record file; give each output its own name")


def add_settings_arguments(parser: argparse.ArgumentParser, settings_class) -> None:
    """One option per field of a settings dataclass that declares one (lander_rt.config.setting),
    with the dataclass's default: the defaults are defined there, once."""
    for f in dataclasses.fields(settings_class):
        if "option" in f.metadata:
            default = "" if f.default is None else f" (default {f.default})"
            parser.add_argument(f.metadata["option"], dest=f.name, type=f.metadata["type"], default=f.default,
                                help=f"{f.metadata['help']}{default}")


def settings_from(settings_class, args: argparse.Namespace):
    """The settings dataclass from the options add_settings_arguments added (CommandError if invalid)."""
    try:
        return settings_class(**{f.name: getattr(args, f.name) for f in dataclasses.fields(settings_class)
                                 if "option" in f.metadata})
    except ValueError as err:
        raise CommandError(str(err)) from None


def bus_option(text: str) -> tuple[str, object]:
    """argparse type of --bus-option: KEY=VALUE, the value an int or float where it reads as one."""
    key, sep, value = text.partition("=")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"{text!r} is not KEY=VALUE (e.g. port=43113)")
    for kind in (int, float):
        try:
            return key, kind(value)
        except ValueError:
            pass
    return key, value


TRIPOD_LEGS = 3


def channel_list(text: str) -> list[str]:
    """argparse type of --channels: three comma-separated channels, each its own."""
    channels = [c.strip() for c in text.split(",")]
    if len(channels) != TRIPOD_LEGS or not all(channels):
        raise argparse.ArgumentTypeError(f"{text!r} is not {TRIPOD_LEGS} channels separated by commas "
                                         "(e.g. vcan0,vcan1,vcan2)")
    if len(set(channels)) != len(channels):
        raise argparse.ArgumentTypeError(f"{text!r} names a channel twice: each leg needs its own bus")
    return channels


def bus_where(args: argparse.Namespace) -> str:
    """The bus or buses a process serves, as said when ready."""
    if getattr(args, "channels", None):
        return f"{args.interface} {','.join(args.channels)} (a tripod: leg i on bus i)"
    return f"{args.interface} {args.channel}"


def open_transport(args: argparse.Namespace, bitrate: int | None = None):
    """The transport of the bus arguments: --channel's one bus (a FrameIO) or --channels' three (a
    MultiFrameIO); either shuts its buses down when closed. BusUnavailable if one cannot be opened."""
    from lander_rt import bus as canbus

    opener = canbus.open_buses if args.channels else canbus.open_frame_io
    return opener(args.interface, args.channels or args.channel, bitrate, record=args.record,
                  fast=not args.generic_io, **bus_options(args))


def bus_options(args: argparse.Namespace) -> dict:
    given = getattr(args, "bus_option", None) or []
    keys = [k for k, _ in given]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise CommandError(f"--bus-option {twice[0]}: given {keys.count(twice[0])} times; give it once")
    return dict(given)


def add_bus_arguments(parser: argparse.ArgumentParser, lockstep: bool = True, record: bool = True) -> None:
    parser.add_argument("--interface", default="socketcan", help="python-can interface: socketcan, udp_multicast "
                        "(processes on one machine, no kernel CAN), pcan, kvaser, ... (default socketcan)")
    parser.add_argument("--channel", default="vcan0", help="python-can channel: vcan0, can0, a multicast group "
                        "for udp_multicast (e.g. 239.74.163.2), ... (default vcan0)")
    parser.add_argument("--channels", type=channel_list, default=None, metavar="CH0,CH1,CH2",
                        help="a tripod: three buses, leg i on the i-th (vcan0,vcan1,vcan2; can0,can1,can2; for "
                             "udp_multicast three groups, bus i on port P + i); replaces --channel (default: one "
                             "bus, a single leg)")
    parser.add_argument("--bus-option", type=bus_option, action="append", metavar="KEY=VALUE",
                        help="a further argument of the python-can bus, e.g. port=43113 for udp_multicast "
                             "(repeatable; default: none)")
    if lockstep:
        parser.add_argument("--lockstep", action="store_true", help="lockstep: the plant's frames drive time, one tick "
                            "per tick key (default: real time, 1 kHz on the wall clock)")
    if record:
        parser.add_argument("--record", type=output_str, default=None, help="record the traffic into this file, its format by "
                            "extension: .log (candump), .blf, .asc, .csv, .trc, .mf4, .db (default: no recording)")
    parser.add_argument("--generic-io", action="store_true", help="python-can send/recv even on SocketCAN (default: SocketCAN's raw socket, "
                        "python-can's path on other interfaces)")


def add_controller_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--lander", default=shipped_config(DEFAULT_LANDER), type=pathlib.Path,
                        help=f"the lander file (default: the shipped {DEFAULT_LANDER}, {shipped_config(DEFAULT_LANDER)})")
    parser.add_argument("--gains", default=shipped_config(DEFAULT_GAINS), type=pathlib.Path,
                        help=f"the gains file (default: the shipped {DEFAULT_GAINS}, {shipped_config(DEFAULT_GAINS)})")


# ---------------------------------------------------------------------- torque
def register_torque(sub) -> None:
    p = sub.add_parser("torque", help="evaluate the impedance law at one state")
    add_controller_arguments(p)
    p.add_argument("--q1", type=float, default=None, help="hip angle, rad (default: the reference pose)")
    p.add_argument("--q2", type=float, default=None, help="knee angle, rad (default: the reference pose)")
    p.add_argument("--dq1", type=float, default=0.0, help="hip rate, rad/s (default 0)")
    p.add_argument("--dq2", type=float, default=0.0, help="knee rate, rad/s (default 0)")
    p.add_argument("--normal", type=float, default=0.0, help="normal force f_imp on the foot along +y, N (default 0)")
    p.add_argument("--friction", type=float, default=0.0, help="friction f_f on the foot along +x, N (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON, a non-finite value as null (default: text)")
    p.set_defaults(func=cmd_torque)


def _finite_or_null(v):
    """JSON has no NaN or Infinity: a non-finite number becomes null (its status says why)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite_or_null(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_finite_or_null(x) for x in v]
    return v


def cmd_torque(args: argparse.Namespace) -> int:
    from lander_rt.core import Controller, Status

    ctl = Controller(config.load_lander(args.lander), config.load_gains(args.gains))
    q1 = ctl.reference_pose[0] if args.q1 is None else args.q1
    q2 = ctl.reference_pose[1] if args.q2 is None else args.q2
    out = ctl.evaluate((q1, q2), (args.dq1, args.dq2), (args.normal, args.friction))
    status = Status(out["status"])
    result = {
        "gains": str(args.gains),
        "joint_state": {"q1_rad": q1, "q2_rad": q2, "dq1_radps": args.dq1, "dq2_radps": args.dq2},
        "foot_force": {"normal_n": args.normal, "friction_n": args.friction},
        "tau_hip_nm": float(out["tau"][0]),
        "tau_knee_nm": float(out["tau"][1]),
        "tau_demand_nm": [float(v) for v in out["tau_demand"]],
        "qdd_desired_radps2": [float(v) for v in out["qdd_desired"]],
        "status": [s.name for s in Status if s and s in status] or ["OK"],
    }
    if args.json:
        print(json.dumps(_finite_or_null(result), indent=2, allow_nan=False))
        return 0
    print(f"gains            {args.gains}")
    print(f"joint state      q1 = {q1:.6f} rad, q2 = {q2:.6f} rad, "
          f"dq1 = {args.dq1:g} rad/s, dq2 = {args.dq2:g} rad/s")
    print(f"foot force       f_imp = {args.normal:g} N, f_f = {args.friction:g} N")
    print(f"torque (Eq. 14)  hip = {result['tau_hip_nm']:.3f} N m, knee = {result['tau_knee_nm']:.3f} N m")
    print(f"q''_d (Eq. 13)   [{out['qdd_desired'][0]:.4f}, {out['qdd_desired'][1]:.4f}] rad/s^2")
    print(f"status           {' | '.join(result['status'])}")
    return 0


# ---------------------------------------------------------------------- node
def register_node(sub) -> None:
    from lander_rt.node import NodeSettings

    p = sub.add_parser("node", help="the controller node on a CAN bus")
    add_bus_arguments(p)
    add_settings_arguments(p, NodeSettings)
    add_controller_arguments(p)
    p.add_argument("--arm", action="store_true", help="request arming at start (default: wait for a NodeCommand Arm on the bus)")
    p.add_argument("--ticks", type=positive_int, default=None, help="stop after this many ticks (default: run until "
                   "stopped, the plant's EndOfRun or the end of a replay)")
    p.add_argument("--stats", type=output_file, default=None, help="write the run's report into this JSON file "
                   "(default: none)")
    p.add_argument("--replay", type=pathlib.Path, default=None, help="drive the node from a recording instead of a "
                   "bus (.log, .blf, .asc, ...; default: the bus)")
    p.add_argument("--no-rt", action="store_true", help="do not ask for SCHED_FIFO and mlockall (default: real time asks, and says what "
                        "was granted)")
    p.add_argument("--bitrate", type=positive_int, default=1_000_000,
                   help="the bus's bit rate, bit/s: the load check's, and the adapter's where python-can sets it "
                        "(SocketCAN: set with ip link) (default 1000000)")
    p.add_argument("--allow-fault", action="store_true", help="exit 0 even when ending in FAULT, or a tripod with a leg "
                   "in FAULT (default: exit 3)")
    p.add_argument("--leg-fault-policy", choices=("isolate", "all"), default=None, help="a tripod (--channels): "
                   "what one leg's fault does to the others, instead of the lander file's "
                   "tripod_lifecycle.leg_fault_policy (default: the lander file's)")
    p.add_argument("--schedule", type=pathlib.Path, default=None, help="a gain schedule file: the gains picked from "
                   "the NavEstimate frames, latched at touchdown (docs/schedule.md; default: --gains throughout)")
    p.set_defaults(func=cmd_node)


def _node_transitions_printer(node):
    """A stop condition that also prints each new lifecycle transition."""
    printed = [len(node.report.transitions)]

    printed_legs = [0]

    def print_new() -> None:
        while len(node.report.transitions) > printed[0]:
            tick, state, fault = node.report.transitions[printed[0]]
            say(f"node: tick {tick}: {state} {fault}")
            printed[0] += 1
        while len(node.report.leg_transitions) > printed_legs[0]:
            tick, leg, state, fault = node.report.leg_transitions[printed_legs[0]]
            say(f"node: tick {tick}: leg {leg} {state} {fault}")
            printed_legs[0] += 1

    return print_new


def cmd_node(args: argparse.Namespace) -> int:
    from lander_rt.core import Controller
    from lander_rt.loop import request_realtime
    from lander_rt.core import Lifecycle
    from lander_rt.node import (SECOND_SENDER_TICKS, ControllerNode, NodeSettings, SchedulerTooLarge, replay_io,
                                run_lockstep, run_realtime)
    from lander_rt.protocol.busload import BusOverloaded, check_bus_load
    from lander_rt.protocol.codec import default_protocol
    from lander_rt.protocol.rejection import Rejection

    protocol = default_protocol()
    try:
        check_bus_load(protocol, args.bitrate)
    except BusOverloaded as err:
        raise CommandError(f"--bitrate {args.bitrate}: {str(err).splitlines()[0].rstrip(':')}: the DBC's frames do not fit "
                           f"(lander-rt bus-load --bitrate {args.bitrate} shows each bus)") from None
    check_outputs(args)
    if args.channels and args.replay:
        raise CommandError("--replay drives a single leg's node from one bus's recording; it does not go with "
                           "--channels")
    if args.leg_fault_policy and not args.channels:
        raise CommandError("--leg-fault-policy is a tripod's: give the three buses with --channels")
    schedule = None
    if args.schedule is not None:
        from lander_rt.schedule import load_schedule

        schedule = load_schedule(args.schedule)
    gains = config.load_gains(args.gains)
    controller = Controller(config.load_lander(args.lander), gains)
    try:
        node = ControllerNode(controller, protocol, settings_from(NodeSettings, args), armed=args.arm,
                              legs=TRIPOD_LEGS if args.channels else 1, policy=args.leg_fault_policy,
                              schedule=schedule)
    except SchedulerTooLarge as err:
        raise CommandError(f"--schedule {args.schedule}: {err}") from None
    node.report.lander = flown_files(args.lander, args.gains, gains, args.schedule, schedule)
    say("node: flies " + ", ".join(f"{kind} {entry['file']} ({entry['crc']})"
                                   for kind, entry in node.report.lander.items()))
    stopping = stop_on_signals()
    print_new = _node_transitions_printer(node)

    def stop() -> bool:
        print_new()
        return bool(stopping)

    io = (replay_io(args.replay, protocol, args.lockstep, record=args.record, realtime=not args.lockstep) if args.replay
          else open_transport(args, args.bitrate))
    for warning in getattr(io, "warnings", ()):
        say(f"node: replay {args.replay}: {warning}")
    if not args.lockstep and not args.no_rt:  # once the bus or the recording is open: a failure there asks nothing
        node.report.realtime_notes = request_realtime()
        for note in node.report.realtime_notes:
            say(f"node: {note}")
    where = f"replay {args.replay}" if args.replay else bus_where(args)
    policy = f", leg fault policy {node.supervisor.policy.leg_fault_policy}" if args.channels else ""
    say(f"node: ready on {where} ({'lockstep' if args.lockstep else 'real time'}, "
        f"{'armed' if args.arm else 'not armed'}{policy})")
    try:
        if args.lockstep:
            report = run_lockstep(node, io, args.ticks if args.ticks is not None else 10**12, stop=stop)
        else:
            report = run_realtime(node, io, args.ticks, stop=stop)
        print_new()
    finally:
        io.close()
    result = {**report.as_dict(), "final_state": node.state.name, "final_fault": node.fault.name}
    if args.channels:
        result["leg_fault_policy"] = node.supervisor.policy.leg_fault_policy
        for leg in result["legs"]:
            leg.update(channel=args.channels[leg["bus"]], final_state=node.supervisor.leg_lifecycle(leg["bus"]).name,
                       final_fault=node.supervisor.leg_fault(leg["bus"]).name)
    if args.stats:
        write_atomically(args.stats, json.dumps(result, indent=2) + "\n")
    timing = report.timing or {}
    say(f"node: {report.ticks} ticks, {timing.get('misses', 0)} missed, final {node.state.name} "
        f"{node.fault.name}, rejected {report.rejected.by_reason() or 'none'}, ended by {report.ended_by}")
    for leg in report.legs:
        bus = leg["bus"]
        say(f"node: leg {bus} on {args.channels[bus]}: {node.supervisor.leg_lifecycle(bus).name} "
            f"{node.supervisor.leg_fault(bus).name}, rejected {leg['rejected_by_reason'] or 'none'}")
    if node.peer_diverged:
        say("node: the plant reported that its state diverged (PlantStatus Diverged): the run is not a landing")
    foreign = report.rejected.of_reason(Rejection.FOREIGN)
    if foreign:
        say(f"node: frames with this node's own IDs came from another sender ({foreign}): a second controller "
            f"on the bus, or frames replayed onto it")
    conflicting = report.rejected.of_reason(Rejection.CONFLICTING)
    if conflicting:
        say(f"node: frames of ticks already taken came again with other contents ({conflicting}): a second plant "
            f"on the bus, a recording of several buses replayed as one, or babble that passed the CRC")
    if report.ended_by == "peer_limit":
        refused = sum(link.refused_since_valid for link in node.links)
        say(f"node: the peer was silent for {node.settings.peer_limit_s:g} s (--peer-limit)" + (
            f": no valid state frame, though {refused} came and were refused since the last one (the plant steps "
            f"with another node, runs in the other mode, or the bus corrupts its frames)" if refused else ""))
        return EXIT_PEER_LOST
    if report.ended_by == "plant_mode":
        say(f"node: the plant runs {'in real time' if args.lockstep else 'in lockstep'} (PlantStatus Mode) and this "
            f"node {'in lockstep' if args.lockstep else 'in real time'}: start both with --lockstep, or neither")
        return EXIT_CONFIG
    if report.ended_by == "out_of_step":
        say("node: the plant's PlantStatus says it is a tick ahead: it took a command this node did not send (a "
            "second controller on the bus, or a forged frame); the run is not this node's, ended")
        return EXIT_OUT_OF_STEP
    if report.ended_by == "second_plant":
        say(f"node: {SECOND_SENDER_TICKS} ticks in a row brought two different frames of one kind for the tick: more "
            f"than one plant answers on a bus; the run is not one plant's, ended")
        return EXIT_OUT_OF_STEP
    if (code := signal_exit(stopping)) is not None:  # stopped by the operator: statistics written, then say so
        say(f"node: stopped by {signal.Signals(stopping[0]).name}")
        return code
    # A tripod's lander DEGRADED has a leg in FAULT: an ended run says so too.
    return 0 if node.state not in (Lifecycle.FAULT, Lifecycle.DEGRADED) or args.allow_fault else EXIT_FAULT


def flown_files(lander: pathlib.Path, gains_path: pathlib.Path, gains, schedule_path, schedule) -> dict:
    """The files a node flies, each with its CRC: the lander file's bytes (zlib CRC-32), the gains' and
    the schedule's as their exported headers say (LRT_GAINS_CRC32, LRT_SCHEDULE_CRC32)."""
    import zlib

    from lander_rt import c_headers

    out = {"lander": {"file": str(lander), "crc": f"file CRC-32 0x{zlib.crc32(lander.read_bytes()):08X}"},
           "gains": {"file": str(gains_path), "crc": f"LRT_GAINS_CRC32 0x{c_headers.gains_crc32(gains):08X}"}}
    if schedule is not None:
        from lander_rt.schedule import schedule_crc32

        out["schedule"] = {"file": str(schedule_path), "crc": f"LRT_SCHEDULE_CRC32 0x{schedule_crc32(schedule):08X}"}
    return out


# ---------------------------------------------------------------------- command
def register_command(sub) -> None:
    from lander_rt.protocol.commanding import REQUESTS

    p = sub.add_parser("command", help="send the node a request (arm, disarm, reset) as a ground station does",
                       description="A ground station's NodeCommand: each request waits for the node's challenge "
                                   "(NodeChallenge), carries it, and waits for the node to draw a new one (accepted) "
                                   "or to count it refused. Exit 0 if every request was accepted, 2 otherwise.")
    p.add_argument("requests", nargs="+", choices=sorted(REQUESTS), metavar="REQUEST",
                   help=f"one or more of {', '.join(sorted(REQUESTS))}, sent in order (e.g. reset arm)")
    add_bus_arguments(p, lockstep=False, record=False)
    p.add_argument("--timeout", type=wait_seconds, default=2.0, help="s to wait for the node's challenge, and "
                   "for its answer to each request (default 2; at most 3600)")
    p.set_defaults(func=cmd_command)


def cmd_command(args: argparse.Namespace) -> int:
    from lander_rt.protocol.codec import default_protocol
    from lander_rt.protocol.commanding import NodeCommander, send_request

    protocol = default_protocol()
    args.record = None
    commander = NodeCommander(protocol)
    with open_transport(args) as io:
        for request in args.requests:
            outcome = send_request(io, protocol, request, args.timeout, commander=commander)
            say(f"command {request}: {outcome.detail}")
            if not outcome.accepted:
                return EXIT_CONFIG
    return 0


# ---------------------------------------------------------------------- bus-load
def register_bus_load(sub) -> None:
    p = sub.add_parser("bus-load", help="worst-case load of each bus the DBC names")
    p.add_argument("--bitrate", type=positive_int, default=1_000_000, help="the bus's bit rate, bit/s (default 1000000)")
    p.add_argument("--rate", type=positive_float, default=1000.0, help="the control rate, Hz (default 1000)")
    p.set_defaults(func=cmd_bus_load)


def cmd_bus_load(args: argparse.Namespace) -> int:
    from lander_rt.protocol.busload import BusOverloaded, bus_loads, check_bus_load
    from lander_rt.protocol.codec import default_protocol

    protocol = default_protocol()
    print("\n\n".join(load.table() for load in bus_loads(protocol, args.bitrate, args.rate)))
    try:
        check_bus_load(protocol, args.bitrate, args.rate)
    except BusOverloaded as err:
        print(f"lander-rt bus-load: refused: {str(err).splitlines()[0].rstrip(':')}", file=sys.stderr)
        return EXIT_CONFIG
    return 0


# ---------------------------------------------------------------------- export-gains, check, schema
def register_export_gains(sub) -> None:
    p = sub.add_parser("export-gains", help="write a gains file as a C header")
    p.add_argument("gains", type=pathlib.Path, help="a gains YAML file (configs/gains/*.yaml)")
    p.add_argument("-o", "--output", type=output_file, default=None, help="header path (default: stdout)")
    p.set_defaults(func=cmd_export_gains)


def cmd_export_gains(args: argparse.Namespace) -> int:
    from lander_rt import c_headers

    gains = config.load_gains(args.gains)
    return write_header(args.output, lambda: c_headers.gains_header(gains, printable(args.gains)),
                        c_headers.gains_crc32(gains), {"the gains file": args.gains})


def printable(path) -> str:
    """A path as text that any file or terminal takes (a name that is not UTF-8 shown with escapes)."""
    return os.fsencode(str(path)).decode("utf-8", "backslashreplace")


def write_header(output: pathlib.Path | None, header, crc: int, inputs: dict) -> int:
    """A generated header (``header()``) to stdout, or whole to output (checked before it is made:
    never over one of ``inputs``)."""
    if output is not None:
        check_output_file(output, "-o", inputs)
    text = header()
    if output is None:
        sys.stdout.write(text)
    else:
        write_atomically(output, text)
        print(f"wrote {output} (CRC-32 0x{crc:08X})", file=sys.stderr)
    return 0


def register_export_lander(sub) -> None:
    p = sub.add_parser("export-lander", help="write a lander file's controller, supervisor and lifecycle as a C header")
    p.add_argument("lander", type=pathlib.Path, help="a lander YAML file (configs/lander.yaml)")
    p.add_argument("-o", "--output", type=output_file, default=None, help="header path (default: stdout)")
    p.set_defaults(func=cmd_export_lander)


def cmd_export_lander(args: argparse.Namespace) -> int:
    from lander_rt import c_headers
    from lander_rt.core import Controller, TripodLifecycle

    lander = config.load_lander(args.lander)
    # The core's own checks: the controller (with the shipped gains: the header holds none), the
    # supervisor and the tripod's lifecycle.
    TripodLifecycle(lander.supervisor, lander.tripod_lifecycle,
                    Controller(lander, config.load_gains(shipped_config(DEFAULT_GAINS))))
    return write_header(args.output, lambda: c_headers.lander_header(lander, printable(args.lander)),
                        c_headers.controller_crc32(lander), {"the lander file": args.lander})


def register_export_schedule(sub) -> None:
    p = sub.add_parser("export-schedule", help="write a gain schedule file as a C header")
    p.add_argument("schedule", type=pathlib.Path, help="a schedule YAML file (configs/schedules/*.yaml)")
    p.add_argument("-o", "--output", type=output_file, default=None, help="header path (default: stdout)")
    p.add_argument("--lander", default=shipped_config(DEFAULT_LANDER), type=pathlib.Path,
                   help=f"the lander file whose controller checks each band (default: the shipped {DEFAULT_LANDER})")
    p.set_defaults(func=cmd_export_schedule)


def cmd_export_schedule(args: argparse.Namespace) -> int:
    from lander_rt import schedule as gs
    from lander_rt.core import GainScheduler

    loaded = gs.load_schedule(args.schedule)
    GainScheduler(config.load_lander(args.lander), loaded)  # the core's own check of every band
    if gs.node_note(loaded):
        print(f"lander-rt export-schedule: note: {gs.node_note(loaded).removeprefix('; ')}", file=sys.stderr)
    inputs = {"the schedule file": args.schedule, "--lander": args.lander,
              **{f"band {i}'s gains": path for i, path in enumerate(loaded.gains_paths)}}
    return write_header(args.output, lambda: gs.schedule_header(loaded, printable(args.schedule)),
                        gs.schedule_crc32(loaded), inputs)


KINDS_GROUP = "lander_rt.config_kinds"  # kinds of file the ground side adds: scenario, sweep


def config_kind_names() -> list[str]:
    """Every kind of configuration file: the flight side's, then those the ground side registers."""
    return list(config.SCHEMAS) + [ep.name for ep in entry_points(group=KINDS_GROUP) if ep.name not in config.SCHEMAS]


def config_kind(name: str) -> config.ConfigKind:
    """A kind of configuration file by name (CommandError, naming the extra, if the ground side cannot load)."""
    if name in config.SCHEMAS:
        return config.ConfigKind(config.SCHEMAS[name], lambda path: config.load(name, path))
    (ep,) = [ep for ep in entry_points(group=KINDS_GROUP) if ep.name == name]
    try:
        return ep.load()()
    except ImportError as err:
        raise CommandError(f"{name} files need the ground side (firmware_sim), which cannot be imported: {err}; "
                           f"install it with pip install 'lander_rt[sim]'") from None


def register_check(sub) -> None:
    kinds = config_kind_names()
    p = sub.add_parser("check", help="validate configuration files (and the files they name)",
                       description="Validate configuration files against their schema: one line per file, "
                                   "exit 2 at the first problem, naming the file, key, value and allowed range.")
    p.add_argument("kind", choices=kinds, help=f"the kind of file: {', '.join(kinds)}")
    p.add_argument("files", nargs="+", type=pathlib.Path, help="the files to check")
    p.set_defaults(func=cmd_check)


def cmd_check(args: argparse.Namespace) -> int:
    kind = config_kind(args.kind)
    for path in args.files:
        summary = kind.summary(kind.load(path))
        print(f"{path}: ok ({args.kind}{': ' + summary if summary else ''})")
    return 0


def register_schema(sub) -> None:
    kinds = config_kind_names()
    p = sub.add_parser("schema", help="list configuration keys with unit, allowed range and meaning")
    p.add_argument("kind", nargs="?", choices=kinds, help=f"one kind (default: all): {', '.join(kinds)}")
    p.set_defaults(func=cmd_schema)


def cmd_schema(args: argparse.Namespace) -> int:
    for name in [args.kind] if args.kind else config_kind_names():
        print(f"# {name}")
        rows = list(config.schema_rows(config_kind(name).model))
        width = max(len(r[0]) for r in rows)
        for key, unit, allowed, meaning in rows:
            print(f"{key:<{width}}  {unit:<7} {allowed:<36} {meaning}")
        print()
    return 0


# ---------------------------------------------------------------------- the parser
FLIGHT_COMMANDS = (register_node, register_command, register_bus_load, register_torque, register_export_gains,
                   register_export_lander, register_export_schedule,
                   register_check,
                   register_schema)


def _register_unavailable(sub, name: str, err: Exception) -> None:
    """A ground subcommand whose module cannot be imported: it says so, in one line."""
    p = sub.add_parser(name, help="(ground side: not installed)", add_help=False)
    p.add_argument("rest", nargs=argparse.REMAINDER)

    def unavailable(_args) -> int:
        raise CommandError(f"needs the ground side (firmware_sim), which cannot be imported: {err}")

    p.set_defaults(func=unavailable)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="lander-rt", description="Impedance-controlled landing gear: "
                                     "the controller node, its configuration, and (ground side) simulations.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for register in FLIGHT_COMMANDS:
        register(sub)
    for ep in entry_points(group=COMMANDS_GROUP):
        try:
            ep.load()(sub)
        except ImportError as err:
            _register_unavailable(sub, ep.name, err)
    return parser


def output_str(text: str) -> str:
    """output_path's rule for an option kept as a string (--record: python-can picks the format by it)."""
    return str(output_file(text))


def output_path(text: str) -> pathlib.Path:
    """An output option's path (argparse type): not empty (which would be the current folder) and not
    ``-`` (standard output is where a command writes without the option)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("empty: give a path")
    if text == "-":
        raise argparse.ArgumentTypeError("'-': give a file name (without the option the output goes to standard "
                                         "output where it can)")
    return pathlib.Path(text)


def output_file(text: str) -> pathlib.Path:
    """output_path's rule for a file (--stats, a header's -o): and not a name ending with / (a folder's)."""
    path = output_path(text)
    if text.endswith("/"):
        raise argparse.ArgumentTypeError(f"{text}: ends with /, which names a folder; give a file name")
    return path


class Parser(argparse.ArgumentParser):
    """argparse's parser, whose help and usage, if they cannot be written (``--help > /dev/full``), say so
    (argparse drops the error and exits 0); its subcommands' parsers are of this class too."""

    def _print_message(self, message: str, file=None) -> None:
        if message:
            file = file or sys.stdout
            file.write(message)
            file.flush()


def main(argv: list[str] | None = None) -> int:
    if sys.stdout is None:  # started with its output closed (>&-): whatever it said would be lost
        if sys.stderr is not None:
            print("lander-rt: standard output is closed: nothing it says could be read; give it a file (> out.txt) "
                  "or /dev/null", file=sys.stderr)
        return EXIT_CONFIG
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt:  # Ctrl-C while the subcommands load
        print("lander-rt: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # --help | head: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as err:  # --help > /dev/full (Parser lets it through)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # (nothing left to fail at exit)
        try:
            print(f"lander-rt: the help could not be written: {err.strerror or err}", file=sys.stderr)
        except OSError:  # (standard error is the full one)
            pass
        return EXIT_CONFIG
    with Termination() as termination:  # SIGTERM unwinds like Ctrl-C: a half-written output is removed
        try:
            rc = _run(args)
        except Terminated:  # while an error was being said
            rc = _terminated(args)
        termination.disarm()
        if termination.caught and rc != EXIT_TERMINATED:  # raised where Python swallowed it: say it now
            rc = _terminated(args, "its output stands as written")
    return rc


def _terminated(args, note: str = "") -> int:
    print(f"lander-rt {args.command}: terminated" + (f" ({note})" if note else ""), file=sys.stderr)
    return EXIT_TERMINATED


def _run(args) -> int:
    try:
        return args.func(args)
    except config.ConfigError as err:
        print(err, file=sys.stderr)
        return EXIT_CONFIG
    except CommandError as err:
        print(f"lander-rt {args.command}: {err}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print(f"lander-rt {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        return _terminated(args)
    except BrokenPipeError:  # the reader left (| head): stop quietly, as cat does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as err:  # a path the user gave that cannot be written or read (a folder, read-only, full)
        where = f"{printable(err.filename)}: " if err.filename else ""
        why = err.strerror or err
        if not err.filename and current_folder_gone():
            why = "the current folder no longer exists (removed after the shell entered it): cd to one first"
        print(f"lander-rt {args.command}: {where}{why}", file=sys.stderr)
        return EXIT_CONFIG



if __name__ == "__main__":
    sys.exit(main())
