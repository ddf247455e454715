"""The in-process run that a lockstep run over CAN must equal."""
from __future__ import annotations

from lander_rt.protocol.codec import default_protocol


def dbc_quantized(sc):
    """The in-process run that a CAN run must equal: the DBC's resolutions (the same supervisor
    arms both at tick 0 and activates them at the same tick). A single leg's scenario or a tripod's."""
    p = default_protocol()
    hip, force, cmd = p["HipState"].signals, p["FootForce"].signals, p["TorqueCommand"].signals
    return sc.with_overrides(torque_resolution_nm=cmd[0].resolution,
                             sensors={"angle_resolution_rad": hip[0].resolution,
                                      "rate_resolution_radps": hip[1].resolution,
                                      "force_resolution_n": force[0].resolution})
