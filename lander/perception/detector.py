"""ArUco marker detection tuned for a downward camera over a known pad.

Choices (measured in docs/perception.md): a single 15 px adaptive-threshold window instead of
OpenCV's 3..23 px sweep (same reach, far less time), a dictionary holding only the pad's codes (no
foreign ids), and our own edge-fit corner refinement: OpenCV's contour corners sit about half a
pixel inside the black square, a bias that is 6 % of a 16 px marker's size (so 6 % of range at 8 m),
and its ``cornerSubPix`` window cannot shrink to such small markers without snapping to inner bits.
Fitting a line to each edge's half-contrast crossings and intersecting them is unbiased.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.config import PerceptionConfig
from lander.perception.layout import PadLayout

_REFINEMENT = {
    "none": cv2.aruco.CORNER_REFINE_NONE,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    "edges": cv2.aruco.CORNER_REFINE_NONE,  # ours, after detection
}


@dataclass(frozen=True, slots=True)
class MarkerDetection:
    """One decoded pad marker: its id, its four corners in pixels (ArUco order) and its mean side."""

    id: int
    corners_px: NDArray[np.float64]  # 4×2
    side_px: float = field(init=False)

    def __post_init__(self) -> None:
        c = self.corners_px
        d = c[[1, 2, 3, 0]] - c
        object.__setattr__(self, "side_px", float(np.mean(np.sqrt(np.sum(d * d, axis=1)))))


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
    return params


_PROFILE_SAMPLES = 13
_SAMPLES_PER_EDGE = 16
_NEXT = [1, 2, 3, 0]
_PREV = [3, 0, 1, 2]


def refine_corners_by_edges(
    grey: NDArray[np.uint8], corners: NDArray[np.float64], bits: int
) -> NDArray[np.float64]:
    """Sub-pixel corners from straight lines fitted to the four edges of each black square.

    ``corners`` is N×4×2 (N markers, or one 4×2 marker).  Along each edge, intensity is sampled
    across it (within ±0.45 of a marker cell, so neither the inner bits nor the neighbouring paper
    are reached); the half-contrast crossing of each profile is an edge point; a least-squares line
    through those points per edge, intersected with its neighbour, gives the corner.  A marker keeps
    its input corners where an edge lacks contrast or the fit wanders.  All markers go through one
    ``remap`` and array arithmetic only: the per-marker Python loop cost more than detection.
    """
    single = corners.ndim == 2
    c = corners.reshape(-1, 4, 2)
    n_markers = c.shape[0]
    a = c
    d = c[:, _NEXT] - a  # N×4×2 edge vectors
    length = np.sqrt(np.sum(d * d, axis=2))  # N×4
    usable = np.all(length >= 4.0, axis=1)
    t = d / np.maximum(length, 1e-9)[..., None]
    normal = np.stack([t[..., 1], -t[..., 0]], axis=2)
    centre = c.mean(axis=1, keepdims=True)
    mid_edge = a + d / 2.0
    outward = np.sign(np.sum(normal * (mid_edge - centre), axis=2, keepdims=True))
    normal = normal * np.where(outward == 0.0, 1.0, outward)
    cell = length.mean(axis=1) / (bits + 2)  # N
    reach = np.clip(0.45 * cell, 0.6, 3.0)
    s = np.linspace(0.12, 0.88, _SAMPLES_PER_EDGE)
    base = a[:, :, None, :] + s[None, None, :, None] * d[:, :, None, :]  # N×4×m×2
    unit = np.linspace(-1.0, 1.0, _PROFILE_SAMPLES)
    offs = reach[:, None] * unit[None, :]  # N×k
    pts = base[:, :, :, None, :] + offs[:, None, None, :, None] * normal[:, :, None, None, :]
    flat = pts.reshape(-1, _PROFILE_SAMPLES, 2).astype(np.float32)
    prof = np.asarray(cv2.remap(grey, flat[..., 0], flat[..., 1], cv2.INTER_LINEAR), np.float64)
    inner = prof[:, :2].mean(axis=1)
    outer = prof[:, -2:].mean(axis=1)
    half = (inner + outer) / 2.0
    above = prof >= half[:, None]
    rising = above[:, 1:] & ~above[:, :-1]
    k = np.argmax(rising, axis=1)  # first crossing from dark to light
    rows = np.arange(prof.shape[0])
    p0, p1 = prof[rows, k], prof[rows, k + 1]
    frac = np.where(p1 > p0, (half - p0) / np.maximum(p1 - p0, 1e-9), 0.5)
    step = np.repeat(offs[:, 1] - offs[:, 0], 4 * _SAMPLES_PER_EDGE)
    start = np.repeat(offs[:, 0], 4 * _SAMPLES_PER_EDGE)
    off = start + (k + frac) * step
    valid = ((outer - inner) > 20.0) & rising[rows, k]
    normals = np.repeat(normal.reshape(-1, 2), _SAMPLES_PER_EDGE, axis=0)
    edge_pts = base.reshape(-1, 2) + off[:, None] * normals

    # Weighted line fit per edge (total least squares from the 2×2 scatter matrix).
    shape = (n_markers, 4, _SAMPLES_PER_EDGE)
    w = valid.reshape(shape).astype(np.float64)
    count = w.sum(axis=2)  # N×4
    px = edge_pts[:, 0].reshape(shape)
    py = edge_pts[:, 1].reshape(shape)
    safe = np.maximum(count, 1.0)
    mx = (w * px).sum(axis=2) / safe
    my = (w * py).sum(axis=2) / safe
    dx, dy = px - mx[..., None], py - my[..., None]
    sxx = (w * dx * dx).sum(axis=2)
    syy = (w * dy * dy).sum(axis=2)
    sxy = (w * dx * dy).sum(axis=2)
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)  # direction of largest spread
    ux, uy = np.cos(angle), np.sin(angle)

    # Corner i is where edge i-1 (ending at it) meets edge i (starting at it).
    ax, ay, bx, by = mx[:, _PREV], my[:, _PREV], mx, my
    aux, auy, bux, buy = ux[:, _PREV], uy[:, _PREV], ux, uy
    det = aux * (-buy) + bux * auy
    ok_det = np.abs(det) > 1e-6
    det = np.where(ok_det, det, 1.0)
    rx, ry = bx - ax, by - ay
    s1 = (rx * (-buy) + bux * ry) / det
    out = np.stack([ax + s1 * aux, ay + s1 * auy], axis=2)
    moved = np.sqrt(np.sum((out - c) ** 2, axis=2)).max(axis=1)
    good = (
        usable
        & np.all(count >= 3, axis=1)
        & np.all(ok_det, axis=1)
        & (moved <= np.maximum(2.0, 0.5 * cell))  # else the fit wandered off
    )
    result = np.where(good[:, None, None], out, c)
    return result[0] if single else result


def unbias_corners(corners: NDArray[np.float64], bias_px: float) -> NDArray[np.float64]:
    """Move each corner ``bias_px`` outward across both of its edges (N×4×2 in, N×4×2 out).

    OpenCV's contour-refined corners sit about half a pixel inside the black square (the contour
    runs along the dark pixels' centres); across both edges that is √2·bias along the diagonal.
    """
    centre = corners.mean(axis=1, keepdims=True)
    d = corners - centre
    n = np.sqrt(np.sum(d * d, axis=2, keepdims=True))
    out: NDArray[np.float64] = corners + d / np.maximum(n, 1e-9) * (bias_px * math.sqrt(2.0))
    return out


class MarkerDetector:
    """Finds the pad's markers in a grey (or BGR) image."""

    def __init__(self, layout: PadLayout, cfg: PerceptionConfig) -> None:
        self._ids = np.asarray(layout.ids)
        dictionary = layout.restricted_dictionary()
        self._bits = int(dictionary.markerSize)
        self._edge_fit = cfg.corner_refinement == "edges"
        self._bias_px = cfg.corner_bias_px
        self._detector = cv2.aruco.ArucoDetector(dictionary, detector_parameters(cfg))

    def detect(self, image: NDArray[np.uint8]) -> list[MarkerDetection]:
        grey = image if image.ndim == 2 else np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), np.uint8)
        corners, idx, _ = self._detector.detectMarkers(grey)
        if idx is None or len(idx) == 0:
            return []
        found: dict[int, MarkerDetection] = {}
        stacked = np.asarray(corners, np.float64).reshape(-1, 4, 2)
        if self._edge_fit:
            stacked = refine_corners_by_edges(grey, stacked, self._bits)
        elif self._bias_px:
            stacked = unbias_corners(stacked, self._bias_px)
        for pts, i in zip(stacked, idx.ravel(), strict=True):
            marker_id = int(self._ids[int(i)])
            det = MarkerDetection(marker_id, pts)
            # The same id twice means a reflection or a second pad: keep the larger one.
            if marker_id not in found or det.side_px > found[marker_id].side_px:
                found[marker_id] = det
        return sorted(found.values(), key=lambda d: d.id)
