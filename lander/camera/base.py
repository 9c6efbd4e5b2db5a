"""A frame with its capture timestamp, the frame-source protocol, and camera errors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, slots=True)
class Frame:
    """One image.  ``capture_time_s`` is when it was exposed, ``received_s`` when lander got it."""

    image: NDArray[np.uint8]
    capture_time_s: float
    received_s: float
    sequence: int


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
