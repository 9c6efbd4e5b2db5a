"""OpenCV ``VideoCapture`` sources: a device (index or /dev/videoN), a GStreamer pipeline, a video file.

The only module that opens ``cv2.VideoCapture``.  A video file is played at its own frame rate, so a
recorded flight video can stand in for the camera.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from lander.camera.base import CameraError, Frame, decode_jpeg_grey
from lander.clock import Clock
from lander.config import CameraConfig


class OpenCvSource:
    def __init__(
        self, camera: CameraConfig, clock: Clock, exposure: float | None = None, paced: bool = True
    ) -> None:
        self._cfg = camera
        self._paced = paced  # a video file at its own frame rate; unpaced, as fast as it decodes
        self._clock = clock
        self._exposure = exposure
        self._cap: cv2.VideoCapture | None = None
        self._is_file = False
        self._next_due_s: float | None = None
        self._sequence = 0
        self.corrupt_frames = 0
        self.frame_period_s = 1.0 / camera.frame_rate_hz

    def open(self) -> None:
        source = self._cfg.source
        intr = self._cfg.intrinsics
        if source.isdigit():
            cap = cv2.VideoCapture(int(source), cv2.CAP_V4L2)
        elif "!" in source:
            cap = cv2.VideoCapture(source, cv2.CAP_GSTREAMER)
        elif source.startswith("/dev/video"):
            cap = cv2.VideoCapture(source, cv2.CAP_V4L2)
        else:
            if not Path(source).is_file():
                raise CameraError(f"camera source {source!r} is neither a device, a pipeline nor a file")
            cap = cv2.VideoCapture(source)
            self._is_file = True
        if not cap.isOpened():
            raise CameraError(f"camera source {source!r} could not be opened")
        if self._is_file:
            fps = float(cap.get(cv2.CAP_PROP_FPS))
            if fps > 0.0:
                self.frame_period_s = 1.0 / fps
        else:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, intr.width_px)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, intr.height_px)
            cap.set(cv2.CAP_PROP_FPS, self._cfg.frame_rate_hz)
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # newest frame, not a queue of old ones
            if self._cfg.pixel_format == "mjpeg":
                # The driver then hands over the camera's JPEG as it came (one row of bytes):
                # we decode it to grey ourselves and the recorder stores the bytes.
                cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*"MJPG"))
                cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
            if self._exposure is not None:
                cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, 1)
                cap.set(cv2.CAP_PROP_EXPOSURE, self._exposure)
        self._cap = cap

    def read(self) -> Frame | None:
        while self._cap is not None:
            if self._is_file and self._paced:
                now = self._clock.now_s()
                if self._next_due_s is None:
                    self._next_due_s = now
                if self._next_due_s > now:
                    time.sleep(self._next_due_s - now)
                self._next_due_s += self.frame_period_s
            ok, image = self._cap.read()
            if not ok or image is None:
                return None
            received = self._clock.now_s()
            frame = self._frame(np.asarray(image, np.uint8), received)
            if frame is not None:
                return frame
            self.corrupt_frames += 1  # a damaged JPEG (a USB hiccup): skip it, as the camera did
        return None

    def _frame(self, image: np.ndarray[Any, np.dtype[np.uint8]], received_s: float) -> Frame | None:
        jpeg = None
        if self._cfg.pixel_format == "mjpeg" and image.ndim == 2 and 1 in image.shape:
            # still encoded: the camera's MJPEG as it came
            jpeg = image.tobytes()
            decoded = decode_jpeg_grey(jpeg)
            if decoded is None:
                return None
            grey = decoded
        else:
            grey = np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image, np.uint8)
        self._sequence += 1
        # The driver gives no exposure time we can trust across backends: receipt is the stamp.
        return Frame(grey, received_s, received_s, self._sequence, jpeg)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None
