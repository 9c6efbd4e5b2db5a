"""A frame with its capture timestamp, the frame-source protocol, camera errors, and MJPEG decoding."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, slots=True)
class Frame:
    """One image.  ``capture_time_s`` is when it was exposed, ``received_s`` when lander got it.

    ``jpeg`` is the camera's own JPEG of ``image`` when it sends MJPEG: the recorder stores those
    bytes as they are (no second encoding), and replay decodes them back to ``image`` exactly.
    """

    image: NDArray[np.uint8]
    capture_time_s: float
    received_s: float
    sequence: int
    jpeg: bytes | None = None


def decode_jpeg_grey(data: bytes) -> NDArray[np.uint8] | None:
    """The grey image of a JPEG, or None if it is not one.  Camera sources and replay both decode
    with this, so a replayed frame is bit for bit the image perception was given."""
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
    return None if img is None else np.asarray(img, np.uint8)


class CameraError(Exception):
    """The camera cannot be opened or has stopped for good."""


class FrameSource(Protocol):
    """A blocking source of frames; :class:`lander.camera.capture.CameraCapture` reads it in a thread."""

    frame_period_s: float

    def open(self) -> None: ...
    def read(self) -> Frame | None:
        """The next frame, blocking until it is there; None when the source has ended or failed."""
        ...

    def close(self) -> None: ...
