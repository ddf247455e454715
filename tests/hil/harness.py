"""Transports for the HIL tests: the same test bodies on python-can's virtual bus (node and
plant as threads of one process) and on SocketCAN vcan0 (node and plant as two processes,
started with the ``lander-rt`` command line), as python-can's back2back tests do.

Inside the emulated VM (LRT_IN_VM=1) Python is many times slower: timeouts are longer.
"""
from __future__ import annotations

import itertools
import json
import os
import pathlib
import queue
import signal
import subprocess
import sys
import threading
import time

import numpy as np

from firmware_sim.emulator.bus_plant import PlantEmulator, PlantSettings
from firmware_sim.emulator.tripod import TripodPlantEmulator
from firmware_sim.tripod.scenario import LoadedTripodScenario
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.loop import PERIOD_S
from lander_rt.node import ControllerNode, NodeSettings, run_lockstep
from lander_rt.protocol.codec import default_protocol

IN_VM = os.environ.get("LRT_IN_VM") == "1"
WATCHDOG_S = 3.0 if IN_VM else 0.3      # real time: a dead peer, both sides
PEER_LIMIT_S = 5.0 if IN_VM else 2.0    # a silent peer ends the run (the emulated VM stalls for seconds)
WAIT_S = 120.0 if IN_VM else 20.0       # how long a test waits for a process to say something
EXIT_PEER_LOST = 4
_channels = itertools.count()


def is_tripod(sc) -> bool:
    return isinstance(sc, LoadedTripodScenario)


def legs_of(sc) -> int:
    return 3 if is_tripod(sc) else 1


def run_realtime_pair(sc, node_settings: NodeSettings, plant_bus=lambda bus: bus, channel: str | None = None):
    """Node and plant in real time as two threads of this process on the virtual bus (their stale
    budgets widened to 10 ticks: two 1 kHz loops share one interpreter). plant_bus wraps the
    plant's bus (a fault injector). Returns (node, plant, the plant's bus)."""
    from lander_rt.node import run_realtime

    channel = channel or f"lrt-rt-{next(_channels)}"
    p = default_protocol()
    node_bus, pbus = canbus.open_bus("virtual", channel), plant_bus(canbus.open_bus("virtual", channel))
    try:
        node = ControllerNode(Controller(sc.lander, sc.gains), p, node_settings, armed=True)
        plant = PlantEmulator(sc, canbus.frame_io(pbus), p, PlantSettings(stale_budget_ticks=10))
        done = threading.Event()
        th = threading.Thread(target=run_realtime, args=(node, canbus.frame_io(node_bus)),
                              kwargs={"stop": done.is_set}, daemon=True)
        th.start()
        time.sleep(0.05)
        plant.run_realtime()
        th.join(2.0)  # the plant's EndOfRun ends the node; a plant that froze does not
        done.set()
        th.join(5)
    finally:
        node_bus.shutdown()
        pbus.shutdown()
    return node, plant, pbus


def scenario_file(sc, tmp: pathlib.Path) -> pathlib.Path:
    """The scenario as a file (with its overrides), naming the same lander, gains, ground."""
    import yaml

    data = sc.scenario.model_dump(exclude_unset=True)
    for key in ("lander", "gains", "ground") + (("tripod",) if is_tripod(sc) else ()):
        data[key] = str((sc.path.parent / getattr(sc.scenario, key)).resolve())
    for foot in data.get("feet", ()):
        if foot.get("ground") is not None:
            foot["ground"] = str((sc.path.parent / foot["ground"]).resolve())
    if data.get("schedule") is not None:
        data["schedule"] = str((sc.path.parent / data["schedule"]).resolve())
    path = tmp / f"scenario-{time.monotonic_ns()}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


class LineReader:
    """A subprocess whose stdout lines can be awaited."""

    def __init__(self, args: list[str], cwd: pathlib.Path):
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=cwd)
        self.lines: list[str] = []
        self._q: queue.Queue = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self):
        for line in self.proc.stdout:
            self._q.put(line.rstrip("\n"))
        self._q.put(None)

    def wait_for(self, text: str, timeout: float = WAIT_S) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self._q.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                break
            self.lines.append(line)
            if text in line:
                return line
        raise AssertionError(f"never saw {text!r}; output:\n" + "\n".join(self.lines))

    def finish(self, timeout: float = WAIT_S) -> int:
        rc = self.proc.wait(timeout=timeout)
        while True:
            try:
                line = self._q.get(timeout=1.0)
            except queue.Empty:
                break
            if line is None:
                break
            self.lines.append(line)
        return rc


def cli(*args: str) -> list[str]:
    """The installed console script (``python -m`` from the repository root would import the
    source tree, which has no compiled core)."""
    return [str(pathlib.Path(sys.executable).parent / "lander-rt"), *args]


class Mute:
    """A transport that stops sending once ``dead`` is set (a process killed: it says nothing more)."""

    def __init__(self, io, dead: threading.Event):
        self.io, self.dead = io, dead

    def send_on(self, bus, frame_id, data):
        if not self.dead.is_set():
            self.io.send_on(bus, frame_id, data)

    def recv_any(self, timeout):
        return self.io.recv_any(timeout)


class Transport:
    name = "?"

    def open_peer_bus(self):
        """A bus for the test itself to talk to a node under test."""
        raise NotImplementedError


class VirtualTransport(Transport):
    """python-can's virtual bus: node and plant are threads of this process."""

    name = "virtual"

    def __init__(self):
        self.channel = f"lrt-test-{next(_channels)}"
        self._buses = []

    def bus(self, index: int = 0):
        b = canbus.open_bus("virtual", self.channel if index == 0 else f"{self.channel}-{index}")
        self._buses.append(b)
        return b

    open_peer_bus = bus

    def io(self, legs: int = 1):
        """One bus's FrameIO, or a tripod's three buses as one MultiFrameIO."""
        if legs == 1:
            return canbus.frame_io(self.bus())
        return canbus.MultiFrameIO([canbus.frame_io(self.bus(i)) for i in range(legs)],
                                   [f"{self.channel}-{i}" for i in range(legs)])

    def close(self):
        for b in self._buses:
            b.shutdown()

    def start_node(self, sc, ticks: int, tmp: pathlib.Path, settings: NodeSettings | None = None,
                   policy: str | None = None):
        settings = settings or NodeSettings(watchdog_s=WATCHDOG_S, peer_limit_s=PEER_LIMIT_S)
        node = ControllerNode(Controller(sc.lander, sc.gains), default_protocol(), settings, armed=True,
                              legs=legs_of(sc), policy=policy, schedule=getattr(sc, "schedule", None))
        stop = threading.Event()
        th = threading.Thread(target=run_lockstep, args=(node, self.io(legs_of(sc)), ticks),
                              kwargs={"stop": stop.is_set}, daemon=True)
        th.start()
        return {"node": node, "thread": th, "stop": stop}

    def node_report(self, handle, timeout=WAIT_S, rc: int = 0) -> dict:
        handle["thread"].join(timeout)
        assert not handle["thread"].is_alive(), "the node did not finish"
        node = handle["node"]
        out = {**node.report.as_dict(), "final_state": node.state.name, "final_fault": node.fault.name}
        for leg in out.get("legs", ()):
            leg.update(final_state=node.supervisor.leg_lifecycle(leg["bus"]).name,
                       final_fault=node.supervisor.leg_fault(leg["bus"]).name)
        return out

    def _emulator(self, sc, plant_io=lambda io: io):
        emulator = TripodPlantEmulator if is_tripod(sc) else PlantEmulator
        return emulator(sc, plant_io(self.io(legs_of(sc))), default_protocol(), PlantSettings(peer_limit_s=PEER_LIMIT_S))

    def run_lockstep_landing(self, sc, tmp: pathlib.Path, plant_io=lambda io: io, policy: str | None = None):
        """plant_io wraps the plant's transport (a test's delays)."""
        emulator = self._emulator(sc, plant_io)
        handle = self.start_node(sc, emulator.n_ticks + 1, tmp, policy=policy)
        emulator.run_lockstep()
        return emulator.log[: emulator.report.ticks], self.node_report(handle)

    def kill_plant_during_landing(self, sc, tmp):
        dead = threading.Event()
        emulator = self._emulator(sc, lambda io: Mute(io, dead))
        handle = self.start_node(sc, 10**9, tmp)

        def killed() -> bool:  # at tick 200 the plant is gone: not a frame more, not even its stop's EndOfRun
            if emulator.report.ticks >= 200:
                dead.set()
            return dead.is_set()

        emulator.run_lockstep(stop=killed)
        return self.node_report(handle, rc=EXIT_PEER_LOST)

    def kill_node_during_landing(self, sc, tmp):
        emulator = self._emulator(sc)
        handle = self.start_node(sc, 10**9, tmp)
        t = threading.Thread(target=emulator.run_lockstep, daemon=True)
        t.start()
        while emulator.report.ticks < 200:
            time.sleep(0.001)
        handle["stop"].set()  # the node dies
        t.join(WAIT_S)
        assert not t.is_alive(), "the plant did not end"
        return {**emulator.report.as_dict(), "rc": EXIT_PEER_LOST if emulator.report.ended_by == "peer_limit" else 0,
                "summary": None}


class VcanTransport(Transport):
    """SocketCAN vcan0: node and plant are separate processes."""

    name = "vcan"
    channel = "vcan0"

    def __init__(self):
        import socket

        if not hasattr(socket, "AF_CAN"):
            raise AssertionError("this kernel has no SocketCAN: run the vcan suite in the VM (tools/vcan_vm.sh)")
        self.root = pathlib.Path(__file__).resolve().parents[2]
        self._buses = []
        self._procs: list[LineReader] = []

    def open_peer_bus(self):
        b = canbus.open_bus("socketcan", self.channel)
        self._buses.append(b)
        return b

    def close(self):
        for p in self._procs:
            if p.proc.poll() is None:
                p.proc.kill()
        for b in self._buses:
            b.shutdown()

    def _spawn(self, *args: str) -> LineReader:
        p = LineReader(cli(*args), self.root)
        self._procs.append(p)
        return p

    def _bus_args(self, sc) -> list[str]:
        """--channel vcan0, or a tripod's --channels vcan0,vcan1,vcan2."""
        if is_tripod(sc):
            return ["--channels", ",".join(f"vcan{i}" for i in range(legs_of(sc)))]
        return ["--channel", self.channel]

    def start_node(self, sc, ticks: int, tmp: pathlib.Path, settings: NodeSettings | None = None,
                   policy: str | None = None, ready: bool = True):
        """The node as a process; ready: wait until it says so (a plant started beside it need not:
        in lockstep either may start first, and starting both at once saves a start-up in the VM)."""
        s = settings or NodeSettings(watchdog_s=WATCHDOG_S, peer_limit_s=PEER_LIMIT_S)
        stats = tmp / f"node-{time.monotonic_ns()}.json"
        overrides = [arg for option, value in (("--stale-budget", s.stale_budget_ticks), ("--arm-fresh", s.arm_fresh_ticks),
                                               ("--leg-fault-policy", policy),
                                               ("--schedule", getattr(sc, "schedule", None) and sc.schedule.path))
                     if value is not None for arg in (option, str(value))]
        p = self._spawn("node", "--lockstep", "--arm", *self._bus_args(sc), "--ticks", str(ticks),
                        "--lander", str(sc.path.parent / sc.scenario.lander), "--gains",
                        str(sc.path.parent / sc.scenario.gains), "--watchdog", str(s.watchdog_s),
                        "--peer-limit", str(s.peer_limit_s), *overrides, "--stats", str(stats), "--allow-fault")
        if ready:
            p.wait_for("node: ready")
        return {"proc": p, "stats": stats}

    def node_report(self, handle, timeout=WAIT_S, rc: int = 0) -> dict:
        assert handle["proc"].finish(timeout) == rc, "\n".join(handle["proc"].lines)
        return json.loads(handle["stats"].read_text())

    def _scenario_file(self, sc, tmp: pathlib.Path) -> pathlib.Path:
        return scenario_file(sc, tmp)

    def _start_plant(self, sc, tmp, out):
        return self._spawn("plant", str(self._scenario_file(sc, tmp)), "--lockstep", *self._bus_args(sc),
                           "--peer-limit", str(PEER_LIMIT_S), "--output", str(out))

    def run_lockstep_landing(self, sc, tmp: pathlib.Path, policy: str | None = None):
        n = int(round(sc.scenario.duration_s / PERIOD_S))
        handle = self.start_node(sc, n + 1, tmp, policy=policy, ready=False)
        out = tmp / "plant"
        plant = self._start_plant(sc, tmp, out)
        assert plant.finish(WAIT_S * 10) == 0, "\n".join(plant.lines)
        return np.load(out / "log.npy"), self.node_report(handle)

    def kill_plant_during_landing(self, sc, tmp):
        handle = self.start_node(sc, 10**9, tmp, ready=False)
        plant = self._start_plant(sc, tmp, tmp / "plant")
        handle["proc"].wait_for("ACTIVE")
        time.sleep(0.5)
        plant.proc.send_signal(signal.SIGKILL)
        handle["proc"].wait_for("FAULT PEER_TIMEOUT")
        return self.node_report(handle, rc=EXIT_PEER_LOST)

    def kill_node_during_landing(self, sc, tmp):
        handle = self.start_node(sc, 10**9, tmp, ready=False)
        out = tmp / "plant"
        plant = self._start_plant(sc, tmp, out)
        handle["proc"].wait_for("ACTIVE")
        time.sleep(0.5)
        handle["proc"].proc.send_signal(signal.SIGKILL)
        plant.wait_for("no verdict")
        rc = plant.finish()
        written = json.loads((out / "plant.json").read_text())
        return {**written["plant"], "rc": rc, "summary": written["summary"]}
