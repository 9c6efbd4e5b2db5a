"""ArUco marker detection tuned for a downward camera over a known pad.

Choices (measured in docs/perception.md): a single 15 px adaptive-threshold window instead of
OpenCV's 3..23 px sweep (same reach, far less time), a dictionary holding only the pad's codes (no
foreign ids), and our own edge-fit corner refinement: OpenCV's contour corners sit about half a
pixel inside the black square, a bias that is 6 % of a 16 px marker's size (so 6 % of range at 8 m),
and its ``cornerSubPix`` window cannot shrink to such small markers without snapping to inner bits.
Fitting a line to each edge's half-contrast crossings and intersecting them is unbiased.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    """One decoded pad marker: its id and its four corners in pixels (ArUco order)."""

    id: int
    corners_px: NDArray[np.float64]  # 4×2

    @property
    def side_px(self) -> float:
        c = self.corners_px
        return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))


def detector_parameters(cfg: PerceptionConfig) -> cv2.aruco.DetectorParameters:
    params = cv2.aruco.DetectorParameters()
    params.adaptiveThreshWinSizeMin = cfg.adaptive_window_px
    params.adaptiveThreshWinSizeMax = cfg.adaptive_window_px
    params.adaptiveThreshWinSizeStep = 10
    params.minMarkerPerimeterRate = cfg.min_marker_perimeter_rate
    params.cornerRefinementMethod = _REFINEMENT[cfg.corner_refinement]
    params.cornerRefinementWinSize = 4
    params.relativeCornerRefinmentWinSize = 0.3
    params.cornerRefinementMaxIterations = 30
    params.cornerRefinementMinAccuracy = 0.05
    return params


_PROFILE_SAMPLES = 13


def refine_corners_by_edges(
    grey: NDArray[np.uint8], corners: NDArray[np.float64], bits: int
) -> NDArray[np.float64]:
    """Sub-pixel corners from straight lines fitted to the four edges of the black square.

    Along each edge, intensity is sampled across it (within ±0.45 of a marker cell, so neither the
    inner bits nor the neighbouring paper are reached); the half-contrast crossing of each profile
    is an edge point; a least-squares line through those points per edge, intersected with its
    neighbour, gives the corner.  Falls back to the input where an edge lacks contrast.
    """
    c = corners
    centre = c.mean(axis=0)
    a = c
    b = np.roll(c, -1, axis=0)
    d = b - a
    length = np.linalg.norm(d, axis=1)
    if np.any(length < 4.0):
        return c
    t = d / length[:, None]
    n = np.stack([t[:, 1], -t[:, 0]], axis=1)
    mid_edge = (a + b) / 2.0
    flip = np.sum(n * (mid_edge - centre), axis=1) < 0.0
    n[flip] *= -1.0  # outward normals
    cell = float(length.mean()) / (bits + 2)
    reach = float(np.clip(0.45 * cell, 0.6, 3.0))
    m = int(np.clip(length.mean() / 1.5, 4, 24))
    s = np.linspace(0.12, 0.88, m)
    base = a[:, None, :] + s[None, :, None] * d[:, None, :]  # 4×m×2
    offs = np.linspace(-reach, reach, _PROFILE_SAMPLES)
    pts = base[:, :, None, :] + offs[None, None, :, None] * n[:, None, None, :]  # 4×m×k×2
    flat = pts.reshape(-1, _PROFILE_SAMPLES, 2).astype(np.float32)
    prof = cv2.remap(grey, flat[..., 0], flat[..., 1], cv2.INTER_LINEAR).astype(np.float64)
    inner = prof[:, :2].mean(axis=1)
    outer = prof[:, -2:].mean(axis=1)
    contrast = outer - inner
    half = (inner + outer) / 2.0
    above = prof >= half[:, None]
    # first crossing from dark to light
    k = np.argmax(above[:, 1:] & ~above[:, :-1], axis=1)
    rows = np.arange(prof.shape[0])
    p0, p1 = prof[rows, k], prof[rows, k + 1]
    frac = np.where(p1 > p0, (half - p0) / np.maximum(p1 - p0, 1e-9), 0.5)
    off = offs[k] + frac * (offs[1] - offs[0])
    valid = (contrast > 20.0) & (above[rows, k + 1]) & (~above[rows, k])
    edge_pts = base.reshape(-1, 2) + off[:, None] * np.repeat(n, m, axis=0)
    lines = []
    for e in range(4):
        sel = valid[e * m : (e + 1) * m]
        if sel.sum() < 3:
            return c
        p = edge_pts[e * m : (e + 1) * m][sel]
        mu = p.mean(axis=0)
        _, _, vt = np.linalg.svd(p - mu, full_matrices=False)
        direction = vt[0]
        lines.append((mu, direction))
    out = np.empty_like(c)
    for i in range(4):
        (p1_, d1), (p2_, d2) = lines[i - 1], lines[i]
        mat = np.array([[d1[0], -d2[0]], [d1[1], -d2[1]]])
        det = np.linalg.det(mat)
        if abs(det) < 1e-6:
            return c
        s1, _ = np.linalg.solve(mat, p2_ - p1_)
        out[i] = p1_ + s1 * d1
    if np.max(np.linalg.norm(out - c, axis=1)) > max(2.0, 0.5 * cell):
        return c  # the fit wandered off: keep the detector's corners
    return out


class MarkerDetector:
    """Finds the pad's markers in a grey (or BGR) image."""

    def __init__(self, layout: PadLayout, cfg: PerceptionConfig) -> None:
        self._ids = np.asarray(layout.ids)
        dictionary = layout.restricted_dictionary()
        self._bits = int(dictionary.markerSize)
        self._edge_fit = cfg.corner_refinement == "edges"
        self._detector = cv2.aruco.ArucoDetector(dictionary, detector_parameters(cfg))

    def detect(self, image: NDArray[np.uint8]) -> list[MarkerDetection]:
        grey = image if image.ndim == 2 else np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), np.uint8)
        corners, idx, _ = self._detector.detectMarkers(grey)
        if idx is None:
            return []
        found: dict[int, MarkerDetection] = {}
        for c, i in zip(corners, idx.ravel(), strict=True):
            marker_id = int(self._ids[int(i)])
            pts = c.reshape(4, 2).astype(np.float64)
            if self._edge_fit:
                pts = refine_corners_by_edges(grey, pts, self._bits)
            det = MarkerDetection(marker_id, pts)
            # The same id twice means a reflection or a second pad: keep the larger one.
            if marker_id not in found or det.side_px > found[marker_id].side_px:
                found[marker_id] = det
        return sorted(found.values(), key=lambda d: d.id)
