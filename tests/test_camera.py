"""The OpenCV camera source: video files, an MJPEG camera's own bytes, damaged frames, bad sources."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from lander.camera.base import CameraError, decode_jpeg_grey
from lander.camera.opencv_source import OpenCvSource
from lander.clock import MonotonicClock
from lander.config import CameraConfig


def _pattern(i: int) -> np.ndarray[Any, np.dtype[np.uint8]]:
    img = np.full((48, 64), 40, np.uint8)
    img[8:40, 8 + 4 * i : 24 + 4 * i] = 220  # a bright block that moves each frame
    return img


def test_a_video_file_plays_as_grey_frames_in_order(tmp_path: Path) -> None:
    path = tmp_path / "flight.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 100.0, (64, 48))
    for i in range(5):
        writer.write(cv2.cvtColor(_pattern(i), cv2.COLOR_GRAY2BGR))
    writer.release()
    source = OpenCvSource(CameraConfig(source=str(path)), MonotonicClock())
    source.open()
    frames = []
    while (frame := source.read()) is not None:
        frames.append(frame)
    source.close()
    assert [f.sequence for f in frames] == [1, 2, 3, 4, 5]
    assert source.frame_period_s == pytest.approx(0.01)
    for i, f in enumerate(frames):
        assert f.image.shape == (48, 64) and f.image.dtype == np.uint8 and f.jpeg is None
        assert np.abs(f.image.astype(int) - _pattern(i)).mean() < 4.0  # the file's own JPEG loss


class _Driver:
    """What cv2.VideoCapture hands over with CONVERT_RGB off on an MJPEG camera: one row of bytes."""

    def __init__(self, payloads: list[bytes]) -> None:
        self._payloads = payloads

    def read(self) -> tuple[bool, Any]:
        if not self._payloads:
            return False, None
        return True, np.frombuffer(self._payloads.pop(0), np.uint8).reshape(1, -1)

    def release(self) -> None:
        pass


def test_an_mjpeg_camera_keeps_its_bytes_and_a_damaged_frame_is_skipped() -> None:
    jpegs = [cv2.imencode(".jpg", _pattern(i))[1].tobytes() for i in range(2)]
    source = OpenCvSource(CameraConfig(source="0", pixel_format="mjpeg"), MonotonicClock())
    source._cap = _Driver([jpegs[0], b"\xff\xd8 a USB hiccup", jpegs[1]])  # type: ignore[assignment]
    first = source.read()
    second = source.read()
    assert first is not None and second is not None
    assert first.jpeg == jpegs[0] and second.jpeg == jpegs[1]
    # the image perception gets is exactly what replay will decode from the recorded bytes
    assert np.array_equal(first.image, decode_jpeg_grey(jpegs[0]))
    assert (first.sequence, second.sequence, source.corrupt_frames) == (1, 2, 1)
    assert source.read() is None  # the driver ended


def test_a_source_that_is_not_there_says_so(tmp_path: Path) -> None:
    source = OpenCvSource(CameraConfig(source=str(tmp_path / "nothing.avi")), MonotonicClock())
    with pytest.raises(CameraError, match="neither a device, a pipeline nor a file"):
        source.open()
