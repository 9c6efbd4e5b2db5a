"""A two-axis PID block with anti-windup, derivative on measurement and output limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

from lander.config import PidConfig


@dataclass(frozen=True, slots=True)
class PidTerms:
    p_mps: tuple[float, float]
    i_mps: tuple[float, float]
    d_mps: tuple[float, float]
    output_mps: tuple[float, float]
    saturated: bool


def clamp(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


def limit_norm(x: float, y: float, limit: float) -> tuple[float, float, bool]:
    n = math.hypot(x, y)
    if n > limit > 0.0:
        scale = limit / n  # divide first: x * limit overflows for huge x
        return x * scale, y * scale, True
    return x, y, False


def rotate(x: float, y: float, angle_rad: float) -> tuple[float, float]:
    """(north, east) turned by ``angle_rad`` from north towards east (a heading's sense)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return (c * x - s * y, s * x + c * y)


class HorizontalPid:
    """PID on a horizontal (north, east) position error; output is a velocity correction.

    The derivative acts on the measured relative velocity (never on a differentiated, noisy error,
    and never on a setpoint jump); the integrator is clamped and frozen while the output saturates.

    The integral is kept in a frame that may turn (``frame_rad``, the pad's heading): the offset it
    removes is the autopilot's lag behind a moving pad, which lies along and across the pad's path.
    Kept in north/east, a turning robot's lag rotates under it and the integral pushes the wrong
    way a quarter-turn later.
    """

    def __init__(self, cfg: PidConfig) -> None:
        self._cfg = cfg
        self.integral = [0.0, 0.0]  # in the frame turned by frame_rad from north/east

    def reset(self) -> None:
        self.integral = [0.0, 0.0]

    def step(
        self,
        error_m: tuple[float, float],
        error_rate_mps: tuple[float, float],
        dt_s: float,
        integrate: bool = True,
        frame_rad: float = 0.0,
    ) -> PidTerms:
        c = self._cfg
        p = (c.kp_per_s * error_m[0], c.kp_per_s * error_m[1])
        d = (c.kd * error_rate_mps[0], c.kd * error_rate_mps[1])
        inside = math.hypot(error_m[0], error_m[1]) <= c.integral_zone_m
        gain = c.ki_per_s2 if inside and integrate else 0.0
        e_path = rotate(error_m[0], error_m[1], -frame_rad)
        step = [gain * e_path[k] * dt_s for k in range(2)]
        if not all(math.isfinite(v) for v in step):  # 0 × inf is NaN: never keep one in the integral
            step = [0.0, 0.0]
        trial = [self.integral[k] + step[k] for k in range(2)]
        lim = c.integral_limit_mps
        trial = [clamp(v, -lim, lim) for v in trial]
        ti = rotate(trial[0], trial[1], frame_rad)
        ox, oy, sat = limit_norm(p[0] + d[0] + ti[0], p[1] + d[1] + ti[1], c.output_limit_mps)
        if not sat:
            self.integral = trial  # conditional integration: no windup while saturated
        i_ne = rotate(self.integral[0], self.integral[1], frame_rad)
        if sat:
            ox, oy, _ = limit_norm(p[0] + d[0] + i_ne[0], p[1] + d[1] + i_ne[1], c.output_limit_mps)
        return PidTerms(p, i_ne, d, (ox, oy), sat)
