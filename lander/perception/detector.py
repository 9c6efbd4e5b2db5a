"""ArUco marker detection tuned for a downward camera over a known pad.

Choices (measured in docs/perception.md): a single 15 px adaptive-threshold window instead of
OpenCV's 3..23 px sweep (same reach, far less time), a dictionary holding only the pad's codes (no
foreign ids), and sub-pixel corners from OpenCV's contour fit refined by our edge fit
(:mod:`lander.perception.edges`).  ``cornerSubPix`` cannot shrink its window to the 16 px markers
seen at 8 m without snapping to the inner bits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.config import PerceptionConfig
from lander.perception.edges import refine_corners, warm_up
from lander.perception.layout import PadLayout

_REFINEMENT = {
    "none": cv2.aruco.CORNER_REFINE_NONE,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    "edges": cv2.aruco.CORNER_REFINE_CONTOUR,  # then ours, from those corners
}


@dataclass(frozen=True, slots=True)
class MarkerDetection:
    """One decoded pad marker: its id, its four corners in pixels (ArUco order) and its mean side."""

    id: int
    corners_px: NDArray[np.float64]  # 4×2
    side_px: float = -1.0  # computed from the corners unless the detector already has it

    def __post_init__(self) -> None:
        if self.side_px < 0.0:
            object.__setattr__(self, "side_px", _mean_side(self.corners_px.tolist()))


def detector_parameters(cfg: PerceptionConfig) -> cv2.aruco.DetectorParameters:
    params = cv2.aruco.DetectorParameters()
    params.adaptiveThreshWinSizeMin = cfg.adaptive_window_px
    params.adaptiveThreshWinSizeMax = cfg.adaptive_window_px
    params.adaptiveThreshWinSizeStep = 10
    params.minMarkerPerimeterRate = cfg.min_marker_perimeter_rate
    params.polygonalApproxAccuracyRate = cfg.polygon_approx_rate
    params.cornerRefinementMethod = _REFINEMENT[cfg.corner_refinement]
    params.cornerRefinementWinSize = 4
    params.relativeCornerRefinmentWinSize = 0.3
    params.cornerRefinementMaxIterations = 30
    params.cornerRefinementMinAccuracy = 0.05
    # The dictionary's own correction bits (the pad's codes decide how many are safe) apply in full.
    params.errorCorrectionRate = 1.0
    return params


class MarkerDetector:
    """Finds the pad's markers in a grey (or BGR) image."""

    def __init__(self, layout: PadLayout, cfg: PerceptionConfig) -> None:
        self._ids = np.asarray(layout.ids)
        dictionary = layout.restricted_dictionary(cfg.max_corrected_bits)
        self._bits = int(dictionary.markerSize)
        self._edge_fit = cfg.corner_refinement == "edges"
        self._bias_px = cfg.corner_bias_px
        self._detector = cv2.aruco.ArucoDetector(dictionary, detector_parameters(cfg))
        warm_up()

    def detect(self, image: NDArray[np.uint8]) -> list[MarkerDetection]:
        grey = image if image.ndim == 2 else np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), np.uint8)
        corners, idx, _ = self._detector.detectMarkers(grey)
        if idx is None or len(idx) == 0:
            return []
        stacked = np.asarray(corners, np.float64).reshape(-1, 4, 2)
        refined, sides = refine_corners(grey, stacked, self._bits, self._bias_px, self._edge_fit)
        found: dict[int, MarkerDetection] = {}
        for quad, i, side in zip(refined, idx.ravel().tolist(), sides.tolist(), strict=True):
            marker_id = int(self._ids[int(i)])
            # The same id twice means a reflection or a second pad: keep the larger one.
            if marker_id not in found or side > found[marker_id].side_px:
                found[marker_id] = MarkerDetection(marker_id, quad, side)
        return sorted(found.values(), key=lambda d: d.id)


def _mean_side(quad: list[list[float]]) -> float:
    return sum(math.dist(quad[i], quad[i - 1]) for i in range(4)) / 4.0
