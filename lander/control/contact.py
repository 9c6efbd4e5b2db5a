"""First ground contact, seen from the vehicle's side: commanded down, yet no longer descending.

The autopilot's land detector is seconds late (PX4 SITL: 1.5-5.5 s after contact) and, on a
moving roof or while the vehicle is commanded to tilt, may never trigger at all (ArduPilot).
From contact on, the pipeline commands no horizontal motion relative to what the feet stand on,
and disarms as soon as the autopilot allows.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class ContactConfig:
    commanded_down_min_mps: float = 0.4  # only while we push down this hard
    vertical_speed_max_mps: float = 0.15  # and the vehicle sinks slower than this
    height_max_m: float = 0.4  # within this height over the pad (its estimate), when known
    confirm_s: float = 0.2  # for this long


class ContactDetector:
    """Fed once a tick; True once contact has held for ``confirm_s``."""

    def __init__(self, cfg: ContactConfig | None = None) -> None:
        self.cfg = cfg or ContactConfig()
        self._since_s: float | None = None

    def reset(self) -> None:
        self._since_s = None

    def step(
        self, time_s: float, commanded_down_mps: float, vertical_speed_mps: float, height_m: float | None
    ) -> bool:
        c = self.cfg
        candidate = (
            commanded_down_mps >= c.commanded_down_min_mps
            and vertical_speed_mps <= c.vertical_speed_max_mps
            and (height_m is None or height_m <= c.height_max_m)
        )
        if not candidate:
            self._since_s = None
            return False
        if self._since_s is None:
            self._since_s = time_s
        return time_s - self._since_s >= c.confirm_s
