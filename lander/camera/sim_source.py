"""The simulated camera: renders the true world of the fake vehicle at its frame rate, in real time.

Each frame is exposed at ``t`` (its capture stamp) and delivered ``sim.camera.latency_s`` later, as
a USB camera's pipeline would; frame drops and freezes come from the flight's fault schedule
(:mod:`lander.sim.faults`, the one the fake autopilot reads).  A freeze repeats
the last image bit for bit, as a stuck driver buffer does.  With ``camera.pixel_format: mjpeg`` it
is a camera that sends MJPEG: each frame comes with the JPEG it was decoded from.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from lander.camera.base import Frame
from lander.clock import Clock
from lander.config import MissionConfig
from lander.sim.camera import CameraView, PadRenderer, as_delivered
from lander.sim.faults import FaultSchedule
from lander.sim.world import render_view


class SimCameraSource:
    def __init__(
        self,
        mission: MissionConfig,
        view: Callable[[], CameraView],
        sim_time_s: Callable[[], float],
        clock: Clock,
        seed: int,
        faults: FaultSchedule | None = None,
    ) -> None:
        assert mission.sim is not None
        self._faults = faults or FaultSchedule(mission.sim.faults)
        self._mission = mission
        self._sim = mission.sim
        self._view = view
        self._sim_time_s = sim_time_s
        self._clock = clock
        self._renderer = PadRenderer.for_mission(mission, seed + 7)
        self._rng = np.random.default_rng(seed + 11)
        self.frame_period_s = 1.0 / mission.camera.frame_rate_hz
        self._next_s: float | None = None
        self._sequence = 0
        self._last_image: NDArray[np.uint8] | None = None
        self._last_jpeg: bytes | None = None
        self._pending: deque[tuple[float, float, NDArray[np.uint8], bytes | None]] = deque()

    def open(self) -> None:
        self._next_s = self._clock.now_s()

    def inject_freeze(self, for_s: float) -> None:
        """From now on, repeat the last image for ``for_s`` seconds of sim time."""
        self._faults.inject_freeze(self._sim_time_s(), for_s)

    def read(self) -> Frame | None:
        faults = self._faults
        latency_s = self._sim.camera.latency_s + faults.extra_latency_s
        while True:
            assert self._next_s is not None
            now = self._clock.now_s()
            if self._pending and self._pending[0][0] <= now:
                _, capture_s, image, jpeg = self._pending.popleft()
                self._sequence += 1
                return Frame(image, capture_s, self._clock.now_s(), self._sequence, jpeg)
            if now >= self._next_s:
                # Exposures keep their rhythm while earlier frames are still in the pipe.
                self._next_s = max(self._next_s + self.frame_period_s, now - self.frame_period_s)
                if faults.frame_dropped(self._rng):
                    continue
                if faults.camera_frozen(self._sim_time_s()) and self._last_image is not None:
                    image, jpeg = self._last_image, self._last_jpeg
                else:
                    rendered = render_view(self._renderer, self._sim, self._view(), self._rng)
                    image, jpeg = as_delivered(rendered, self._mission)
                    self._last_image, self._last_jpeg = image, jpeg
                self._pending.append((now + latency_s, now, image, jpeg))
                continue
            wake = self._next_s if not self._pending else min(self._next_s, self._pending[0][0])
            time.sleep(max(wake - now, 0.0))

    def close(self) -> None:
        pass
