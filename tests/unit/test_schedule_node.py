"""The node's gain schedule: NavEstimate frames in, the band's law out, the band in ControllerStatus.

- a valid estimate selects its band while airborne, and the command is that band's law;
- a corrupt NavEstimate is counted and rejected, never acted on; Valid = 0, or an estimate older
  than 200 ms, is no estimate: the default band;
- at touchdown the band latches; a later request is refused and counted (``--stats``' schedule);
- a tripod: one selection for the lander, latched at the first foot's contact.
"""
from __future__ import annotations

import pathlib

import pytest

from lander_rt.core import Controller
from lander_rt.node import NAV_STALE_TICKS, ControllerNode, NodeSettings
from lander_rt.protocol.codec import STATE_FRAMES, default_protocol
from lander_rt.schedule import load_schedule

ROOT = pathlib.Path(__file__).resolve().parents[2]
P = default_protocol()
NAV = P["NavEstimate"]
HIP, KNEE = (0.6, 0.01), (0.8, -0.02)   # off the reference pose: the bands' stiffnesses give different torques


@pytest.fixture(scope="module")
def schedule(tmp_path_factory):
    import yaml

    data = yaml.safe_load((ROOT / "configs" / "schedules" / "case_a_bands.yaml").read_text())
    for band, gains in zip(data["bands"], ("case_b", "case_a", "optimised_case_a")):
        band["gains"] = str(ROOT / "configs" / "gains" / f"{gains}.yaml")
    path = tmp_path_factory.mktemp("schedule") / "schedule.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_schedule(path)


def tick_with(node, tick, force=0.0, nav=None, counter=None, bus_count=1):
    """One tick: a NavEstimate (valid flag, m/s) if given, then the state frames on every bus."""
    if nav is not None:
        node.ingest(NAV.frame_id, NAV.encode(nav, tick % 15 if counter is None else counter), tick)
    for bus in range(bus_count):
        values = {"HipState": HIP, "KneeState": KNEE, "FootForce": (force if bus == 0 else 0.0, 0.0)}
        for name in STATE_FRAMES:
            node.ingest(P[name].frame_id, P[name].encode((*values[name], 1.0), tick % 15), tick, bus=bus)
    return node.update(tick)


def band_in_status(node, bus=0) -> int:
    return int(P["ControllerStatus"].decode(node.status_frame(bus=bus))[1][5])


def test_a_valid_estimate_selects_its_band_and_the_command_is_that_bands_law(lander, schedule):
    node = ControllerNode(Controller(lander, schedule.gains[1]), P, NodeSettings(), armed=True, schedule=schedule)
    for tick in range(12):
        tau = tick_with(node, tick, nav=(1.0, -1.2) if tick == 0 else None)
    assert node.scheduler.band == 0 and band_in_status(node) == 0
    q1, q2, dq1, dq2, f_imp, f_f = node.links[0].law_inputs()  # as decoded (a LegSample)
    law = Controller(lander, schedule.gains[0]).torque(q1, q2, dq1, dq2, f_imp, f_f)
    assert tau == (law.tau_hip, law.tau_knee)
    other = Controller(lander, schedule.gains[1]).torque(q1, q2, dq1, dq2, f_imp, f_f)
    assert (other.tau_hip, other.tau_knee) != tau


def test_a_corrupt_an_invalid_or_a_stale_estimate_is_no_estimate(lander, schedule):
    node = ControllerNode(Controller(lander, schedule.gains[1]), P, NodeSettings(), armed=True, schedule=schedule)
    tick_with(node, 0, nav=(1.0, -1.2))
    assert node.scheduler.band == 0
    bad = bytearray(NAV.encode((1.0, -0.3), 1))
    bad[0] ^= 0xFF
    node.ingest(NAV.frame_id, bytes(bad), 1)
    tick_with(node, 1)
    assert node.scheduler.band == 0 and node.report.rejected.by_frame() == {"NavEstimate:crc": 1}
    tick_with(node, 2, nav=(0.0, -0.3))                      # Valid = 0: the default band
    assert node.scheduler.band == 1
    tick_with(node, 3, nav=(1.0, -0.3), counter=3)
    assert node.scheduler.band == 2
    for tick in range(4, 4 + NAV_STALE_TICKS):
        tick_with(node, tick)
    assert node.scheduler.band == 2                          # 200 ticks old: still valid
    tick_with(node, 4 + NAV_STALE_TICKS)
    assert node.scheduler.band == 1 and band_in_status(node) == 1  # stale: the default band


def test_touchdown_latches_the_band_and_a_later_request_is_refused_and_counted(lander, schedule):
    node = ControllerNode(Controller(lander, schedule.gains[1]), P, NodeSettings(), armed=True, schedule=schedule)
    tick_with(node, 0, nav=(1.0, -1.2))
    for tick in range(1, 4):
        tick_with(node, tick, force=50.0)
    assert node.scheduler.latched
    tick_with(node, 4, force=50.0, nav=(1.0, -0.3))
    tick_with(node, 5, force=0.01, nav=(1.0, -0.6))          # at rest: its weight reads as no contact
    node.finish_report()
    assert node.report.schedule == {"band": 0, "latched": True, "refused": 2, "switches": 1, "out_of_table": 0}
    assert node.report.as_dict()["schedule"]["refused"] == 2


def test_a_tripod_selects_once_and_latches_at_the_first_foots_contact(lander, schedule):
    node = ControllerNode(Controller(lander, schedule.gains[1]), P, NodeSettings(), armed=True, legs=3,
                          schedule=schedule)
    tick_with(node, 0, nav=(1.0, -0.3), bus_count=3)
    for tick in range(1, 4):
        tick_with(node, tick, force=50.0, bus_count=3)       # only leg 0's foot is down
    tick_with(node, 4, force=50.0, nav=(1.0, -1.2), bus_count=3)
    assert node.scheduler.latched and node.scheduler.band == 2
    assert [band_in_status(node, bus) for bus in range(3)] == [2, 2, 2]
