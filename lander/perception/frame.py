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

    def process(self, image: NDArray[np.uint8], capture_time_s: float, attitude: Attitude | None) -> FrameResult:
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
