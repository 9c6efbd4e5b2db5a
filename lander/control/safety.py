"""The last check before a setpoint leaves lander: finite, and inside the configured limits."""

from __future__ import annotations

import math

from lander.config import ControllerConfig
from lander.telemetry import Setpoint


def bounded_setpoint(setpoint: Setpoint, cfg: ControllerConfig) -> Setpoint | None:
    """The setpoint clamped to the speed limits, or None if any part is NaN or infinite.

    A NaN yaw crashed ArduPilot SITL outright; an unbounded one is never what the controller meant.
    """
    vn, ve, vd = setpoint.velocity_ned_mps
    if not all(math.isfinite(x) for x in (vn, ve, vd, setpoint.yaw_deg)):
        return None
    speed = math.hypot(vn, ve)
    if speed > cfg.max_horizontal_speed_mps:
        scale = cfg.max_horizontal_speed_mps / speed
        vn, ve = vn * scale, ve * scale
    vd = min(max(vd, -cfg.max_climb_speed_mps), max(cfg.max_descent_speed_mps, cfg.commit_speed_mps))
    yaw = (setpoint.yaw_deg + 180.0) % 360.0 - 180.0
    return Setpoint((vn, ve, vd), yaw)
