"""ArUco marker detection tuned for a downward camera over a known pad.

Choices (measured in docs/perception.md): a single 15 px adaptive-threshold window instead of
OpenCV's 3..23 px sweep (same reach, far less time), a dictionary holding only the pad's codes (no
foreign ids), and sub-pixel corners in two steps.  OpenCV's contour-fitted corners sit inside the
black square by an amount that varies from frame to frame (0.4 px on average on our frames, but
its tails are 3.5-4 % of range on the 16-18 px markers seen at 7-8 m), so they are moved out by
``corner_bias_px`` and then our edge fit, centred on the edge by that first step, measures each
edge from its intensity profiles.  ``cornerSubPix`` cannot shrink its window to such small
markers without snapping to the inner bits.
"""

from __future__ import annotations

import math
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
    "edges": cv2.aruco.CORNER_REFINE_CONTOUR,  # then ours, from those corners
}


_NEXT = [1, 2, 3, 0]  # corner i's successor and predecessor around a quad
_PREV = [3, 0, 1, 2]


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
    return params


_ACROSS = 7  # samples across an edge (7 and 13 measured alike)
_ALONG = 8  # profiles along an edge (8 and 16 measured alike)
_S = np.linspace(0.12, 0.88, _ALONG)  # along the edge, clear of the corners
_U = np.linspace(-1.0, 1.0, _ACROSS)  # across it, in units of the reach
_ALONG_GRID = np.repeat(_S, _ACROSS)[:, None]
_ACROSS_GRID = np.tile(_U, _ALONG)[:, None]
_TRAPEZOID = np.ones(_ACROSS)
_TRAPEZOID[[0, -1]] = 0.5
# One product per profile: its inside level, its outside level (each averaged over the edge), area.
_PROFILE_WEIGHTS = np.stack(
    [np.eye(_ACROSS)[0] / _ALONG, np.eye(_ACROSS)[-1] / _ALONG, _TRAPEZOID], axis=1
).astype(np.float32)
_LINE_FIT = np.linalg.pinv(np.stack([np.ones(_ALONG), _S], axis=1)).T  # offset(s) = a + b·s
_RIGHT_NORMAL = np.array([1.0, -1.0])


def refine_corners_by_edges(
    grey: NDArray[np.uint8], corners: NDArray[np.float64], bits: int
) -> NDArray[np.float64]:
    """Sub-pixel corners from straight lines fitted to the four edges of each black square.

    ``corners`` is N×4×2, already close (OpenCV's contour corners moved out by the configured
    bias): each profile is centred on the edge, which is what makes it unbiased.  Along each edge
    intensity is sampled across it within ±0.45 of a marker cell, so neither the inner bits nor
    the neighbouring paper are reached.  The edge offset comes from each profile's area (below);
    a least-squares line per edge, intersected with its neighbour, gives the corner.  A marker keeps
    its input corners where an edge lacks contrast or the fit wanders.  All markers go through one
    ``remap`` and about thirty array calls: on this machine each costs 2-3 µs, so the count is what
    sets the price, not the number of markers.
    """
    c = corners
    d = c[:, _NEXT] - c
    length = np.hypot(d[..., 0], d[..., 1])
    # ArUco corners run clockwise in the image, so (dy, -dx) points out of the square
    nrm = d[..., ::-1] * _RIGHT_NORMAL / np.maximum(length, 1e-9)[..., None]
    cell = length.sum(axis=1) * (0.25 / (bits + 2))
    reach = np.minimum(np.maximum(0.45 * cell, 0.6), 3.0)[:, None, None]
    maps = c[:, :, None, :] + _ALONG_GRID * d[:, :, None, :] + _ACROSS_GRID * (nrm * reach)[:, :, None, :]
    maps = maps.astype(np.float32).reshape(-1, _ACROSS, 2)
    prof = cv2.remap(grey, maps, None, cv2.INTER_LINEAR).astype(np.float32)
    sums = (prof @ _PROFILE_WEIGHTS).reshape(c.shape[0], 4, _ALONG, 3)  # inside, outside, area
    levels = sums[..., :2].sum(axis=2)
    inner = levels[..., 0:1]
    contrast = levels[..., 1:2] - inner
    # a step edge at x on [-r, r] leaves a normalised-profile area of (r - x); a symmetric blur
    # keeps that area, so the edge is found where a half-contrast crossing would be biased
    area = (sums[..., 2] - (_ACROSS - 1) * inner) / np.maximum(contrast, 1e-6)
    off = reach * (1.0 - area * (2.0 / (_ACROSS - 1)))  # N×4×M along the outward normal
    ab = off @ _LINE_FIT
    p0 = c + ab[..., 0:1] * nrm
    dirv = d + ab[..., 1:2] * nrm
    pa, da = p0[:, _PREV], dirv[:, _PREV]
    r = p0 - pa
    det = da[..., 0] * dirv[..., 1] - da[..., 1] * dirv[..., 0]
    ok = np.abs(det) > 1e-6
    t = (r[..., 0] * dirv[..., 1] - r[..., 1] * dirv[..., 0]) / np.where(ok, det, 1.0)
    out = pa + t[..., None] * da
    ok &= (length >= 4.0) & (contrast[..., 0] > 20.0)
    ok &= np.abs(out - c).max(axis=2) <= np.maximum(2.0, 0.5 * cell)[:, None]
    return np.where(ok.all(axis=1)[:, None, None], out, c)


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
        # A few markers of four corners: plain float arithmetic costs a third of array calls.
        quads = [_moved_outward(c.reshape(4, 2).tolist(), self._bias_px) for c in corners]
        if self._edge_fit:
            quads = refine_corners_by_edges(grey, np.array(quads), self._bits).tolist()
        found: dict[int, MarkerDetection] = {}
        for quad, i in zip(quads, idx.ravel().tolist(), strict=True):
            marker_id = int(self._ids[int(i)])
            side = _mean_side(quad)
            # The same id twice means a reflection or a second pad: keep the larger one.
            if marker_id not in found or side > found[marker_id].side_px:
                found[marker_id] = MarkerDetection(marker_id, np.array(quad), side)
        return sorted(found.values(), key=lambda d: d.id)


def _moved_outward(quad: list[list[float]], bias_px: float) -> list[list[float]]:
    """One quad's corners moved ``bias_px`` outward across both of their edges.

    OpenCV's contour-refined corners sit inside the black square (the contour runs along the dark
    pixels' centres); across both edges that is √2·bias along the diagonal from the centre.
    """
    if bias_px == 0.0:
        return quad
    mx = sum(p[0] for p in quad) / 4.0
    my = sum(p[1] for p in quad) / 4.0
    k = bias_px * math.sqrt(2.0)
    out = []
    for x, y in quad:
        n = math.hypot(x - mx, y - my) or 1e-9
        out.append([x + (x - mx) / n * k, y + (y - my) / n * k])
    return out


def _mean_side(quad: list[list[float]]) -> float:
    return sum(math.dist(quad[i], quad[i - 1]) for i in range(4)) / 4.0
