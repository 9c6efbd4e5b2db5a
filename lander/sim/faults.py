"""Every fault a simulated flight can suffer, and when: the one schedule both runners read.

``sim.faults`` of the mission, plus faults injected while flying (tests, demos), on the simulator's
time.  The world reads the estimator's faults (velocity bias, position reset, battery), the fake
autopilot the pilot's takeover and the link's silence, and the simulated camera — the lockstep
runner's or the live one's — frame drops, freezes and extra latency.  No clock: time comes in.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from lander.config import SimFaultsConfig

Vec = NDArray[np.float64]


class FaultSchedule:
    def __init__(self, faults: SimFaultsConfig) -> None:
        self.cfg = faults
        self._freeze_until_s: float | None = None
        self._link_down_until_s: float | None = None
        self._pilot_taken_over = False

    # ------------------------------------------------------------------ the camera
    @property
    def extra_latency_s(self) -> float:
        return self.cfg.extra_latency_s

    def frame_dropped(self, rng: np.random.Generator) -> bool:
        """One draw per exposure, whether or not drops are configured (the draw keeps runs
        with and without drops on the same random stream)."""
        return bool(rng.random() < self.cfg.frame_drop_prob)

    def camera_frozen(self, time_s: float) -> bool:
        f = self.cfg
        if self._freeze_until_s is not None and time_s < self._freeze_until_s:
            return True
        return f.camera_freeze_at_s is not None and (
            f.camera_freeze_at_s <= time_s < f.camera_freeze_at_s + f.camera_freeze_for_s
        )

    def inject_freeze(self, time_s: float, for_s: float) -> None:
        self._freeze_until_s = time_s + for_s

    # ------------------------------------------------------------------ the autopilot and link
    def pilot_takes_over(self, time_s: float) -> bool:
        """True once, at the first step at or after ``pilot_takeover_at_s``."""
        at = self.cfg.pilot_takeover_at_s
        if self._pilot_taken_over or at is None or time_s < at:
            return False
        self._pilot_taken_over = True
        return True

    def inject_pilot_takeover(self) -> None:
        self._pilot_taken_over = True  # the injected takeover is the flight's one

    def link_down(self, time_s: float) -> bool:
        f = self.cfg
        if self._link_down_until_s is not None and time_s < self._link_down_until_s:
            return True
        return (
            f.link_drop_at_s is not None and f.link_drop_at_s <= time_s < f.link_drop_at_s + f.link_drop_for_s
        )

    def inject_link_drop(self, time_s: float, for_s: float) -> None:
        self._link_down_until_s = time_s + for_s

    # ------------------------------------------------------------------ the estimator and battery
    def velocity_bias_ned_mps(self) -> Vec:
        b = self.cfg.velocity_bias_ned_mps
        return np.array([b[0], b[1], 0.0])

    def position_reset_between(self, start_s: float, end_s: float) -> Vec | None:
        """The jump of the position estimate if it happens in (start, end]."""
        at = self.cfg.position_reset_at_s
        if at is not None and start_s < at <= end_s:
            return np.asarray(self.cfg.position_reset_ned_m, np.float64)
        return None

    def battery_drain(self, dt_s: float) -> float:
        return self.cfg.battery_drain_per_s * dt_s
