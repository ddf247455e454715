"""A scheduled landing over CAN: the plant sends NavEstimate frames, the node selects and latches
its gains from them (the same bodies on the virtual bus and on vcan0 in the VM, as two processes).

The estimate reads 20 % slow, so it selects the slow band (not the default one, whose gains differ):
a node that ignored the frames would fly other gains, and the trajectory would not equal the
in-process run's bit for bit.
"""
from __future__ import annotations

import pathlib

import numpy as np
import yaml

from dbc_reference import dbc_quantized
from firmware_sim.leg.landing import COLUMNS, allocate_log, series_of
from firmware_sim.leg.scenario import load_scenario
from firmware_sim.leg.simulate import LockstepRun
from harness import IN_VM

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"
DROP_S = 1.0 if IN_VM else 3.0


def scheduled_drop(tmp: pathlib.Path, error: float, base: str = "short_drop_case_a.yaml", load=load_scenario):
    """A base scenario (a single leg's, or with load a tripod's) flying Case B, Case A and the optimised
    set as the fast, medium and slow bands, its estimate off by error and 3 ticks late."""
    schedule = yaml.safe_load((CONFIGS / "schedules" / "case_a_bands.yaml").read_text())
    for band, gains in zip(schedule["bands"], ("case_b", "case_a", "optimised_case_a")):
        band["gains"] = str(CONFIGS / "gains" / f"{gains}.yaml")
    (tmp / "schedule.yaml").write_text(yaml.safe_dump(schedule))
    data = yaml.safe_load((CONFIGS / "scenarios" / base).read_text())
    for key in ("lander", "gains", "ground", "tripod"):
        if key in data:
            data[key] = str((CONFIGS / "scenarios" / data[key]).resolve())
    data.update(schedule=str(tmp / "schedule.yaml"), navigation={"error_fraction": error, "delay_ticks": 3},
                duration_s=DROP_S)
    (tmp / "scenario.yaml").write_text(yaml.safe_dump(data))
    return load(tmp / "scenario.yaml")


def test_a_scheduled_landing_over_can_follows_the_in_process_run_and_latches_the_estimates_band(transport, tmp_path):
    sc = scheduled_drop(tmp_path, error=-0.2)   # -0.42 m/s read as -0.34: the slow band, 2
    log, node = transport.run_lockstep_landing(sc, tmp_path)
    ref_sc = dbc_quantized(sc)
    run = LockstepRun(ref_sc)  # simulate()'s run, its schedule's summary kept
    ref_log = allocate_log(ref_sc)
    run.run(run.n_ticks, ref_log)
    ref = series_of(ref_log[:run.ticks])
    assert node["rejected"] == {} and node["ended_by"] == "end_of_run"
    assert log.shape[0] == len(ref["t_s"])
    for name, col in COLUMNS:
        if name not in ("status", "lifecycle", "fault"):
            np.testing.assert_array_equal(log[:, col], ref[name], err_msg=name)
    expected = run.schedule_summary()
    assert expected["latched_band"] == 2
    assert node["schedule"] == {"band": 2, "latched": True, "refused": expected["refused"],
                                "switches": expected["switches"], "out_of_table": expected["out_of_table"]}
    assert np.abs(ref["tau_knee_nm"]).max() > 100.0


def test_a_scheduled_tripod_over_three_buses_follows_the_in_process_run_and_latches_one_lander_wide_band(
        transport, tmp_path):
    """NavEstimate on every leg's bus; the node's one selection for the three laws, as lrt_tripod_sim.c's."""
    from firmware_sim.tripod.landing import COLUMNS as TRIPOD_COLUMNS
    from firmware_sim.tripod.landing import TripodRun, series_of as tripod_series

    from firmware_sim.tripod.scenario import load_tripod_scenario

    sc = scheduled_drop(tmp_path, -0.2, "tripod_tilt10.yaml", load_tripod_scenario)   # the slow band, 2
    log, node = transport.run_lockstep_landing(sc, tmp_path)
    ref_sc = dbc_quantized(sc)
    run = TripodRun(ref_sc)
    ref_log = np.zeros((run.n_ticks, len(TRIPOD_COLUMNS)))
    run.run(run.n_ticks, ref_log)
    ref = tripod_series(ref_log[:run.ticks])
    assert node["rejected"] == {} and node["ended_by"] == "end_of_run"
    assert [leg["rejected"] for leg in node["legs"]] == [{}, {}, {}]
    assert log.shape[0] == len(ref["t_s"])
    for name, col in TRIPOD_COLUMNS:
        if not name.endswith(("status", "lifecycle", "fault")):
            np.testing.assert_array_equal(log[:, col], ref[name], err_msg=name)
    expected = run.summary()["schedule"]
    assert expected["latched_band"] == 2
    assert node["schedule"] == {"band": 2, "latched": True, "refused": expected["refused"],
                                "switches": expected["switches"], "out_of_table": expected["out_of_table"]}
    assert min(np.abs(ref[f"leg{i}_tau_knee_nm"]).max() for i in range(3)) > 20.0
