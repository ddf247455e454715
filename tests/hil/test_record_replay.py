"""A recorded lockstep run (node and plant on the virtual bus) replays into the controller exactly."""
from __future__ import annotations

import pathlib
import threading

import can
import pytest

from firmware_sim.emulator.bus_plant import PlantEmulator
from firmware_sim.leg.scenario import load_scenario
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.node import ControllerNode, NodeSettings, replay_io, run_lockstep
from lander_rt.protocol.codec import default_protocol

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"


@pytest.mark.parametrize("suffix", [".log", ".blf"])
def test_recorded_run_replays_into_the_controller_exactly(tmp_path, suffix):
    """Record a lockstep run (candump .log or .blf), replay it: the same commands come out."""
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=0.3)
    p = default_protocol()
    record = tmp_path / f"run{suffix}"
    b1, b2 = canbus.open_bus("virtual", f"rec{suffix}"), canbus.open_bus("virtual", f"rec{suffix}")
    try:
        node = ControllerNode(Controller(sc.lander, sc.gains), p, NodeSettings(), armed=True)
        io = canbus.frame_io(b1, record=str(record))
        plant = PlantEmulator(sc, canbus.frame_io(b2), p)
        th = threading.Thread(target=run_lockstep, args=(node, io, plant.n_ticks + 1), daemon=True)
        th.start()
        plant.run_lockstep()
        th.join(10)
        io.close()
    finally:
        b1.shutdown()
        b2.shutdown()
    recorded = [m for m in can.LogReader(str(record))]
    sent = [bytes(m.data) for m in recorded if m.arbitration_id == p["TorqueCommand"].frame_id]
    assert len(sent) == plant.n_ticks
    assert sum(m.arbitration_id == p["FootForce"].frame_id for m in recorded) == plant.n_ticks

    replay = replay_io(record, p, lockstep=True, record=str(tmp_path / f"replayed{suffix}"), realtime=False)
    again = ControllerNode(Controller(sc.lander, sc.gains), p, NodeSettings(), armed=True)
    run_lockstep(again, replay, 10**9)  # no bound: the recording's EndOfRun ends the replay
    replay.close()
    assert node.report.ended_by == again.report.ended_by == "end_of_run"  # the recording holds EndOfRun
    assert again.report.ticks == plant.n_ticks
    resent = [bytes(m.data) for m in can.LogReader(str(tmp_path / f"replayed{suffix}"))
              if m.arbitration_id == p["TorqueCommand"].frame_id]
    assert resent == sent
    assert again.report.activation_tick == node.report.activation_tick == 9
