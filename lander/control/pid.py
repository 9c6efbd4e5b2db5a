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


class HorizontalPid:
    """PID on a horizontal (north, east) position error; output is a velocity correction.

    The derivative acts on the measured relative velocity (never on a differentiated, noisy error,
    and never on a setpoint jump); the integrator is clamped and frozen while the output saturates.
    """

    def __init__(self, cfg: PidConfig) -> None:
        self._cfg = cfg
        self.integral = [0.0, 0.0]

    def reset(self) -> None:
        self.integral = [0.0, 0.0]

    def step(
        self,
        error_m: tuple[float, float],
        error_rate_mps: tuple[float, float],
        dt_s: float,
        integrate: bool = True,
    ) -> PidTerms:
        c = self._cfg
        p = (c.kp_per_s * error_m[0], c.kp_per_s * error_m[1])
        d = (c.kd * error_rate_mps[0], c.kd * error_rate_mps[1])
        inside = math.hypot(error_m[0], error_m[1]) <= c.integral_zone_m
        gain = c.ki_per_s2 if inside and integrate else 0.0
        trial = [self.integral[k] + gain * error_m[k] * dt_s for k in range(2)]
        lim = c.integral_limit_mps
        trial = [clamp(v, -lim, lim) for v in trial]
        ox, oy, sat = limit_norm(p[0] + d[0] + trial[0], p[1] + d[1] + trial[1], c.output_limit_mps)
        if not sat:
            self.integral = trial  # conditional integration: no windup while saturated
        else:
            ox, oy, _ = limit_norm(
                p[0] + d[0] + self.integral[0], p[1] + d[1] + self.integral[1], c.output_limit_mps
            )
        return PidTerms(p, (self.integral[0], self.integral[1]), d, (ox, oy), sat)
