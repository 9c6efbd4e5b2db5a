"""The autopilot's velocity error, read from its own inconsistency: its velocity against its position.

An autopilot's velocity loop closes on its velocity estimate, so the vehicle truly flies the
setpoint minus that estimate's error.  GNSS holds the position estimate near the truth, and most of
the velocity error never reaches it: on PX4 v1.17 SITL (SIH, 12 flights) the position took up 0.41
of the velocity error, pulled back over 1.8 s, and the velocity minus the position's rate correlated
0.8-0.95 with the velocity error (docs/results.md).  This observer integrates the reported velocity
less its error estimate and drives the error so that the integral follows the reported position: a
second-order loop, so the position's sample noise is filtered twice.  Pure: time comes in.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lander.config import VelocityErrorConfig

Vec = NDArray[np.float64]

_MAX_STEP_S = 0.5  # a longer telemetry gap restarts the integral (the link was out)


class VelocityErrorObserver:
    def __init__(self, cfg: VelocityErrorConfig) -> None:
        self.cfg = cfg
        self.error_ne_mps = np.zeros(2)
        self._position_ne_m: Vec | None = None
        self._time_s: float | None = None

    def error_ned_mps(self) -> Vec:
        """The horizontal velocity error now (down: none estimated), m/s."""
        return np.array([self.error_ne_mps[0], self.error_ne_mps[1], 0.0])

    def update(self, time_s: float, position_ned_m: Vec, velocity_ned_mps: Vec) -> Vec:
        """Advance to a telemetry sample (the same sample again changes nothing)."""
        if not self.cfg.enabled:
            return self.error_ned_mps()
        p = np.asarray(position_ned_m[:2], np.float64)
        v = np.asarray(velocity_ned_mps[:2], np.float64)
        if self._position_ne_m is None or self._time_s is None or time_s - self._time_s > _MAX_STEP_S:
            self._position_ne_m = p.copy()
            self._time_s = time_s
            return self.error_ned_mps()
        dt = time_s - self._time_s
        if dt <= 0.0:
            return self.error_ned_mps()
        self._time_s = time_s
        w = self.cfg.natural_frequency_rad_s
        predicted = self._position_ne_m + (v - self.error_ne_mps) * dt
        innovation = p - predicted
        if float(np.hypot(*innovation)) > self.cfg.reset_jump_m:
            # the estimate jumped (a reset, a new GNSS fix): no velocity error explains that
            self._position_ne_m = p.copy()
            return self.error_ned_mps()
        self._position_ne_m = predicted + 2.0 * self.cfg.damping * w * dt * innovation
        error = self.error_ne_mps - w * w * dt * innovation
        size = float(np.hypot(*error))
        if not math.isfinite(size):
            error, size = np.zeros(2), 0.0
        if size > self.cfg.max_mps:
            error = error * (self.cfg.max_mps / size)
        self.error_ne_mps = error
        return self.error_ned_mps()
