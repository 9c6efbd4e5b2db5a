"""The vehicle's position as the integral of its own velocity estimate: the frame the pad lives in.

The autopilot's velocity loop closes on its velocity estimate, whose error (PX4 SITL: 0.1-0.3 m/s,
drifting over seconds) the vehicle therefore truly flies.  Its position estimate is pulled back by
GNSS, and jumps on a reset, so it is inconsistent with that velocity.  Placing the pad at
*dead-reckoned position + camera offset* instead makes the filtered pad velocity *pad velocity +
velocity error*: fed forward, it cancels the error exactly, the relative velocity is the true one,
and position resets never reach the relative loop.  Absolute tasks (geofence, search waypoint,
altitude holds) keep the autopilot's position.  With estimator.autopilot_velocity_error on, the
velocity integrated is the autopilot's less the error observed (velocity_error.py), and only what
the observer misses is left for the filter's velocity to carry.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]

_MAX_STEP_S = 0.5  # a longer telemetry gap integrates only this much (the link is then judged lost)


class DeadReckoning:
    def __init__(self) -> None:
        self.position_ned_m: Vec | None = None
        self._time_s: float | None = None
        self._velocity: Vec | None = None

    def update(self, time_s: float, position_ned_m: Vec, velocity_ned_mps: Vec) -> Vec:
        """Advance to a telemetry sample (the same sample again changes nothing)."""
        if self.position_ned_m is None or self._time_s is None or self._velocity is None:
            self.position_ned_m = position_ned_m.copy()
        elif time_s > self._time_s:
            dt = min(time_s - self._time_s, _MAX_STEP_S)
            self.position_ned_m = self.position_ned_m + 0.5 * (self._velocity + velocity_ned_mps) * dt
        else:
            return self.position_ned_m
        self._time_s = time_s
        self._velocity = velocity_ned_mps.copy()
        return self.position_ned_m
