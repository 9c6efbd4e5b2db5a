"""One frame through perception: detect the pad's markers, then the pad's pose."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lander.config import MissionConfig
from lander.frames import Attitude, CameraMount
from lander.perception.detector import MarkerDetection, MarkerDetector
from lander.perception.layout import PadLayout
from lander.perception.pose import PadFix, PadPoseEstimator, Rejection


@dataclass(frozen=True, slots=True)
class FrameResult:
    capture_time_s: float
    markers: tuple[MarkerDetection, ...]
    fix: PadFix | None
    rejection: Rejection | None


class Perception:
    """Detector plus pose estimator built from a mission config."""

    def __init__(self, mission: MissionConfig) -> None:
        self.layout = PadLayout.from_config(mission.pad)
        mount_cfg = mission.camera.mount
        self.mount = CameraMount.from_config(mount_cfg.position_frd_m, mount_cfg.tilt_rpy_deg)
        self.detector = MarkerDetector(self.layout, mission.perception)
        self.pose = PadPoseEstimator(self.layout, mission.camera.intrinsics, self.mount, mission.perception)

    def process(
        self, image: NDArray[np.uint8], capture_time_s: float, attitude: Attitude | None
    ) -> FrameResult:
        markers = self.detector.detect(image)
        return self.from_markers(markers, capture_time_s, attitude)

    def from_markers(
        self, markers: list[MarkerDetection], capture_time_s: float, attitude: Attitude | None
    ) -> FrameResult:
        if not markers:
            return FrameResult(capture_time_s, (), None, None)
        out = self.pose.estimate(markers, capture_time_s, attitude)
        if isinstance(out, Rejection):
            return FrameResult(capture_time_s, tuple(markers), None, out)
        return FrameResult(capture_time_s, tuple(markers), out, None)


class TrackingPerception:
    """:class:`Perception` that looks first where the pad was in the previous frame.

    Detection in a crop around the last markers costs a fraction of a full frame at altitude; when
    the crop finds nothing, the full frame is searched in the same call, so nothing is missed.
    """

    def __init__(self, perception: Perception, margin_px: int = 48) -> None:
        self.perception = perception
        self._margin_px = margin_px
        self._roi: tuple[int, int, int, int] | None = None

    def process(
        self, image: NDArray[np.uint8], capture_time_s: float, attitude: Attitude | None
    ) -> FrameResult:
        markers: list[MarkerDetection] = []
        if self._roi is not None:
            x0, y0, x1, y1 = self._roi
            found = self.perception.detector.detect(image[y0:y1, x0:x1])
            offset = np.array([x0, y0], np.float64)
            markers = [MarkerDetection(m.id, m.corners_px + offset) for m in found]
        if not markers:
            markers = self.perception.detector.detect(image)
        self._roi = self._roi_of(markers, image.shape[1], image.shape[0])
        return self.perception.from_markers(markers, capture_time_s, attitude)

    def _roi_of(
        self, markers: list[MarkerDetection], width: int, height: int
    ) -> tuple[int, int, int, int] | None:
        if not markers:
            return None
        pts = np.vstack([m.corners_px for m in markers])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        grow = max(float(np.max(hi - lo)), float(self._margin_px))
        x0 = int(max(lo[0] - grow, 0))
        y0 = int(max(lo[1] - grow, 0))
        x1 = int(min(hi[0] + grow, width))
        y1 = int(min(hi[1] + grow, height))
        if (x1 - x0) * (y1 - y0) > 0.6 * width * height:
            return None  # a crop that large saves nothing
        return (x0, y0, x1, y1)
