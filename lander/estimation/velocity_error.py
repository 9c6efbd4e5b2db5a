"""The autopilot's velocity error, read from its own inconsistency: its velocity against its position.

An autopilot's velocity loop closes on its velocity estimate, so the vehicle truly flies the
setpoint minus that estimate's error.  GNSS holds the position estimate near the truth, and most of
the velocity error never reaches it: on PX4 v1.17 SITL (SIH, 12 flights) the position took up 0.41
of the velocity error, pulled back over 1.8 s, and the velocity minus the position's rate correlated
0.8-0.95 with the velocity error (docs/results.md).  This observer integrates the reported velocity
less its error estimate and drives the error so that the integral follows the reported position: a
second-order loop, so the position's sample noise is filtered twice.

Where the GNSS receiver's own velocity comes down the link (GPS_RAW_INT), the error is read more
directly: the reported velocity less the receiver's, low-passed.  On the same SIH flights that
left 0.04-0.07 m/s of the error where the position-based observer left 0.07-0.16 (docs/results.md).
Pure: time comes in.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from lander.config import VelocityErrorConfig
from lander.telemetry import Telemetry

Vec = NDArray[np.float64]

_MAX_STEP_S = 0.5  # a longer telemetry gap restarts the integral (the link was out)


class VelocityErrorSource(Protocol):
    def observe(self, tel: Telemetry) -> Vec:
        """The horizontal velocity error after this telemetry sample (NED, down 0), m/s."""
        ...


def _bounded(error_ne_mps: Vec, max_mps: float) -> Vec:
    size = float(np.hypot(*error_ne_mps))
    if not math.isfinite(size):
        return np.zeros(2)
    return error_ne_mps * (max_mps / size) if size > max_mps else error_ne_mps


def make_velocity_error_observer(cfg: VelocityErrorConfig) -> VelocityErrorSource:
    return GnssVelocityErrorObserver(cfg) if cfg.source == "gnss" else VelocityErrorObserver(cfg)


class _Observer:
    def __init__(self, cfg: VelocityErrorConfig) -> None:
        self.cfg = cfg
        self.error_ne_mps = np.zeros(2)
        self._time_s: float | None = None

    def error_ned_mps(self) -> Vec:
        """The horizontal velocity error now (down: none estimated), m/s."""
        return np.array([self.error_ne_mps[0], self.error_ne_mps[1], 0.0])


class VelocityErrorObserver(_Observer):
    """The error read from the reported velocity against the reported position's rate."""

    def __init__(self, cfg: VelocityErrorConfig) -> None:
        super().__init__(cfg)
        self._position_ne_m: Vec | None = None

    def observe(self, tel: Telemetry) -> Vec:
        return self.update(
            tel.time_s,
            np.asarray(tel.position_ned_m, np.float64),
            np.asarray(tel.velocity_ned_mps, np.float64),
        )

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
        self.error_ne_mps = _bounded(self.error_ne_mps - w * w * dt * innovation, self.cfg.max_mps)
        return self.error_ned_mps()


class GnssVelocityErrorObserver(_Observer):
    """The error read as the reported velocity less the GNSS receiver's, low-passed: one step per
    new receiver velocity, paired with the reported velocity of the same tick (both arrive within
    a few milliseconds of their samples).  With no fresh receiver velocity the estimate decays."""

    def __init__(self, cfg: VelocityErrorConfig) -> None:
        super().__init__(cfg)
        self._gnss_time_s: float | None = None

    def observe(self, tel: Telemetry) -> Vec:
        if not self.cfg.enabled:
            return self.error_ned_mps()
        tau = self.cfg.gnss_time_constant_s
        g, fix_s = tel.gnss_velocity_ne_mps, tel.gnss_time_s
        if g is None or fix_s is None or not (math.isfinite(g[0]) and math.isfinite(g[1])):
            fix_s = None
        elif tel.time_s - fix_s > self.cfg.gnss_max_age_s:
            fix_s = None  # stale
        if g is not None and fix_s is not None:
            if fix_s != self._gnss_time_s:  # a new fix: one step of the low-pass
                dt = tau if self._gnss_time_s is None else min(fix_s - self._gnss_time_s, 4.0 * tau)
                self._gnss_time_s = fix_s
                if dt > 0.0:
                    innovation = np.asarray(tel.velocity_ned_mps[:2], np.float64) - np.asarray(g, np.float64)
                    step = (1.0 - math.exp(-dt / tau)) * (innovation - self.error_ne_mps)
                    self.error_ne_mps = _bounded(self.error_ne_mps + step, self.cfg.max_mps)
        elif self._time_s is not None:
            # no receiver velocity to read it from: trust the autopilot's own again, gradually
            dt = max(tel.time_s - self._time_s, 0.0)
            self.error_ne_mps = self.error_ne_mps * math.exp(-dt / tau)
        self._time_s = tel.time_s
        return self.error_ned_mps()
