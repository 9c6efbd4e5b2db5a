"""The autopilot's velocity shortfall, observed and made up for.

Measured on PX4 v1.17 SITL (SIH): in offboard, the vehicle flies 0.2-0.4 m/s short of a 1.3 m/s
setpoint for many seconds (its velocity integrator is slow against drag), so a P outer loop
trails a robot at 1 m/s by ~0.15 m.  The shortfall is the setpoint the autopilot was sent a
response time ago minus the velocity it reports, learnt (low-passed) only while the setpoint is
steady: in a turn or a speed change that gap is the inner loop's lag, not a shortfall.  It is
added to the next setpoint.
It sees no camera noise (unlike an integrator on the position error, which in the lockstep
simulator cost touchdown accuracy), and its inputs are the vehicle's own: no clock, no I/O.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class TrackingConfig:
    response_s: float = 0.4  # compare against the setpoint sent this long ago (the inner loop's lag)
    time_constant_s: float = 1.5  # low-pass of the shortfall
    limit_mps: float = 2.0  # made up for at most this much (the shortfall grows with speed)
    steady_within_mps: float = 0.35  # learn only while the setpoint changed less than this since


class VelocityShortfall:
    def __init__(self, cfg: TrackingConfig | None = None) -> None:
        self.cfg = cfg or TrackingConfig()
        self._sent: deque[tuple[float, float, float]] = deque(maxlen=128)
        self.estimate_mps = (0.0, 0.0)

    def reset(self) -> None:
        self._sent.clear()
        self.estimate_mps = (0.0, 0.0)

    def _sent_at(self, time_s: float) -> tuple[float, float] | None:
        best = None
        for t, n, e in self._sent:
            if t > time_s:
                break
            best = (n, e)
        return best

    def update(
        self, time_s: float, dt_s: float, velocity_mps: tuple[float, float], sent_mps: tuple[float, float]
    ) -> tuple[float, float]:
        """Feed the vehicle's reported velocity now and the setpoint sent last; the shortfall."""
        c = self.cfg
        earlier = self._sent_at(time_s - c.response_s)
        self._sent.append((time_s, sent_mps[0], sent_mps[1]))
        if earlier is None or not all(math.isfinite(v) for v in velocity_mps):
            return self.estimate_mps
        if math.hypot(sent_mps[0] - earlier[0], sent_mps[1] - earlier[1]) > c.steady_within_mps:
            return self.estimate_mps  # turning or accelerating: that gap is the inner loop's lag
        a = min(max(dt_s, 0.0) / c.time_constant_s, 1.0)
        n = self.estimate_mps[0] + a * (earlier[0] - velocity_mps[0] - self.estimate_mps[0])
        e = self.estimate_mps[1] + a * (earlier[1] - velocity_mps[1] - self.estimate_mps[1])
        size = math.hypot(n, e)
        if size > c.limit_mps:
            n, e = n * c.limit_mps / size, e * c.limit_mps / size
        self.estimate_mps = (n, e)
        return self.estimate_mps
