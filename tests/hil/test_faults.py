"""Every fault class of the injector, each with what must happen, on the virtual bus; one smoke
test on udp_multicast here and one on vcan0 in the VM.

Lockstep (node and plant as threads, the injector between the plant and the bus, or between the
node and the bus): the closing rule (the tick key, lander_rt/node.py ``run_lockstep``) makes every
fault cost only wall-clock time. Whatever the fault, whichever frame it hits, the trajectory and
the node's lifecycle are bit-identical to the clean run, one plant tick per node tick; a corrupt
or extra frame is counted under its reason, a frame withheld is asked for again (TickRequest) and
comes. Real time: a withheld frame is lost in sequence, a silence past the budget latches
STALE_INPUT, a frozen plant PEER_TIMEOUT, and after a gap beyond the counter's budget the second
valid frame is taken again (the resynchronisation).
"""
from __future__ import annotations

import itertools
import pathlib
import threading
import time

import numpy as np
import pytest

from firmware_sim.emulator.bus_plant import PlantEmulator, PlantSettings
from firmware_sim.emulator.fault_injection import FaultClass, FaultInjectingBus, FaultPlan
from firmware_sim.leg.scenario import load_scenario
from harness import PEER_LIMIT_S, WAIT_S, run_realtime_pair
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.node import ControllerNode, NodeSettings, run_lockstep
from lander_rt.protocol import e2e
from lander_rt.protocol.codec import STATE_FRAMES, FrameError, default_protocol
from lander_rt.protocol.rejection import Rejection

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
_channels = itertools.count()
TICK = 100                  # the faults hit this tick's frames
BUDGET = 3                  # the lander's supervisor.stale_budget_ticks
HIP, KNEE, FOOT = 3 * TICK, 3 * TICK + 1, 3 * TICK + 2  # their indices among the plant's state frames
FAST = NodeSettings(peer_limit_s=PEER_LIMIT_S, retransmit_s=0.005)


def scenario(duration_s: float = 0.3):
    return load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=duration_s)


def lockstep(sc, plant_plan: FaultPlan | None = None, node_plan: FaultPlan | None = None, interface="virtual",
             channel=None, settings: NodeSettings = FAST, plant_class=PlantEmulator, plant_io=None, node_io=None):
    """A lockstep run, node and plant as threads; the injectors wrap the plant's or the node's bus,
    ``plant_io`` and ``node_io`` (FrameIO -> FrameIO) their FrameIO."""
    channel = channel or f"faults-{next(_channels)}"
    p = default_protocol()
    plant_bus, node_bus = canbus.open_bus(interface, channel), canbus.open_bus(interface, channel)
    injectors = {}
    if plant_plan is not None:
        plant_bus = injectors["plant"] = FaultInjectingBus(plant_bus, p, plant_plan, seed=1)
    if node_plan is not None:
        node_bus = injectors["node"] = FaultInjectingBus(node_bus, p, node_plan, seed=2)
    try:
        node = ControllerNode(Controller(sc.lander, sc.gains), p, settings, armed=True)
        wrap_plant, wrap_node = plant_io or (lambda io: io), node_io or (lambda io: io)
        plant = plant_class(sc, wrap_plant(canbus.frame_io(plant_bus)), p, PlantSettings(peer_limit_s=PEER_LIMIT_S))
        th = threading.Thread(target=run_lockstep, args=(node, wrap_node(canbus.frame_io(node_bus)), plant.n_ticks + 1),
                              daemon=True)
        th.start()
        plant.run_lockstep()
        th.join(WAIT_S)
        assert not th.is_alive()
    finally:
        plant_bus.shutdown()
        node_bus.shutdown()
    return node, plant, injectors


def states(plan_schedule: dict[int, FaultClass], **kw) -> FaultPlan:
    return FaultPlan(targets=STATE_FRAMES, schedule=plan_schedule, **kw)


def commands(schedule: dict[int, FaultClass], **kw) -> FaultPlan:
    return FaultPlan(targets=("TorqueCommand",), schedule=schedule, **kw)


@pytest.fixture(scope="module")
def clean():
    node, plant, _ = lockstep(scenario())
    # (On a loaded machine a tick can take longer than retransmit_s even here: the node then asks,
    # and the copies it gets are its answer, ``copies``, not rejections.)
    assert node.report.transitions[-1][1] == "ACTIVE" and node.report.ended_by == "end_of_run"
    assert plant.report.node_said_ended  # its TickRequest Ended: the plant stopped answering at once
    assert node.report.rejected.by_reason() == {} and plant.report.rejected.by_reason() == {}
    return node, plant


def same_run(clean, node, plant) -> None:
    """Bit for bit the clean run: every row the plant logged, the node's lifecycle, one plant tick per node tick."""
    np.testing.assert_array_equal(plant.log, clean[1].log)
    assert node.report.transitions == clean[0].report.transitions
    assert node.report.ticks == clean[0].report.ticks and plant.report.ticks == clean[1].report.ticks
    assert node.report.ended_by == "end_of_run" and plant.report.ended_by == "end"


# What the node counts for the frame a fault puts on the bus in lockstep, where it is certain (the
# injector seals a stuck counter's frame with a valid CRC but without the tick's epoch, which it
# does not know: crc; the copies the node then asks for are answers, not rejections).
STATE_COUNTS = {FaultClass.FLIP1: "crc", FaultClass.FLIP2: "crc", FaultClass.WRONG_LENGTH: "length",
                FaultClass.STUCK_COUNTER: "crc", FaultClass.DUPLICATE: "repeated"}


@pytest.mark.parametrize("fault", [f for f in FaultClass if f != FaultClass.FROZEN])
@pytest.mark.parametrize("index", [HIP, KNEE, FOOT], ids=["hip", "knee", "foot_force"])
def test_any_fault_on_any_state_frame_changes_nothing_that_is_computed(clean, fault, index):
    node, plant, inj = lockstep(scenario(), states({index: fault}, delay_s=0.05, silence_frames=7))
    assert [(e.index, e.fault) for e in inj["plant"].log if e.length] == [(index, fault)]
    same_run(clean, node, plant)
    rejected = node.report.rejected.by_reason()
    if fault in STATE_COUNTS:
        assert rejected.get(STATE_COUNTS[fault], 0) >= 1, rejected
    if fault in (FaultClass.DROP, FaultClass.SILENCE, FaultClass.FLIP1, FaultClass.WRONG_LENGTH,
                 FaultClass.STUCK_COUNTER):
        assert node.report.asked >= 1  # the tick's frame did not come (or not whole): asked for again
    if fault == FaultClass.BABBLE:
        assert node.report.rejected.total >= 10  # every babbled frame counted, none taken


@pytest.mark.parametrize("fault", [f for f in FaultClass if f != FaultClass.FROZEN])
def test_any_fault_on_a_command_changes_nothing_that_is_computed(clean, fault):
    node, plant, inj = lockstep(scenario(), node_plan=commands({TICK: fault}, delay_s=0.05, silence_frames=7))
    assert [(e.index, e.fault) for e in inj["node"].log if e.length] == [(TICK, fault)]
    same_run(clean, node, plant)
    if fault in (FaultClass.DROP, FaultClass.SILENCE, FaultClass.FLIP1, FaultClass.WRONG_LENGTH,
                 FaultClass.STUCK_COUNTER):
        # The plant never took the command: the node asked, the plant said its tick, the node sent it again.
        assert node.report.asked >= 1 and node.report.retransmitted >= 1
    if fault in (FaultClass.DUPLICATE, FaultClass.BABBLE, FaultClass.REPLAY):
        assert plant.report.rejected.total >= (10 if fault == FaultClass.BABBLE else 1)


@pytest.mark.parametrize("name, plant_plan, node_plan", [
    # issue 21's cases: a node sending each command twice; ten babbled frames after each command
    # (not redrawn: one in 256 passes the CRC); a bad-CRC set of state frames ahead of each burst
    ("every command twice", None, commands({}, rate=1.0, classes=(FaultClass.DUPLICATE,))),
    ("babble after every command", None, commands({}, rate=1.0, classes=(FaultClass.BABBLE,))),
    ("babble after every state frame", FaultPlan(rate=1.0, classes=(FaultClass.BABBLE,)), None),
    ("a replay after every frame", FaultPlan(rate=1.0, classes=(FaultClass.REPLAY,)),
     FaultPlan(rate=1.0, classes=(FaultClass.REPLAY,))),
    ("a reorder of every state frame", FaultPlan(targets=STATE_FRAMES, rate=1.0, classes=(FaultClass.REORDER,)), None),
    ("every class on every ID, both ways, 20 %", FaultPlan(rate=0.2, delay_s=0.002),
     FaultPlan(rate=0.2, delay_s=0.002)),
])
def test_a_storm_on_the_bus_changes_nothing_that_is_computed(clean, name, plant_plan, node_plan):
    node, plant, _ = lockstep(scenario(), plant_plan, node_plan)
    same_run(clean, node, plant)  # (a babbled frame with a taken tick's key is `conflicting`, refused)


def test_a_bad_crc_set_ahead_of_each_burst_is_counted_and_answered_once(clean):
    """A bad-CRC copy of every state frame ahead of it (the old rule answered such a set as a tick's)."""
    class BadAhead:
        def __init__(self, io):
            self.io = io

        def send_on(self, bus, frame_id, data):
            if frame_id in ids:
                self.io.send_on(bus, frame_id, bytes((data[0] ^ 0xFF,)) + data[1:])
            self.io.send_on(bus, frame_id, data)

        def recv_any(self, timeout):
            return self.io.recv_any(timeout)

    ids = {default_protocol()[n].frame_id for n in STATE_FRAMES}
    node, plant, _ = lockstep(scenario(), plant_io=BadAhead)
    same_run(clean, node, plant)
    assert node.report.rejected.by_reason()["crc"] >= 3 * plant.report.ticks
    assert node.report.commands_sent == node.report.ticks  # one command per tick, not two


class LosesFrames:
    """A FrameIO that loses the first ``n`` frames it is given to send that ``lost(frame_id, data)`` picks."""

    def __init__(self, io, n: int, lost):
        self.io, self.n, self.lost, self.dropped = io, n, lost, 0

    def send_on(self, bus, frame_id, data):
        if self.dropped < self.n and self.lost(frame_id, data):
            self.dropped += 1
            return
        self.io.send_on(bus, frame_id, data)

    def recv_any(self, timeout):
        return self.io.recv_any(timeout)


def _says(name: str, signal: str):
    codec = default_protocol()[name]
    index = [s.name for s in codec.signals].index(signal)
    return lambda frame_id, data: frame_id == codec.frame_id and bool(codec.decode(data)[1][index])


@pytest.mark.parametrize("side, n, said_ended", [
    ("plant", 4, True),   # both EndOfRun frames and the two that answer the node's first ask
    ("node", 2, False),   # the node's two TickRequest Ended: the plant stops after LINGER_S of quiet
], ids=["EndOfRun lost twice", "the node's Ended lost"])
def test_the_end_of_a_run_survives_its_frames_lost(clean, side, n, said_ended):
    """The run's end is a handshake: the plant's EndOfRun (two in a row end the node), the node's
    TickRequest Ended (the plant may stop answering). A lost EndOfRun is asked for; a lost Ended costs
    the plant its quiet time, nothing else. (A 20 % storm ended in PEER_TIMEOUT when the plant stopped
    answering 0.1 s after its EndOfRun: the node's asks were then 0.2 s apart; here they are 50, 100,
    200 ms apart, the node's default.)"""
    losing = {}

    def loses(name, signal):
        return lambda io: losing.setdefault("io", LosesFrames(io, n, _says(name, signal)))

    wrap = loses("PlantStatus", "EndOfRun") if side == "plant" else loses("TickRequest", "Ended")
    node, plant, _ = lockstep(scenario(), settings=NodeSettings(peer_limit_s=PEER_LIMIT_S),
                              **{f"{side}_io": wrap})
    lost = losing["io"]
    assert lost.dropped == n
    same_run(clean, node, plant)
    assert plant.report.node_said_ended is said_ended
    if side == "plant":
        assert node.report.asked >= 2  # asked, the answer lost, asked again


def test_a_babbled_frame_with_the_next_ticks_key_after_the_answer_is_refused_as_order(clean):
    """The one way babble got past the tick key (seen once in 7 CI runs of the babble storm): a babbled
    FootForce trailing tick k's, reaching the node after its answer, that carries tick k + 1's key and
    a valid CRC by chance (1 in 256 x 15). Forged here on every tick, ahead of the tick's HipState: the
    node takes a tick's kinds in the order the plant sends them, so it is refused as ``order``."""
    p = default_protocol()
    hip, force = p["HipState"], p["FootForce"]

    class ForcesAhead:
        def __init__(self, io):
            self.io, self.tick, self.forged, self.first = io, 0, 0, 0

        def send_on(self, bus, frame_id, data):
            if frame_id == hip.frame_id:
                again = self.forged > 0 and self.of_tick(data, self.tick)  # the tick sent again: asked for
                self.tick = self.tick if again else next(t for t in (self.tick, self.tick + 1) if self.of_tick(data, t))
                forged = force.encode((1234.0, -56.0, 1), self.tick, e2e.tick_epoch(self.tick))
                self.io.send_on(bus, force.frame_id, forged)
                self.forged += 1
                self.first += not again
            self.io.send_on(bus, frame_id, data)

        def recv_any(self, timeout):
            return self.io.recv_any(timeout)

        @staticmethod
        def of_tick(data, tick):
            try:
                return hip.decode(data, e2e.tick_epoch(tick))[0] == tick % e2e.COUNTER_MODULO
            except FrameError:
                return False

    made = {}
    node, plant, _ = lockstep(scenario(), plant_io=lambda io: made.setdefault("io", ForcesAhead(io)))
    same_run(clean, node, plant)
    # Each tick's first forged frame is refused as order; one forged again with a tick the node asked
    # for once more (a loaded machine's timeout) may reach it after it took that tick's FootForce, and
    # is refused as conflicting or repeated, not order (3 loaded runs: 300 order each, and 16, 2, 14
    # forged again, refused so).
    order = node.report.rejected.of_reason(Rejection.ORDER).get("FootForce:order", 0)
    assert made["io"].first <= order <= made["io"].forged
    if made["io"].forged == made["io"].first:
        assert node.report.rejected.of_reason(Rejection.ORDER) == {"FootForce:order": made["io"].forged}


def test_a_slow_first_command_changes_nothing(clean):
    """The plant publishes its first tick once, when the node says it is here; a node whose first
    command is slow gets no second copy of that tick to take for a new one."""
    node, plant, inj = lockstep(scenario(), node_plan=commands({0: FaultClass.DELAY}, delay_s=0.8))
    assert [e.fault for e in inj["node"].log] == [FaultClass.DELAY]
    same_run(clean, node, plant)


class SlowPlant(PlantEmulator):
    """A plant that takes 30 ms over every 7th tick (a loaded host, the emulated VM): six times the
    node's retransmit_s."""

    def step(self):
        if self.report.ticks % 7 == 3:
            time.sleep(0.03)
        return super().step()


def test_a_slow_plant_is_asked_again_and_its_copies_are_answers_not_rejections(clean):
    """The node asks a slow plant for the tick's frames (TickRequest, with backoff); the plant sends
    them, then again for each ask: the copies are counted as copies, one per ask at most, and a
    clean run's counts stay clean (CI saw 4 'repeated' per frame on a tripod in the VM)."""
    node, plant, _ = lockstep(scenario(), plant_class=SlowPlant)
    same_run(clean, node, plant)
    assert node.report.asked >= 40 and 0 < node.report.copies <= 3 * node.report.asked
    assert node.report.rejected.by_reason() == {} and plant.report.rejected.by_reason() == {}
    assert node.report.as_dict()["copies"] == node.report.copies and plant.report.copies == 0


def test_a_silent_plant_in_lockstep_is_a_dead_peer():
    """Frozen after tick 100: the node asks, hears nothing, and latches PEER_TIMEOUT at its peer limit."""
    settings = NodeSettings(peer_limit_s=0.5, watchdog_s=0.5, retransmit_s=0.005)
    node, plant, inj = lockstep(scenario(), states({HIP: FaultClass.FROZEN}), settings=settings)
    assert node.report.transitions[-1][1:] == ("FAULT", "PEER_TIMEOUT") and node.report.ended_by == "peer_limit"
    assert node.report.asked >= 5  # asked again and again, each time after a longer wait
    assert node.report.ticks == TICK + 1  # the tick it waited for, answered with zero torque


def realtime(sc, plant_plan: FaultPlan, settings: NodeSettings):
    return run_realtime_pair(sc, settings, lambda bus: FaultInjectingBus(bus, default_protocol(), plant_plan, seed=3,
                                                                         lockstep=False))


@pytest.mark.realtime
def test_real_time_withheld_silent_and_frozen_plants():
    """Real time (no asking again): a dropped frame is lost in sequence, not rejected; 150 frames
    (50 ms) of silence latch STALE_INPUT; a frozen plant PEER_TIMEOUT."""
    relaxed = NodeSettings(stale_budget_ticks=10, watchdog_s=0.5)  # two 1 kHz loops share this interpreter
    node, _, inj = realtime(scenario(1.0), states({600: FaultClass.DROP}), relaxed)
    # Index 600 is tick 200's HipState. The plant's alive counter counts ticks, so a tick it
    # caught up on a loaded machine is lost in sequence in all three kinds: HipState loses one more.
    assert [(e.frame, e.fault) for e in inj.log] == [("HipState", FaultClass.DROP)]
    lost = node.report.lost
    assert lost.get("HipState", 0) == lost.get("KneeState", 0) + 1, lost
    assert node.report.rejected.by_reason().get("crc", 0) == 0
    node, _, _ = realtime(scenario(1.0), states({600: FaultClass.SILENCE}, silence_frames=150), relaxed)
    assert ("FAULT", "STALE_INPUT") in [t[1:] for t in node.report.transitions]
    # Frozen: the inputs go stale after the budget; with a budget longer than the watchdog, the
    # watchdog speaks first.
    node, _, _ = realtime(scenario(1.0), states({600: FaultClass.FROZEN}), relaxed)
    assert node.report.transitions[-1][1:] == ("FAULT", "STALE_INPUT")
    node, _, _ = realtime(scenario(1.0), states({600: FaultClass.FROZEN}),
                          NodeSettings(stale_budget_ticks=13, watchdog_s=0.005))
    assert node.report.transitions[-1][1:] == ("FAULT", "PEER_TIMEOUT")


def test_smoke_on_udp_multicast(clean):
    """The injector on python-can's udp_multicast (two buses of one process on loopback)."""
    plan = states({HIP: FaultClass.FLIP2, KNEE + 30: FaultClass.DUPLICATE, HIP + 60: FaultClass.BABBLE,
                   HIP + 90: FaultClass.DROP})
    node, plant, inj = lockstep(scenario(), plan, interface="udp_multicast", channel="239.74.163.9")
    same_run(clean, node, plant)
    assert node.report.rejected.by_frame()["HipState:crc"] >= 1 and node.report.asked >= 2


@pytest.mark.vcan
def test_smoke_on_vcan_with_the_node_as_a_process(tmp_path):
    """On vcan0: the plant in this process behind the injector, the node as its own process."""
    import json

    from firmware_sim.leg.simulate import simulate
    from dbc_reference import dbc_quantized
    from firmware_sim.leg.landing import COLUMNS
    from harness import VcanTransport

    t = VcanTransport()
    try:
        sc = scenario(0.2)
        handle = t.start_node(sc, 10**6, tmp_path)
        p = default_protocol()
        plan = states({HIP: FaultClass.DROP, KNEE + 30: FaultClass.STUCK_COUNTER, KNEE + 60: FaultClass.BABBLE,
                       FOOT + 90: FaultClass.REPLAY})
        bus = FaultInjectingBus(canbus.open_bus("socketcan", t.channel), p, plan, seed=4)
        try:
            plant = PlantEmulator(sc, canbus.frame_io(bus), p, PlantSettings(peer_limit_s=PEER_LIMIT_S))
            plant.run_lockstep()
        finally:
            bus.shutdown()
        node = t.node_report(handle)
        assert node["ended_by"] == "end_of_run" and json.dumps(node["transitions"][-1]) == '[9, "ACTIVE", "NONE"]'
        assert node["asked"] >= 1 and sum(node["rejected"].values()) >= 11
        ref = simulate(dbc_quantized(sc)).series
        for name, col in COLUMNS:
            if name not in ("status", "lifecycle", "fault"):
                np.testing.assert_array_equal(plant.log[:, col], ref[name], err_msg=name)
    finally:
        t.close()
