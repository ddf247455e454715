"""The fault soak: the node, the plant and a ground station on one bus for a long run, each behind a
seeded fault injector that hits every ID it sends, and every frame audited by what its receiver did.

Injected (firmware_sim/emulator/fault_injection.py), drawn frame by frame so that faults overlap: every class
but the frozen peer (drop, delay, duplicate, reorder, 1- and 2-bit flips, wrong length, stuck
counter, babble not redrawn, replay of an earlier frame, silence), on every ID each party sends,
both directions, the ground's NodeCommand frames included; and at the plant, sensor dropouts (an
input without a reading, Valid = 0, for 1 to 60 ticks) which past the stale budget latch
STALE_INPUT. The ground resets and re-arms the node after each latched fault, with the node's
challenge, as ``lander-rt command`` does.

Audited: each injector records every frame it put on the bus and the fault that made it; each
receiver (node, plant, ground) records every frame it received and its verdict (taken, or the
reason it was refused). The two are joined frame by frame, so detection is what the receivers
counted, per fault class and per reason, not the injectors' own log. Checked:

- lockstep: node ticks equal plant ticks; at every tick the frames the node took are those the
  plant published for that tick and the command the plant took is the one the node sent (no fault
  changed what either side computed);
- no frame a fault made (a corrupt, babbled, replayed, duplicated or stuck-counter one) was taken
  unless it is bit for bit its sender's own frame (a replayed or duplicated copy: counted apart);
  in real time, a babbled or replayed frame that passes the CRC inside the counter's window is
  taken (E2E cannot tell it from its sender's): each is counted, and must be exposed by the
  sender's next frame of its kind (refused as repeated or out of sequence);
- every NodeCommand the node acted on was a fresh one the ground sent; every replay refused;
- the receivers saw every frame the injectors put on the bus, in order;
- commands finite and within the torque limits; only legal lifecycle transitions; the log
  complete; the safe state (FAULT, zero torque) the budget's ticks after each dropout past it.

    .venv/bin/python tools/soak.py --ticks 1000000                  # lockstep (docs/supervisor.md)
    .venv/bin/python tools/soak.py --ticks 1000000 --realtime       # two processes at 1 kHz
"""
from __future__ import annotations

import array
import json
import pathlib
import random
import subprocess
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from firmware_sim.emulator.bus_plant import BusPlant, PlantEmulator, PlantSettings
from firmware_sim.emulator.fault_injection import (CLASS_OF_CODE, CORRUPTING, FaultClass, FaultInjectingBus, FaultPlan,
                                          WireLog)
from firmware_sim.leg.landing import COLUMNS
from firmware_sim.leg.scenario import load_scenario
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.node import ControllerNode, NodeSettings, run_lockstep, run_realtime
from lander_rt.protocol import e2e
from lander_rt.protocol.acceptance import Acceptance
from lander_rt.protocol.codec import STATE_FRAMES, Protocol, default_protocol
from lander_rt.protocol.commanding import REQUESTS, NodeCommander
from lander_rt.protocol.rejection import Rejection, RejectionCounts

LEGAL = {("INACTIVE", "ACTIVE"), ("ACTIVE", "FAULT"), ("INACTIVE", "FAULT"), ("FAULT", "INACTIVE"),
         ("ACTIVE", "INACTIVE")}
SOAK_FAULTS = tuple(f for f in FaultClass if f != FaultClass.FROZEN)
NODE_COMMAND_ID = default_protocol()["NodeCommand"].frame_id
LOCKSTEP_PEER_LIMIT_S = 10.0  # lockstep, on one virtual bus: a party silent this long has ended (a mutant's run)
TAKEN, COPY, IGNORED = 0, 254, 255  # an audit's verdicts besides the Rejection codes
# COPY: bit for bit a frame already taken, received after the receiver asked for it again (neither
# taken nor a rejection: Acceptance.expect_copy); a duplicate the injector made then is one of them,
# since nothing tells it from the copy asked for.
VERDICT_NAMES = {TAKEN: "taken", COPY: "copy_asked_for", IGNORED: "ignored"}
# The frames a receiver acts on (control): a forged one taken would change what is computed. The
# others are heartbeats a receiver only logs or answers (ControllerStatus, NodeChallenge, TickRequest):
# E2E's window lets a babbled one that passes the CRC through, and nothing is computed from it.
CONTROL = frozenset({*STATE_FRAMES, "TorqueCommand", "NodeCommand", "PlantStatus", "NavEstimate"})
TAU = slice(dict(COLUMNS)["tau_hip_nm"], dict(COLUMNS)["tau_knee_nm"] + 1)
DROPOUT_TICKS = (1, 2, 3, 5, 10, 30, 60)  # a sensor dropout's length: within the budget (3) and past it
# Who sends what, and who listens to what (lander.dbc's transmitters and receivers).
LISTENS = {"node": {"HipState", "KneeState", "FootForce", "NodeCommand", "PlantStatus", "NavEstimate"},
           "plant": {"TorqueCommand", "TickRequest", "ControllerStatus"},
           "ground": {"ControllerStatus", "NodeChallenge"}}
SENDS = {"node": {"TorqueCommand", "ControllerStatus", "NodeChallenge", "TickRequest"},
         "plant": {"HipState", "KneeState", "FootForce", "PlantStatus", "NavEstimate"},
         "ground": {"NodeCommand"}}


class Audit:
    """What one receiver did with each frame it received, in order: its ID, bytes, the receiver's tick
    and the verdict (TAKEN, or the Rejection it counted)."""

    def __init__(self):
        self.wire = WireLog()
        self.verdicts = array.array("B")
        self.ticks = array.array("q")

    def add(self, frame_id: int, data: bytes, verdict: int, tick: int) -> None:
        self.wire.add(frame_id, data, None)
        self.verdicts.append(verdict)
        self.ticks.append(tick)


def _verdict(rejected: RejectionCounts, before: int) -> int:
    return int(rejected.last) if rejected.total != before else TAKEN


class AuditedNode(ControllerNode):
    """The node, recording each frame's verdict, the state frames it took at each tick and the command it
    sent for each tick (lockstep)."""

    def __init__(self, *args, n_ticks: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.audit = Audit()
        self.took = np.zeros((n_ticks + 1, len(STATE_FRAMES), 8), np.uint8)   # lockstep: tick k's frames taken
        self.sent = np.zeros((n_ticks + 1, 8), np.uint8)                       # ... and its command
        self.acted_commands: list[bytes] = []                                  # NodeCommand frames acted on
        self._kind_index = {self.protocol[n].frame_id: i for i, n in enumerate(STATE_FRAMES)}

    def ingest(self, frame_id, data, tick, rx_wall_s=None, deadline_wall_s=None, bus=0):
        before, challenge, copies = self.report.rejected.total, self.challenge, self.links[bus].copies()
        name = super().ingest(frame_id, data, tick, rx_wall_s, deadline_wall_s, bus)
        verdict = COPY if self.links[bus].copies() != copies else _verdict(self.report.rejected, before)
        self.audit.add(frame_id, data, verdict, tick)
        if name is not None and self.lockstep and tick < len(self.took):
            self.took[tick, self._kind_index[frame_id]] = np.frombuffer(bytes(data).ljust(8, b"\0")[:8], np.uint8)
        if self.challenge != challenge:  # a NodeCommand acted on: the node drew a new challenge
            self.acted_commands.append(bytes(data))
        return name

    def command_frame(self, tau, bus=0, tick=None):
        frame = super().command_frame(tau, bus, tick)
        if tick is not None and tick < len(self.sent):
            self.sent[tick] = np.frombuffer(frame, np.uint8)
        return frame


class AuditedPlant(PlantEmulator):
    """The plant, recording each frame's verdict, the state frames it first published for each tick and
    the command it took for each tick; its sensors drop out as the soak draws (Valid = 0)."""

    def __init__(self, *args, dropouts: dict[int, tuple[int, int]], **kwargs):
        super().__init__(*args, **kwargs)
        self.audit = Audit()
        self.published_at = np.zeros((self.n_ticks + 1, len(STATE_FRAMES), 8), np.uint8)
        self.took = np.zeros((self.n_ticks + 1, 8), np.uint8)
        self._silent_until = [0] * len(STATE_FRAMES)
        self._dropouts = sorted(dropouts.items())  # (start tick, (input, ticks))
        self._next_dropout = 0

    def silent_inputs(self, tick: int) -> list[bool]:
        # (in real time a late wake-up steps several ticks and publishes the last: a dropout starts then)
        while self._next_dropout < len(self._dropouts) and self._dropouts[self._next_dropout][0] <= tick:
            start, (i, n) = self._dropouts[self._next_dropout]
            self._silent_until[i] = max(self._silent_until[i], start + n)
            self._next_dropout += 1
        scenario = super().silent_inputs(tick)
        return [s or tick < until for s, until in zip(scenario, self._silent_until)]

    def publish_state(self, lockstep: bool) -> None:
        super().publish_state(lockstep)
        k = self.report.ticks
        for i, (_, data) in enumerate(self.published[0]):
            self.published_at[k, i] = np.frombuffer(data, np.uint8)

    def lockstep_frame(self, frame, bus):
        before, k, copies = self.report.rejected.total, self.report.ticks, self._holds[bus].acceptance.copies
        taken = super().lockstep_frame(frame, bus)
        if taken:
            self.took[k] = np.frombuffer(bytes(frame.data).ljust(8, b"\0")[:8], np.uint8)
        self._record(frame, before, taken, self._holds[bus].acceptance.copies != copies)
        return taken

    def take_command(self, frame, bus=0):
        before, commands = self.report.rejected.total, self.report.commands
        is_command = super().take_command(frame, bus)
        self._record(frame, before, self.report.commands != commands)
        return is_command

    def _record(self, frame, before: int, taken: bool, copy: bool = False) -> None:
        """TAKEN: a command taken; COPY: the command again, asked for; else the reason counted; a frame
        neither taken nor refused (a valid ControllerStatus or TickRequest, a frame the plant does not
        listen to) is TAKEN only if it is not a command."""
        rejected = self.report.rejected.total != before
        verdict = COPY if copy else int(self.report.rejected.last) if rejected else (
            TAKEN if taken or frame.frame_id != self._command.frame_id else IGNORED)
        self.audit.add(frame.frame_id, frame.data, verdict, self.report.ticks)


class Ground:
    """The ground station: after a latched fault (ControllerStatus State 2), a reset then an arm, each
    with the node's newest challenge (NodeChallenge), each sent again until the node draws a new one.
    Hostile too, half the time: before its own reset it replays a reset and an arm it sent after an
    earlier fault (issue 21: a replayed pair cleared a latched fault and re-armed the node)."""

    def __init__(self, io, protocol: Protocol, seed: int = 0, retry_s: float = 0.02):
        self.io = io
        self.rejected = RejectionCounts()
        self.commander = NodeCommander(protocol, self.rejected)
        self._status = Acceptance(protocol["ControllerStatus"], self.rejected, {}, e2e.COUNTER_MODULO - 1)
        self._status_id = protocol["ControllerStatus"].frame_id
        self.audit = Audit()
        self.resets = 0
        self.hostile_replays = 0
        self.retry_s = retry_s
        self._rng = random.Random(seed + 11)
        self._queue: list[str] = []
        self._asked_with: int | None = None
        self._sent_at = 0.0
        self._recorded: list[bytes] = []  # the commands it sent after the last fault, to replay after the next

    def run(self, stop: threading.Event) -> None:
        while not stop.is_set():
            got = self.io.recv_any(0.01)
            if got is not None:
                _, frame = got
                before = self.rejected.total
                self.commander.hear(frame.frame_id, frame.data)
                if frame.frame_id == self._status_id:
                    values = self._status.accept(frame.data)
                    if values is not None and int(values[0]) == 2 and not self._queue:  # FAULT: reset, then arm
                        self._fault()
                self.audit.add(frame.frame_id, frame.data, _verdict(self.rejected, before), 0)
            self._command()

    def _fault(self) -> None:
        if self._recorded and self._rng.random() < 0.5:
            for frame in self._recorded:
                self.io.send_on(0, self.commander.command_id, frame)
                self.hostile_replays += 1
        self._recorded = []
        self._queue = ["reset", "arm"]
        self.resets += 1

    def _command(self) -> None:
        c = self.commander
        if not self._queue or c.challenge is None:
            return
        if self._asked_with is not None and c.challenge != self._asked_with:  # the node drew a new one: taken
            self._queue.pop(0)
            self._asked_with = None
            if not self._queue:
                return
        now = time.monotonic()
        if self._asked_with is None or now - self._sent_at > self.retry_s:
            frame = c.command(REQUESTS[self._queue[0]])
            self.io.send_on(0, c.command_id, frame)
            self._recorded.append(frame)
            self._asked_with, self._sent_at = c.challenge, now


# ---------------------------------------------------------------------- mutants
# Receivers broken on purpose, each as a bug would break it: a soak that passed one would not be strong
# enough (tests/hil/test_soak.py flies each and checks the soak fails).
def _mutant_acts_on_any_command():
    original = ControllerNode._node_command

    def acts(self, link, request, challenge):
        return original(self, link, request, self.challenge)  # as if every command carried the challenge
    return ControllerNode, "_node_command", acts


def _mutant_steps_on_every_command_frame():
    original = BusPlant.take_tick_command

    def steps(self, frame, bus):  # issue 21's rule: a tick per TorqueCommand frame, valid or not
        if frame.frame_id == self._command.frame_id:
            self._holds[bus].take_tick(frame.data, self.report.ticks)
            return True
        return original(self, frame, bus)
    return BusPlant, "take_tick_command", steps


def _mutant_accepts_repeated_counters():
    original = e2e.CounterCheck.accept

    def accepts(self, counter):
        reason = original(self, counter)
        return Rejection.NONE if reason == Rejection.REPEATED else reason
    return e2e.CounterCheck, "accept", accepts


MUTANTS = {"acts_on_any_command": _mutant_acts_on_any_command,
           "steps_on_every_command_frame": _mutant_steps_on_every_command_frame,
           "accepts_repeated_counters": _mutant_accepts_repeated_counters}


class mutated:
    """A mutant's patch for the block (None: none)."""

    def __init__(self, name: str | None):
        self.name = name

    def __enter__(self):
        if self.name is not None:
            self.owner, self.attr, patched = MUTANTS[self.name]()
            self.original = self.owner.__dict__[self.attr]
            setattr(self.owner, self.attr, patched)
        return self

    def __exit__(self, *exc):
        if self.name is not None:
            setattr(self.owner, self.attr, self.original)


def draw_dropouts(ticks: int, seed: int, per_tick: float) -> dict[int, tuple[int, int]]:
    """Sensor dropouts: start tick -> (input, length in ticks), seeded, after the node has armed."""
    rng = random.Random(seed + 7)
    out = {}
    for k in range(50, ticks):
        if rng.random() < per_tick:
            out[k] = (rng.randrange(len(STATE_FRAMES)), rng.choice(DROPOUT_TICKS))
    return out


@dataclass
class Run:
    """What a soak's audit reads: the parties' records, however they ran (threads or processes)."""

    lockstep: bool
    plant_log: np.ndarray              # the plant's rows, its torques applied at each tick
    n_ticks: int
    node_ticks: int
    transitions: list                  # the node's (tick, lifecycle, fault)
    node_report: dict
    plant_report: dict
    audits: dict                       # receiver -> Audit
    wires: dict                        # sender -> WireLog (what its injector put on the bus)
    sends: dict                        # sender -> WireLog (what it sent, before the faults)
    injected: Counter                  # fault class -> faults its injectors logged
    acted_commands: list               # NodeCommand frames the node acted on
    ground_sent: set                   # the request and challenge of each NodeCommand the ground sent
    resets: int
    hostile_replays: int
    dropouts: dict
    budget: int
    torque_limit: float
    wall_s: float
    exchange: dict = field(default_factory=dict)  # lockstep: name -> (what one side took, what the other sent)


def soak(scenario: pathlib.Path, ticks: int, seed: int = 1, rate: float = 0.01, dropouts_per_tick: float = 5e-4,
         retransmit_s: float = 0.005, mutant: str | None = None) -> dict:
    """The lockstep soak on a scenario (its lander at rest after the landing for the rest of the run),
    node, plant and ground as threads on python-can's virtual bus; its figures and the invariants'
    verdicts (``ok``). ``mutant``: fly a receiver broken on purpose (MUTANTS)."""
    with mutated(mutant):
        return _soak(scenario, ticks, seed, rate, dropouts_per_tick, retransmit_s)


def _soak(scenario, ticks, seed, rate, dropouts_per_tick, retransmit_s) -> dict:
    sc = load_scenario(scenario).with_overrides(duration_s=ticks * 1e-3)
    p = default_protocol()
    channel = f"soak-{seed}-{time.monotonic_ns()}"
    buses = {name: _injected(canbus.open_bus("virtual", channel), p, name, seed, rate, lockstep=True)
             for name in ("plant", "node", "ground")}
    dropouts = draw_dropouts(ticks, seed, dropouts_per_tick)
    node = AuditedNode(Controller(sc.lander, sc.gains), p, NodeSettings(peer_limit_s=LOCKSTEP_PEER_LIMIT_S,
                                                                        retransmit_s=retransmit_s),
                       armed=True, n_ticks=ticks)
    plant = AuditedPlant(sc, canbus.frame_io(buses["plant"]), p, PlantSettings(peer_limit_s=LOCKSTEP_PEER_LIMIT_S),
                         dropouts=dropouts)
    ground = Ground(canbus.frame_io(buses["ground"]), p, seed)
    done = threading.Event()
    t0 = time.perf_counter()
    try:
        threads = [threading.Thread(target=run_lockstep, args=(node, canbus.frame_io(buses["node"]), plant.n_ticks + 1),
                                    daemon=True), threading.Thread(target=ground.run, args=(done,), daemon=True)]
        for th in threads:
            th.start()
        plant.run_lockstep(stop=lambda: not threads[0].is_alive())  # a node that ended early (out of step) ends it
        threads[0].join(60)
        done.set()
        threads[1].join(10)
    finally:
        for bus in buses.values():
            bus.shutdown()
    n = plant.report.ticks
    run = Run(True, plant.log[:n], plant.n_ticks, node.report.ticks, node.report.transitions, node.report.as_dict(),
              plant.report.as_dict(), {"node": node.audit, "plant": plant.audit, "ground": ground.audit},
              {name: bus.wire for name, bus in buses.items()}, {name: bus.sends for name, bus in buses.items()},
              _injected_counts(buses.values()), node.acted_commands, _ground_sends(buses["ground"]), ground.resets,
              ground.hostile_replays, dropouts,
              sc.lander.supervisor.stale_budget_ticks,
              max(sc.lander.torque_limits.hip_nm, sc.lander.torque_limits.knee_nm), time.perf_counter() - t0,
              {"state frames": (node.took[:n], plant.published_at[:n]), "commands": (plant.took[:n], node.sent[:n])})
    return figures(p, run)


def _injected(bus, protocol: Protocol, name: str, seed: int, rate: float, lockstep: bool) -> FaultInjectingBus:
    """A party's bus behind its injector: every class but the frozen peer on every ID it sends. The ground
    sends few frames: its faults are ten times as likely, so that its commands are hit too."""
    plan = FaultPlan(rate=min(1.0, rate * (10 if name == "ground" else 1)), classes=SOAK_FAULTS, delay_s=0.002,
                     silence_frames=(1, 2, 3, 10))
    return FaultInjectingBus(bus, protocol, plan, seed=seed + ("plant", "node", "ground").index(name),
                             lockstep=lockstep, record_wire=True)


def _injected_counts(buses) -> Counter:
    return Counter(e.fault.value for bus in buses for e in bus.log if e.length)


def _ground_sends(bus: FaultInjectingBus) -> set:
    """The request and challenge (bytes 2..7) of every NodeCommand the ground sent itself (its hostile
    replays are copies of earlier ones)."""
    return {bus.sends.frame(i)[2:] for i in range(len(bus.sends)) if bus.sends.ids[i] == NODE_COMMAND_ID}


# ---------------------------------------------------------------------- the audit
def join(protocol: Protocol, sender: str, receiver: str, wire: WireLog, sends: WireLog, audit: Audit,
         exact: bool = True) -> dict:
    """The frames ``sender``'s injector put on the bus that ``receiver`` listens to, joined in order with
    the receiver's verdicts: {"complete": bool, "frames": n, "sent": n, "by_fault": {fault: {verdict: n}},
    "taken_made": [(fault, frame name, index)], "taken_copies": n}. ``exact``: the receiver's frames are
    the first of the sender's, in order (the virtual bus); else a subsequence of them (a bus that may lose
    frames in transport: UDP), matched in order."""
    names = {m.frame_id: m.name for m in protocol.messages.values()}
    wanted = {protocol[n].frame_id for n in SENDS[sender] & LISTENS[receiver]}
    sent = [i for i in range(len(wire)) if wire.ids[i] in wanted]
    got = [j for j in range(len(audit.wire)) if audit.wire.ids[j] in wanted]
    if exact:
        pairs = list(zip(sent, got))
        complete = len(got) <= len(sent) and all(wire.frame(i) == audit.wire.frame(j) for i, j in pairs)
    else:
        pairs, k = [], 0
        for j in got:
            while k < len(sent) and not (wire.ids[sent[k]] == audit.wire.ids[j]
                                         and wire.frame(sent[k]) == audit.wire.frame(j)):
                k += 1
            if k == len(sent):
                break
            pairs.append((sent[k], j))
            k += 1
        complete = len(pairs) == len(got)
    by_fault: dict[str, Counter] = {}
    made_taken, copies = [], 0
    for n, (i, j) in enumerate(pairs):
        fault = CLASS_OF_CODE.get(wire.faults[i])
        verdict = audit.verdicts[j]
        key = fault.value if fault else "none"
        by_fault.setdefault(key, Counter())[VERDICT_NAMES.get(verdict) or Rejection(verdict).key] += 1
        if fault in CORRUPTING and verdict == TAKEN:  # (fault, frame, index, exposed, a copy of what was sent)
            name = names[wire.ids[i]]
            copy = _identity(name, wire.frame(i)) == _identity(name, sends.frame(wire.origins[i]))
            copies += copy
            made_taken.append((fault, names[wire.ids[i]], j, _exposed(wire, audit, pairs, n), copy))
    return {"complete": complete, "frames": len(pairs), "sent": len(sent),
            "by_fault": {k: dict(v) for k, v in sorted(by_fault.items())}, "taken_made": made_taken,
            "taken_copies": copies}


def _identity(name: str, data: bytes) -> bytes:
    """What a frame says, its E2E header (CRC, alive counter) aside: a copy of what its sender sent under
    another counter (a stuck counter) carries the sender's values; a NodeCommand is fresh by its
    challenge, not its counter."""
    return bytes((data[1] & 0xF0,)) + data[2:] if len(data) > 1 else data


def _exposed(wire: WireLog, audit: Audit, pairs: list, n: int) -> bool:
    """Whether the sender's next frame of its own with the same ID (after pair n) was refused as repeated
    or out of sequence: a forged frame the receiver took is exposed by it."""
    frame_id = wire.ids[pairs[n][0]]
    for i, j in pairs[n + 1:n + 2000]:
        if wire.ids[i] == frame_id and wire.faults[i] == 0 and audit.verdicts[j] != Rejection.LATE:
            return audit.verdicts[j] in (Rejection.REPEATED, Rejection.SEQUENCE)  # (late: not counter-checked)
    return False


def figures(protocol: Protocol, run: Run) -> dict:
    log = run.plant_log
    tau = log[:, TAU]
    pairs = [(a[1], b[1]) for a, b in zip(run.transitions, run.transitions[1:])]
    active = sum(nxt[0] - tick for (tick, state, _), nxt in
                 zip(run.transitions, run.transitions[1:] + [(run.node_ticks, None, None)]) if state == "ACTIVE")
    joins = {f"{s}->{r}": join(protocol, s, r, run.wires[s], run.sends[s], run.audits[r], exact=run.lockstep)
             for s in ("plant", "node", "ground") for r in ("node", "plant", "ground")
             if s != r and SENDS[s] & LISTENS[r]}
    made = [(k, *entry) for k, j in joins.items() for entry in j["taken_made"]]
    # Taken although a fault made it: a copy of what its sender sent (the same bytes; a NodeCommand, fresh
    # by its challenge, whatever its counter) carries what the sender meant; in real time E2E must still
    # refuse a duplicate (the same counter again), and a babbled or replayed frame inside its counter's
    # window cannot be told apart: the sender's next frame must expose it.
    if run.lockstep:
        allowed = lambda m: m[5]  # noqa: E731
    else:
        allowed = lambda m: (m[5] and m[1] != FaultClass.DUPLICATE) or (  # noqa: E731
            m[1] in (FaultClass.BABBLE, FaultClass.REPLAY) and m[4])
    made_taken = [m for m in made if m[2] in CONTROL and not m[5]]
    heartbeats = [m for m in made if m[2] not in CONTROL]
    unexposed = [m for m in made if m[2] in CONTROL and not allowed(m)]
    safe = _ticks_to_safe_state(run.dropouts, tau, run.budget)
    invariants = {
        "commands_finite_and_limited": bool(np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= run.torque_limit)),
        "receivers_saw_every_frame_in_order": all(j["complete"] for j in joins.values()),
        "no_frame_a_fault_made_was_acted_on": not unexposed,
        # a replay of a command acted on would be acted on twice; one from another time carries a stale challenge
        "node_commands_acted_on_once_each_a_ground_send": all(c[2:] in run.ground_sent for c in run.acted_commands)
        and len({c[2:] for c in run.acted_commands}) == len(run.acted_commands),
        "every_hostile_replay_refused": run.node_report["refused_commands"] >= run.hostile_replays,
        "legal_transitions_only": all(pair in LEGAL for pair in pairs),
        "log_complete": len(log) == run.n_ticks and bool(np.all(np.diff(log[:, 0]) > 0)),
        "safe_state_reached_after_every_dropout_past_the_budget": all(s is not None for s in safe),
    }
    if run.lockstep:
        invariants["node_ticks_equal_plant_ticks"] = run.node_ticks == len(log)
        invariants["safe_state_within_the_budget"] = all(s is not None and s <= run.budget for s in safe)
        for name, (took, sent) in run.exchange.items():
            invariants[f"every_tick_what_was_taken_was_sent: {name}"] = bool(np.array_equal(took, sent))
    reached = [s for s in safe if s is not None]
    return {
        "mode": "lockstep" if run.lockstep else "realtime",
        "ticks": len(log), "node_ticks": int(run.node_ticks), "ticks_active": int(active),
        "wall_s": run.wall_s, "resets": run.resets, "hostile_replays": run.hostile_replays,
        "dropouts": len(run.dropouts), "faults_injected": dict(sorted(run.injected.items())),
        "detected_by_receivers": {k: j["by_fault"] for k, j in joins.items()},
        "frames_audited": {k: j["frames"] for k, j in joins.items()},
        "frames_not_received": {k: j["sent"] - j["frames"] for k, j in joins.items() if not run.lockstep},
        "forged_taken": len(made_taken), "forged_taken_unexposed": len(unexposed),
        "forged_heartbeats_taken": dict(Counter(m[2] for m in heartbeats)),
        "copies_taken": sum(j["taken_copies"] for j in joins.values()),
        "node_rejected": run.node_report["rejected_by_reason"], "plant_rejected": run.plant_report["rejected_by_reason"],
        "asked": run.node_report["asked"], "retransmitted": run.node_report["retransmitted"],
        "republished": run.plant_report.get("republished", 0), "refused_commands": run.node_report["refused_commands"],
        "latched": dict(Counter(f for _, s, f in run.transitions if s == "FAULT")),
        "ticks_to_zero_torque_after_a_dropout_past_the_budget": _percentiles(reached),
        "invariants": invariants, "ok": all(invariants.values()),
    }


SAFE_STATE_HORIZON = 100  # ticks after a dropout's start within which the plant must apply zero torque


def _ticks_to_safe_state(dropouts: dict[int, tuple[int, int]], tau: np.ndarray, budget: int) -> list[int | None]:
    """For each dropout longer than the budget that began with torque applied: the plant's ticks from its
    first silent tick to the first tick it applied zero torque (the node's FAULT, latched; None: not within
    SAFE_STATE_HORIZON)."""
    out: list[int | None] = []
    for start, (_, n) in sorted(dropouts.items()):
        if n > budget and 0 < start < len(tau) and np.any(tau[start - 1] != 0.0):
            zero = np.flatnonzero(np.all(tau[start:start + SAFE_STATE_HORIZON] == 0.0, axis=1))
            out.append(int(zero[0]) if zero.size else None)
    return out


def _percentiles(ticks: list[int]) -> dict:
    if not ticks:
        return {"n": 0}
    return {"n": len(ticks), "p50": float(np.percentile(ticks, 50)), "p99": float(np.percentile(ticks, 99)),
            "max": int(max(ticks))}


# ---------------------------------------------------------------------- real time: two processes
def soak_realtime(scenario: pathlib.Path, ticks: int, seed: int = 1, rate: float = 0.01,
                  dropouts_per_tick: float = 5e-4, workdir: pathlib.Path | None = None,
                  mutant: str | None = None) -> dict:
    """The soak in real time: node and plant as two processes at 1 kHz on udp_multicast (each its own
    interpreter, SCHED_FIFO where granted), the ground in this one; then the same audit (without the
    lockstep's tick-by-tick exchange: in real time the node flies on the newest frames)."""
    import tempfile

    from lander_rt.bus import free_udp_base_port

    workdir = pathlib.Path(workdir or tempfile.mkdtemp(prefix="lrt-soak-"))
    workdir.mkdir(parents=True, exist_ok=True)
    port, group = free_udp_base_port(1), "239.74.163.31"
    common = ["--scenario", str(scenario), "--ticks", str(ticks), "--seed", str(seed), "--rate", repr(rate),
              "--dropouts", repr(dropouts_per_tick), "--group", group, "--port", str(port), "--out", str(workdir),
              *(["--mutant", mutant] if mutant else [])]
    p = default_protocol()
    t0 = time.perf_counter()
    node = subprocess.Popen([sys.executable, "-P", "-m", "firmware_sim.emulator.soak", "--role", "node", *common],
                            stdout=subprocess.PIPE, text=True)
    try:
        if "ready" not in (node.stdout.readline() or ""):
            raise RuntimeError(f"the soak's node did not start (exit {node.wait()})")
        ground_bus = _injected(canbus.open_bus("udp_multicast", group, port=port), p, "ground", seed, rate,
                               lockstep=False)
        ground = Ground(canbus.frame_io(ground_bus), p, seed)
        done = threading.Event()
        th = threading.Thread(target=ground.run, args=(done,), daemon=True)
        th.start()
        plant = subprocess.run([sys.executable, "-P", "-m", "firmware_sim.emulator.soak", "--role", "plant", *common],
                               timeout=None)
        if plant.returncode != 0:
            raise RuntimeError(f"the soak's plant failed (exit {plant.returncode})")
        if node.wait(timeout=120) != 0:
            raise RuntimeError(f"the soak's node failed (exit {node.returncode})")
        done.set()
        th.join(10)
        ground_bus.shutdown()
    finally:
        if node.poll() is None:
            node.kill()
    sc = load_scenario(scenario)
    nd, pl = _load(workdir / "node"), _load(workdir / "plant")
    run = Run(False, pl["log"], ticks, nd["report"]["ticks"], [tuple(t) for t in nd["report"]["transitions"]],
              nd["report"], pl["report"], {"node": nd["audit"], "plant": pl["audit"], "ground": ground.audit},
              {"node": nd["wire"], "plant": pl["wire"], "ground": ground_bus.wire},
              {"node": nd["sends"], "plant": pl["sends"], "ground": ground_bus.sends},
              nd["injected"] + pl["injected"] + _injected_counts([ground_bus]), nd["acted"],
              _ground_sends(ground_bus), ground.resets, ground.hostile_replays,
              {int(k): tuple(v) for k, v in pl["dropouts"].items()}, sc.lander.supervisor.stale_budget_ticks,
              max(sc.lander.torque_limits.hip_nm, sc.lander.torque_limits.knee_nm), time.perf_counter() - t0)
    return figures(p, run)


def _role(args) -> int:
    """One party of the real-time soak in this process: run, then write its records under args.out."""
    from lander_rt.loop import request_realtime

    sc = load_scenario(args.scenario).with_overrides(duration_s=args.ticks * 1e-3)
    p = default_protocol()
    bus = _injected(canbus.open_bus("udp_multicast", args.group, port=args.port), p, args.role, args.seed, args.rate,
                    lockstep=False)
    request_realtime()
    with mutated(args.mutant):
        return _party(args, sc, p, bus)


def _party(args, sc, p, bus) -> int:
    try:
        if args.role == "node":
            node = AuditedNode(Controller(sc.lander, sc.gains), p, NodeSettings(peer_limit_s=60.0, watchdog_s=0.5),
                               armed=True, n_ticks=0)
            print("ready", flush=True)
            run_realtime(node, canbus.frame_io(bus))
            _save(args.out / "node", node.audit, bus, node.report.as_dict(), acted=node.acted_commands)
        else:
            dropouts = draw_dropouts(args.ticks, args.seed, args.dropouts)
            plant = AuditedPlant(sc, canbus.frame_io(bus), p, PlantSettings(peer_limit_s=60.0), dropouts=dropouts)
            plant.run_realtime()
            _save(args.out / "plant", plant.audit, bus, plant.report.as_dict(), log=plant.log[:plant.report.ticks],
                  dropouts={str(k): list(v) for k, v in dropouts.items()})
    finally:
        bus.shutdown()
    return 0


def _wire_arrays(prefix: str, wire: WireLog) -> dict:
    return {f"{prefix}_ids": np.frombuffer(wire.ids, np.uint16), f"{prefix}_len": np.frombuffer(wire.lengths, np.uint8),
            f"{prefix}_data": np.frombuffer(bytes(wire.data), np.uint8),
            f"{prefix}_faults": np.frombuffer(wire.faults, np.uint8), f"{prefix}_origins": np.frombuffer(wire.origins, np.int64)}


def _wire_from(z, prefix: str) -> WireLog:
    wire = WireLog()
    for attr, key in (("ids", "ids"), ("lengths", "len"), ("faults", "faults"), ("origins", "origins")):
        getattr(wire, attr).frombytes(z[f"{prefix}_{key}"].tobytes())
    wire.data += z[f"{prefix}_data"].tobytes()
    return wire


def _save(stem: pathlib.Path, audit: Audit, bus: FaultInjectingBus, report: dict, log=None, acted=(), dropouts=None):
    arrays = {**_wire_arrays("a", audit.wire), **_wire_arrays("w", bus.wire), **_wire_arrays("s", bus.sends),
              "a_verdicts": np.frombuffer(audit.verdicts, np.uint8), "a_ticks": np.frombuffer(audit.ticks, np.int64)}
    if log is not None:
        arrays["log"] = log
    np.savez(stem.with_suffix(".npz"), **arrays)
    stem.with_suffix(".json").write_text(json.dumps({
        "report": report, "injected": _injected_counts([bus]), "acted": [c.hex() for c in acted],
        "dropouts": dropouts or {}}, default=str))


def _load(stem: pathlib.Path) -> dict:
    z = np.load(stem.with_suffix(".npz"))
    meta = json.loads(stem.with_suffix(".json").read_text())
    audit = Audit()
    audit.wire = _wire_from(z, "a")
    audit.verdicts.frombytes(z["a_verdicts"].tobytes())
    audit.ticks.frombytes(z["a_ticks"].tobytes())
    return {"audit": audit, "wire": _wire_from(z, "w"), "sends": _wire_from(z, "s"), "report": meta["report"],
            "injected": Counter(meta["injected"]), "acted": [bytes.fromhex(c) for c in meta["acted"]],
            "dropouts": meta["dropouts"], "log": z["log"] if "log" in z else None}


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description="one party of the real-time soak (firmware_sim.emulator.soak.soak_realtime)")
    ap.add_argument("--role", choices=("node", "plant"), required=True)
    ap.add_argument("--scenario", type=pathlib.Path, required=True)
    ap.add_argument("--ticks", type=int, required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--rate", type=float, required=True)
    ap.add_argument("--dropouts", type=float, required=True)
    ap.add_argument("--group", required=True)
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--out", type=pathlib.Path, required=True)
    ap.add_argument("--mutant", choices=sorted(MUTANTS), default=None)
    return _role(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
