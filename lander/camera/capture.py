"""Capture off the event loop: a thread reads the source, the newest good frame wins.

The thread also judges each frame, so a camera that stops delivering, or delivers garbage, is
known within a few frame periods: a wrong size, a blank (constant) image, or a frozen one (the
same bytes again, which is how a stuck driver buffer looks) never reaches perception.
"""

from __future__ import annotations

import asyncio
import threading
import zlib
from enum import StrEnum

import numpy as np
import structlog

from lander.camera.base import CameraError, Frame, FrameSource
from lander.clock import Clock

log = structlog.get_logger("lander.camera")

_STALL_PERIODS = 3.0
_FROZEN_REPEATS = 1  # one identical repeat: a real sensor's noise never repeats bit for bit


class CameraHealth(StrEnum):
    STARTING = "starting"
    OK = "ok"
    STALLED = "stalled"  # no frame for a few periods
    FROZEN = "frozen"  # the same image over and over
    GARBAGE = "garbage"  # wrong size or blank
    ENDED = "ended"  # the source closed (end of a video file, device gone)


class CameraCapture:
    def __init__(
        self,
        source: FrameSource,
        expected_shape: tuple[int, int],
        clock: Clock,
        loop: asyncio.AbstractEventLoop,
    ) -> None:
        self._source = source
        self._expected = expected_shape  # (height, width)
        self._clock = clock
        self._loop = loop
        self._latest: Frame | None = None
        self._lock = threading.Lock()
        self.new_frame = asyncio.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_good_s: float | None = None
        self._bad: CameraHealth | None = None
        self._last_crc: int | None = None
        self._repeats = 0
        self._ended = False
        self.frames_read = 0
        self.frames_rejected: dict[str, int] = {}

    def start(self) -> None:
        try:
            self._source.open()
        except CameraError:
            raise
        except Exception as exc:  # any driver failure is a camera error to the user
            raise CameraError(f"camera could not be opened: {exc}") from exc
        self._thread = threading.Thread(target=self._run, name="camera-capture", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._source.close()

    def _judge(self, frame: Frame) -> CameraHealth:
        img = frame.image
        if img is None or img.ndim not in (2, 3) or img.shape[:2] != self._expected:
            return CameraHealth.GARBAGE
        step = max(1, img.shape[0] // 32)
        sample = img[::step]
        if int(sample.max()) == int(sample.min()):
            return CameraHealth.GARBAGE
        crc = zlib.crc32(np.ascontiguousarray(sample).data)
        if crc == self._last_crc:
            self._repeats += 1
        else:
            self._repeats = 0
        self._last_crc = crc
        return CameraHealth.FROZEN if self._repeats >= _FROZEN_REPEATS else CameraHealth.OK

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                frame = self._source.read()
            except Exception as exc:  # a driver error ends capture, never the flight
                log.error("camera read failed", error=repr(exc))
                frame = None
            if frame is None:
                self._ended = True
                log.warning("camera source ended")
                self._loop.call_soon_threadsafe(self.new_frame.set)
                return
            self.frames_read += 1
            verdict = self._judge(frame)
            if verdict is not CameraHealth.OK:
                if self._bad is not verdict:
                    log.warning("camera frame rejected", reason=verdict.value)
                self._bad = verdict
                self.frames_rejected[verdict.value] = self.frames_rejected.get(verdict.value, 0) + 1
                continue
            if self._bad is not None:
                log.info("camera frames good again")
            self._bad = None
            with self._lock:
                self._latest = frame
                self._last_good_s = frame.received_s
            self._loop.call_soon_threadsafe(self.new_frame.set)

    def take(self) -> Frame | None:
        """The newest good frame not yet taken (older ones are dropped: newest wins)."""
        with self._lock:
            frame, self._latest = self._latest, None
        return frame

    def health(self) -> CameraHealth:
        if self._ended:
            return CameraHealth.ENDED
        now = self._clock.now_s()
        with self._lock:
            last = self._last_good_s
        if self._bad is not None:
            return self._bad
        if last is None:
            return CameraHealth.STARTING
        if now - last > _STALL_PERIODS * self._source.frame_period_s:
            return CameraHealth.STALLED
        return CameraHealth.OK
