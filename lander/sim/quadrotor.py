"""Quadrotor translational dynamics behind a PX4-like velocity controller (offboard velocity mode).

The inner loop is PX4's multicopter velocity PID (acceleration = P·e + I·∫e + D·ė, horizontal
acceleration limited, tilt limited); the attitude follows the commanded acceleration through a
first-order lag; drag acts on the airspeed, so wind pushes the vehicle until the integrator wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lander.config import SimUavConfig
from lander.frames import rot_from_rpy, wrap_angle_rad

Vec = NDArray[np.float64]
GRAVITY_MPS2 = 9.81
_YAW_RATE_MAX_RAD_S = math.radians(90.0)


@dataclass
class QuadState:
    position_ned_m: Vec
    velocity_ned_mps: Vec
    yaw_rad: float
    accel_ned_mps2: Vec = field(default_factory=lambda: np.zeros(3))  # achieved thrust-side accel
    armed: bool = True
    on_ground: bool = False

    def tilt(self) -> tuple[float, float]:
        """Roll and pitch that produce the current horizontal acceleration (FRD, radians)."""
        a = self.accel_ned_mps2
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        forward = c * a[0] + s * a[1]
        right = -s * a[0] + c * a[1]
        lift = max(GRAVITY_MPS2 - a[2], 0.1)
        return math.atan2(right, lift), math.atan2(-forward, lift)

    def rot_ned_frd(self) -> NDArray[np.float64]:
        roll, pitch = self.tilt()
        return rot_from_rpy(roll, pitch, self.yaw_rad)


class Quadrotor:
    """Steps a :class:`QuadState` on fixed dt towards a velocity and yaw setpoint."""

    def __init__(self, cfg: SimUavConfig, state: QuadState) -> None:
        self.cfg = cfg
        self.state = state
        self._integral = np.zeros(3)
        self._last_error = np.zeros(3)

    def step(self, dt_s: float, velocity_sp_mps: Vec, yaw_sp_rad: float, wind_mps: Vec) -> None:
        s = self.state
        c = self.cfg
        if not s.armed:
            s.accel_ned_mps2 = np.zeros(3)
            if not s.on_ground:
                s.velocity_ned_mps = s.velocity_ned_mps + np.array([0.0, 0.0, GRAVITY_MPS2]) * dt_s
                s.position_ned_m = s.position_ned_m + s.velocity_ned_mps * dt_s
            return
        error = velocity_sp_mps - s.velocity_ned_mps
        d_error = (error - self._last_error) / dt_s
        self._last_error = error
        gains_p = np.array([c.velocity_p_per_s, c.velocity_p_per_s, c.vertical_p_per_s])
        gains_i = np.array([c.velocity_i_per_s2, c.velocity_i_per_s2, c.vertical_i_per_s2])
        gains_d = np.array([c.velocity_d, c.velocity_d, 0.0])
        cmd = gains_p * error + gains_i * self._integral + gains_d * d_error
        # horizontal limits: acceleration and tilt
        max_h = min(c.max_accel_horizontal_mps2, GRAVITY_MPS2 * math.tan(math.radians(c.max_tilt_deg)))
        h = math.hypot(cmd[0], cmd[1])
        saturated_h = h > max_h
        if saturated_h:
            cmd[0] *= max_h / h
            cmd[1] *= max_h / h
        cmd[2] = min(max(cmd[2], -c.max_accel_up_mps2), c.max_accel_down_mps2)
        # integrate only what is not saturated (PX4 anti-windup)
        if not saturated_h:
            self._integral[:2] += error[:2] * dt_s
        self._integral[2] += error[2] * dt_s
        self._integral = np.clip(self._integral, -3.0, 3.0)
        # attitude lag: the achieved thrust acceleration follows the command
        alpha = min(dt_s / c.attitude_time_constant_s, 1.0)
        s.accel_ned_mps2 = s.accel_ned_mps2 + alpha * (cmd - s.accel_ned_mps2)
        drag = c.drag_per_s * (wind_mps - s.velocity_ned_mps)
        accel = s.accel_ned_mps2 + drag
        s.velocity_ned_mps = s.velocity_ned_mps + accel * dt_s
        s.position_ned_m = s.position_ned_m + s.velocity_ned_mps * dt_s
        yaw_err = wrap_angle_rad(yaw_sp_rad - s.yaw_rad)
        step = max(-_YAW_RATE_MAX_RAD_S * dt_s, min(_YAW_RATE_MAX_RAD_S * dt_s, yaw_err))
        s.yaw_rad = wrap_angle_rad(s.yaw_rad + step)

    def reset_integrators(self) -> None:
        self._integral = np.zeros(3)
        self._last_error = np.zeros(3)
