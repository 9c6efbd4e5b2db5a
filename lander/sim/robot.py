"""The ground robot carrying the pad: stationary, straight, circle, figure-eight, stop-and-go."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lander.config import SimUgvConfig, UgvPath

Vec = NDArray[np.float64]
ROOF_SIZE_M = (0.7, 0.9)  # the robot's roof: width (robot right) × length (robot forward)


class GroundRobot:
    """Integrates the robot's planar motion; the pad centre sits on its roof."""

    def __init__(self, cfg: SimUgvConfig) -> None:
        self.cfg = cfg
        self.position_ne_m = np.array(cfg.start_ned_m, np.float64)
        self.heading_rad = math.radians(cfg.heading_deg)
        self.speed_mps = 0.0 if cfg.path in (UgvPath.STATIONARY, UgvPath.STOP_AND_GO) else cfg.speed_mps
        self.time_s = 0.0

    def _target_speed(self) -> float:
        c = self.cfg
        if c.path is UgvPath.STATIONARY or self.time_s < c.start_delay_s:
            return 0.0
        if c.path is UgvPath.STOP_AND_GO:
            phase = ((self.time_s - c.start_delay_s) % c.stop_go_period_s) / c.stop_go_period_s
            return c.speed_mps if phase < 0.5 else 0.0
        return c.speed_mps

    def _turn_rate(self) -> float:
        c = self.cfg
        if c.path is UgvPath.CIRCLE:
            return self.speed_mps / c.circle_radius_m
        if c.path is UgvPath.FIGURE8:
            loop_s = 2.0 * math.pi * c.circle_radius_m / max(c.speed_mps, 1e-6)
            sign = 1.0 if ((self.time_s - c.start_delay_s) % (2.0 * loop_s)) < loop_s else -1.0
            return sign * self.speed_mps / c.circle_radius_m
        return 0.0

    def step(self, dt_s: float) -> None:
        target = self._target_speed()
        if self.cfg.path is UgvPath.STOP_AND_GO:
            dv = max(-self.cfg.accel_mps2 * dt_s, min(self.cfg.accel_mps2 * dt_s, target - self.speed_mps))
            self.speed_mps += dv
        else:
            self.speed_mps = target
        self.heading_rad += self._turn_rate() * dt_s
        self.position_ne_m = self.position_ne_m + self.velocity_ne_mps() * dt_s
        self.time_s += dt_s

    def velocity_ne_mps(self) -> Vec:
        heading: Vec = np.array([math.cos(self.heading_rad), math.sin(self.heading_rad)])
        return self.speed_mps * heading

    def roof_contains(self, position_ne_m: Vec) -> bool:
        """Whether a point (north, east) lies over the roof's footprint."""
        rel = position_ne_m[:2] - self.position_ne_m
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        forward = c * rel[0] + s * rel[1]
        right = -s * rel[0] + c * rel[1]
        return bool(abs(right) <= ROOF_SIZE_M[0] / 2 and abs(forward) <= ROOF_SIZE_M[1] / 2)

    def pad_center_ned_m(self) -> Vec:
        return np.array([self.position_ne_m[0], self.position_ne_m[1], -self.cfg.roof_height_m])
