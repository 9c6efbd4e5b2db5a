"""Ground contact, seen from the vehicle's side: the first contact (commanded down, yet no longer
descending), and afterwards whether the vehicle rests on the roof or has climbed away.

The autopilot's land detector is seconds late (PX4 SITL: 1.5-5.5 s after contact) and, on a
moving roof or while the vehicle is commanded to tilt, may never trigger at all (ArduPilot).
From contact on, the pipeline commands no horizontal motion relative to what the feet stand on,
and disarms as soon as the autopilot allows.
"""

from __future__ import annotations

from collections import deque

from lander.config import GuardConfig


class ContactDetector:
    """Fed once a tick; True once contact has held for ``fsm.guards.contact_confirm_s``: pushed
    down at least ``contact_push_min_mps``, sinking slower than ``contact_sink_max_mps``, within
    ``contact_height_max_m`` of the pad when that is known."""

    def __init__(self, cfg: GuardConfig) -> None:
        self.cfg = cfg
        self._since_s: float | None = None

    def reset(self) -> None:
        self._since_s = None

    def step(
        self, time_s: float, commanded_down_mps: float, vertical_speed_mps: float, height_m: float | None
    ) -> bool:
        c = self.cfg
        candidate = (
            commanded_down_mps >= c.contact_push_min_mps
            and vertical_speed_mps <= c.contact_sink_max_mps
            and (height_m is None or height_m <= c.contact_height_max_m)
        )
        if not candidate:
            self._since_s = None
            return False
        if self._since_s is None:
            self._since_s = time_s
        return time_s - self._since_s >= c.contact_confirm_s


class SinkRate:
    """How fast the estimated position sinks (down positive, m/s), averaged over a trailing window.

    On the pad, the autopilot's estimator can report a descent that its own position does not make:
    PX4 SIH's EKF2 after contact read 0.1-0.4 m/s down for over 10 s while its position sank
    0.05-0.06 m/s (docs/results.md).  A vehicle truly flying down at the on-the-roof push moves its
    position as fast as its velocity says, so the position's rate tells the two apart.
    """

    def __init__(self, window_s: float = 1.0) -> None:
        self.window_s = window_s
        self._samples: deque[tuple[float, float]] = deque()

    def reset(self) -> None:
        self._samples.clear()

    def step(self, time_s: float, down_m: float) -> float | None:
        """The mean rate over the last ``window_s``; None until that much has been seen."""
        s = self._samples
        s.append((time_s, down_m))
        while len(s) > 2 and time_s - s[1][0] >= self.window_s:
            s.popleft()  # keep the newest sample that is at least a window old
        t0, d0 = s[0]
        if time_s - t0 < self.window_s:
            return None
        return (down_m - d0) / (time_s - t0)


class OnTheRoof:
    """After touchdown: how far the vehicle has climbed from where it touched down, and whether
    it rests there (its position steady while pressed down): only then is a forced disarm safe, since
    one in the air drops the vehicle, and a hover that looked like a touchdown must never get one."""

    def __init__(self, lift_off_m: float, max_sink_mps: float, window_s: float) -> None:
        self.lift_off_m = lift_off_m
        self.max_sink_mps = max_sink_mps
        self.touchdown_d_m: float | None = None  # the autopilot's down where it touched down
        self._sink = SinkRate(window_s)
        self._sink_mps: float | None = None
        self._down_m: float | None = None  # the last position stepped

    def touched_down(self, down_m: float) -> None:
        self.touchdown_d_m = down_m
        self._sink.reset()
        self._sink_mps = None
        self._down_m = down_m

    def risen_m(self, down_m: float) -> float | None:
        """Climbed since touchdown (m, up positive); None before any touchdown."""
        return None if self.touchdown_d_m is None else self.touchdown_d_m - down_m

    def step(self, time_s: float, down_m: float) -> None:
        """Fed every tick on the roof."""
        self._sink_mps = self._sink.step(time_s, down_m)
        self._down_m = down_m

    def resting(self) -> bool:
        """At the last position stepped: steady over a whole window, and not climbed away."""
        risen = None if self._down_m is None else self.risen_m(self._down_m)
        sink = self._sink_mps
        return (
            sink is not None
            and abs(sink) <= self.max_sink_mps
            and risen is not None
            and risen <= self.lift_off_m
        )
