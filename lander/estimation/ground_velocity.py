"""The vehicle's velocity over a standing pad, from the camera alone.

Each accepted fix puts the pad at an offset from the vehicle (NED, at the frame's capture).  While
the pad stands still, that offset changes only because the vehicle moves: the slope of a short
window of offsets, negated, is the vehicle's velocity over the ground, with none of the
autopilot's velocity error in it (the pad estimate's own velocity does carry it: the filter
takes a slow error for pad motion).  Delegate mode can give it to the autopilot's estimator
(``controller.delegate.velocity_aid``, docs/delegate.md).  Pure: no I/O, no clock.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class GroundVelocity:
    time_s: float  # the window's mean capture time: when the slope holds
    velocity_ned_mps: Vec
    sd_mps: float  # the slope's standard deviation, from the offsets' horizontal scatter about it
    height_m: float  # the pad's mean depth below the vehicle over the window


class GroundVelocityWindow:
    """A least-squares slope through the last ``window_s`` of fix offsets.

    A gap over ``max_gap_s`` between fixes starts the window again (the slope must not bridge a
    loss), and fewer than ``min_fixes`` give nothing."""

    def __init__(self, window_s: float, min_fixes: int = 4, max_gap_s: float = 0.15) -> None:
        self.window_s = window_s
        self.min_fixes = max(3, min_fixes)
        self.max_gap_s = max_gap_s
        self._fixes: deque[tuple[float, Vec]] = deque()

    def add(self, capture_time_s: float, offset_ned_m: Vec) -> None:
        """A fix that puts the pad ``offset_ned_m`` from the vehicle (pad minus vehicle)."""
        offset = np.asarray(offset_ned_m, np.float64)
        if not np.all(np.isfinite(offset)):
            return
        if self._fixes:
            last_s = self._fixes[-1][0]
            if capture_time_s <= last_s:
                return
            if capture_time_s - last_s > self.max_gap_s:
                self._fixes.clear()
        self._fixes.append((capture_time_s, offset))
        while self._fixes and capture_time_s - self._fixes[0][0] > self.window_s:
            self._fixes.popleft()

    def velocity(self) -> GroundVelocity | None:
        """The vehicle's velocity over the pad from the window; None while it holds too little."""
        if len(self._fixes) < self.min_fixes:
            return None
        times = np.array([t for t, _ in self._fixes])
        offsets = np.array([o for _, o in self._fixes])
        t_mean = float(times.mean())
        dt = times - t_mean
        spread = float(dt @ dt)
        if spread <= 1e-9:
            return None
        o_mean = offsets.mean(axis=0)
        slope = (dt @ (offsets - o_mean)) / spread
        residuals = offsets - o_mean - np.outer(dt, slope)
        dof = max(1, len(times) - 2)
        residual_sd_m = float(np.sqrt(np.sum(residuals[:, :2] ** 2) / (2 * dof)))
        velocity = -slope  # the pad's offset shrinks as the vehicle moves towards it
        sd_mps = residual_sd_m / float(np.sqrt(spread))
        if not (np.all(np.isfinite(velocity)) and np.isfinite(sd_mps)):
            return None
        return GroundVelocity(t_mean, velocity, sd_mps, float(o_mean[2]))
