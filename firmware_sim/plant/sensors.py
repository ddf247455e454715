"""The sensors as the flight computer sees them: encoder resolution, force bias and noise, delay,
and an input that falls silent.

``SensorSettings`` is a scenario's ``sensors:`` section; zero everywhere is ideal. The model
itself is C (``lrt_sensors_sample`` in firmware_sim/csrc/lrt_sim.c), run by the lockstep
loop; :class:`Sensors` runs the same model one sample at a time (the plant emulator, tests).
A sample is [q1, q2, dq1, dq2, f_imp, f_f] in rad, rad/s and N. An input silent from
``sensors.<input>.silent_from_s`` delivers no valid sample from then on: the lockstep loop
holds its last one, as the node does when its frames stop; the plant emulator stops sending
that frame (in lockstep it sends it with a broken CRC, so that the tick still closes).
"""
from __future__ import annotations

from typing import Sequence

from pydantic import Field

from firmware_sim.plant import ffi, lib
from lander_rt.config import Schema, quantity
from lander_rt.loop import PERIOD_S

INPUTS = ("hip", "knee", "foot_force")  # in the order of LRT_INPUT_* and of their frames
NEVER_TICK = 2**62
if len(INPUTS) != lib.LRT_INPUT_KINDS:
    raise ImportError(f"lrt_supervisor.h has {lib.LRT_INPUT_KINDS} input kinds, sensors.py names {INPUTS}")


class InputSilence(Schema):
    """When one input (an encoder, the force sensor) stops delivering valid samples."""

    silent_from_s: float | None = quantity("s", "from this time on the input delivers no valid sample "
                                                "(default: never)", default=None, ge=0.0, le=1e5)

    def from_tick(self) -> int:
        """The first silent tick (NEVER_TICK if never)."""
        return NEVER_TICK if self.silent_from_s is None else int(round(self.silent_from_s / PERIOD_S))


class SensorSettings(Schema):
    """The flight computer's view of the plant; zero everywhere is ideal."""

    angle_resolution_rad: float = quantity("rad", "encoder angle resolution (0: exact)", default=0.0, ge=0.0, le=0.1)
    rate_resolution_radps: float = quantity("rad/s", "joint rate resolution (0: exact)", default=0.0, ge=0.0, le=1.0)
    force_resolution_n: float = quantity("N", "force sensor resolution (0: exact)", default=0.0, ge=0.0, le=100.0)
    normal_bias_n: float = quantity("N", "force sensor bias on f_imp", default=0.0, ge=-1e4, le=1e4)
    friction_bias_n: float = quantity("N", "force sensor bias on f_f", default=0.0, ge=-1e4, le=1e4)
    normal_noise_std_n: float = quantity("N", "Gaussian noise on f_imp, standard deviation", default=0.0, ge=0.0, le=1e4)
    friction_noise_std_n: float = quantity("N", "Gaussian noise on f_f, standard deviation", default=0.0, ge=0.0, le=1e4)
    delay_ticks: int = quantity("tick", "sensor delay in control ticks", default=0, ge=0, le=lib.LRT_SENSOR_MAX_DELAY)
    seed: int = quantity("1", "noise generator seed", default=1, ge=0, le=2**63 - 1)
    hip: InputSilence = Field(default_factory=InputSilence, description="the hip encoder (HipState frames)")
    knee: InputSilence = Field(default_factory=InputSilence, description="the knee encoder (KneeState frames)")
    foot_force: InputSilence = Field(default_factory=InputSilence,
                                     description="the foot force sensor (FootForce frames)")

    def silent_from_ticks(self) -> tuple[int, ...]:
        """The first silent tick of each input, in the order of INPUTS."""
        return tuple(getattr(self, name).from_tick() for name in INPUTS)


def sensor_struct_values(s: SensorSettings) -> dict:
    """An lrt_sensor_params initializer."""
    return {
        "angle_resolution": s.angle_resolution_rad, "rate_resolution": s.rate_resolution_radps,
        "force_resolution": s.force_resolution_n, "normal_bias": s.normal_bias_n,
        "friction_bias": s.friction_bias_n, "normal_noise_std": s.normal_noise_std_n,
        "friction_noise_std": s.friction_noise_std_n, "delay_ticks": s.delay_ticks, "seed": s.seed,
        "silent_from_tick": list(s.silent_from_ticks()),
    }


class Sensors:
    """The sensor model, one sample per control tick."""

    def __init__(self, settings: SensorSettings = SensorSettings()):
        self.silent_from_ticks = settings.silent_from_ticks()
        self._params = ffi.new("lrt_sensor_params *", sensor_struct_values(settings))
        self._state = ffi.new("lrt_sensor_state *")
        self._measured = ffi.new("double[6]")
        lib.lrt_sensors_init(self._params, self._state)

    def sample(self, truth) -> tuple[float, ...]:
        """This tick's true [q1, q2, dq1, dq2, f_imp, f_f] (a sequence or a C double[6]) in, the
        measurement delivered this tick out: quantized, biased, noisy and delay_ticks old."""
        if not isinstance(truth, ffi.CData):
            truth = ffi.new("double[6]", [float(v) for v in _six(truth)])
        lib.lrt_sensors_sample(self._params, self._state, truth, self._measured)
        return tuple(self._measured)

    def silent(self, input_index: int, tick: int) -> bool:
        """Whether input INPUTS[input_index] delivers no valid sample at this tick."""
        return tick >= self.silent_from_ticks[input_index]


def _six(values: Sequence[float]) -> Sequence[float]:
    if len(values) != 6:
        raise ValueError(f"a sensor sample has 6 values [q1, q2, dq1, dq2, f_imp, f_f], got {len(values)}")
    return values
