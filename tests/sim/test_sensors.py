"""Sensor models: ideal by default; resolution, bias, noise and delay as configured."""
from __future__ import annotations

import numpy as np
import pytest

from firmware_sim.plant.sensors import Sensors, SensorSettings
from firmware_sim.leg.simulate import simulate


def sensors(**settings) -> Sensors:
    return Sensors(SensorSettings(**settings))


def sample(s: Sensors, truth) -> list[float]:
    return list(s.sample(truth))


def test_ideal_sensors_are_exact():
    s = sensors()
    truth = [0.123456789, -1.5, 2.25, -0.001, 424.3, -3.3]
    assert sample(s, truth) == truth


def test_resolution_quantizes_each_channel():
    s = sensors(angle_resolution_rad=1e-5, rate_resolution_radps=1e-3, force_resolution_n=0.1)
    out = sample(s, [0.1234567, -0.1234567, 0.98765, -0.98765, 424.3456, -3.36])
    assert out == pytest.approx([0.12346, -0.12346, 0.988, -0.988, 424.3, -3.4], abs=1e-12)


def test_bias_and_noise_statistics():
    s = sensors(normal_bias_n=2.0, friction_bias_n=-1.0, normal_noise_std_n=5.0, friction_noise_std_n=0.5, seed=7)
    data = np.array([sample(s, [0, 0, 0, 0, 100.0, 0.0]) for _ in range(20000)])
    assert data[:, 4].mean() == pytest.approx(102.0, abs=0.15)
    assert data[:, 4].std() == pytest.approx(5.0, rel=0.03)
    assert data[:, 5].mean() == pytest.approx(-1.0, abs=0.015)
    assert data[:, 5].std() == pytest.approx(0.5, rel=0.03)
    assert np.all(data[:, :4] == 0.0)


def test_noise_is_reproducible_by_seed():
    def sequence(seed):
        s = sensors(normal_noise_std_n=1.0, seed=seed)
        return [sample(s, [0.0] * 6)[4] for _ in range(5)]

    assert sequence(3) == sequence(3)
    assert sequence(3) != sequence(4)


@pytest.mark.parametrize("delay", [0, 1, 5, 64])
def test_delay_delivers_the_sample_of_k_minus_d(delay):
    s = sensors(delay_ticks=delay)
    outs = [sample(s, [k, 0, 0, 0, 0, 0])[0] for k in range(100)]
    assert outs == [max(0, k - delay) for k in range(100)]


def test_sensor_settings_reach_the_loop(scenario):
    sc = scenario("short_drop_case_a").with_overrides(duration_s=1.0)
    ideal = simulate(sc)
    explicit = simulate(sc.with_overrides(sensors={"delay_ticks": 0, "normal_noise_std_n": 0.0}))
    delayed = simulate(sc.with_overrides(sensors={"delay_ticks": 5}))
    noisy = simulate(sc.with_overrides(sensors={"normal_noise_std_n": 2.0}))
    np.testing.assert_array_equal(ideal.series["tau_hip_nm"], explicit.series["tau_hip_nm"])
    for other in (delayed, noisy):
        assert np.max(np.abs(other.series["tau_hip_nm"] - ideal.series["tau_hip_nm"])) > 1.0


def test_arming_delay_and_torque_resolution(scenario):
    sc = scenario("short_drop_case_a").with_overrides(duration_s=0.5, arm_delay_ticks=30, torque_resolution_nm=0.5)
    s = simulate(sc).series
    assert np.all(s["tau_hip_nm"][:30] == 0.0) and np.all(s["status"][:30] == 0)
    assert np.any(s["tau_hip_nm"][30:] != 0.0)
    np.testing.assert_allclose(s["tau_hip_nm"] / 0.5, np.round(s["tau_hip_nm"] / 0.5), atol=1e-9)
