"""OpenCV's calibration over the kept views, its per-view errors, one pass of dropping views that
do not fit, and the quality gate that refuses a calibration not fit to fly with (with why)."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.calibration.board import BoardSpec
from lander.calibration.views import TILTED_DEG, View, ViewCollector

Mat = NDArray[np.float64]


@dataclass(frozen=True)
class Limits:
    max_rms_px: float = 1.0
    min_views: int = 10
    min_coverage: float = 0.5
    min_tilted: int = 3  # views tilted about each axis
    max_focal_std: float = 0.01  # of the focal length


@dataclass
class Calibration:
    size_px: tuple[int, int]
    camera_matrix: Mat
    distortion: NDArray[np.float64]  # k1 k2 p1 p2 k3
    rms_px: float
    per_view_px: list[tuple[int, float]]  # (frame index, RMS reprojection error)
    std_intrinsics: NDArray[np.float64]  # fx fy cx cy k1 k2 p1 p2 k3 (one standard deviation)
    dropped: list[tuple[int, float]] = field(default_factory=list)  # views that did not fit
    coverage: float = 0.0
    tilted: tuple[int, int] = (0, 0)

    @property
    def fx_px(self) -> float:
        return float(self.camera_matrix[0, 0])

    @property
    def fy_px(self) -> float:
        return float(self.camera_matrix[1, 1])

    def lines(self) -> list[str]:
        k = self.camera_matrix
        s = self.std_intrinsics
        d = ", ".join(f"{v:+.4f}" for v in self.distortion)
        out = [
            f"RMS reprojection error {self.rms_px:.3f} px over {len(self.per_view_px)} views",
            f"fx {k[0, 0]:.2f} ± {s[0]:.2f} px, fy {k[1, 1]:.2f} ± {s[1]:.2f} px, "
            f"cx {k[0, 2]:.2f} ± {s[2]:.2f} px, cy {k[1, 2]:.2f} ± {s[3]:.2f} px",
            f"distortion (k1 k2 p1 p2 k3): {d}",
            "per view (frame: px): " + ", ".join(f"{i}: {e:.2f}" for i, e in self.per_view_px),
        ]
        if self.dropped:
            out.append(
                "dropped as not fitting the others (frame: px): "
                + ", ".join(f"{i}: {e:.2f}" for i, e in self.dropped)
            )
        return out


class CalibrationError(ValueError):
    """Too few views to calibrate at all."""


def _solve(
    spec: BoardSpec, views: list[View], size_px: tuple[int, int], flags: int
) -> tuple[float, Mat, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    board = spec.board()
    objects, images = [], []
    for v in views:
        # charuco corners are one array, not the markers' list the stubs expect
        obj, img = board.matchImagePoints(v.corners_px.reshape(-1, 1, 2), v.ids.reshape(-1, 1))  # type: ignore[call-overload]
        objects.append(obj.astype(np.float32))
        images.append(img.astype(np.float32))
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-9)
    rms, k, d, _, _, std_in, _, per_view = cv2.calibrateCameraExtended(  # type: ignore[call-overload]
        objects, images, size_px, None, None, flags=flags, criteria=criteria
    )
    return (
        float(rms),
        np.asarray(k, np.float64),
        np.asarray(d, np.float64).ravel(),
        std_in.ravel(),
        per_view.ravel(),
    )


def calibrate(collector: ViewCollector, fix_k3: bool = True) -> Calibration:
    """Calibrate on every kept view; drop the views whose error is over three times the median
    (a board that bent, a frame torn by the rolling shutter) and calibrate again once."""
    views = list(collector.views)
    if len(views) < 4:
        raise CalibrationError(f"{len(views)} views kept: at least 4 are needed to calibrate at all")
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rms, k, d, std, per_view = _solve(collector.spec, views, collector.size_px, flags)
    limit = max(3.0 * float(np.median(per_view)), 0.5)
    dropped = [(v.index, float(e)) for v, e in zip(views, per_view, strict=True) if e > limit]
    if dropped and len(views) - len(dropped) >= 4:
        views = [v for v, e in zip(views, per_view, strict=True) if e <= limit]
        rms, k, d, std, per_view = _solve(collector.spec, views, collector.size_px, flags)
    else:
        dropped = []
    d = np.concatenate([d, np.zeros(max(5 - len(d), 0))])[:5]
    return Calibration(
        collector.size_px,
        k,
        d,
        rms,
        [(v.index, float(e)) for v, e in zip(views, per_view, strict=True)],
        np.concatenate([std, np.zeros(max(9 - len(std), 0))])[:9],
        dropped,
        collector.coverage,
        collector.tilt_variety(),
    )


def problems(cal: Calibration, limits: Limits) -> list[str]:
    """Why this calibration should not be flown with; empty when it can be."""
    out = []
    if cal.rms_px > limits.max_rms_px:
        out.append(
            f"RMS reprojection error {cal.rms_px:.2f} px is over {limits.max_rms_px:.2f} px: "
            "a board that is not flat, blurred frames, or the wrong board dimensions"
        )
    if len(cal.per_view_px) < limits.min_views:
        out.append(
            f"{len(cal.per_view_px)} views used, {limits.min_views} needed: show the board in more places"
        )
    if cal.coverage < limits.min_coverage:
        out.append(
            f"the corners reached {cal.coverage:.0%} of the image, {limits.min_coverage:.0%} needed: "
            "take the board to the image's edges and corners, where distortion is largest"
        )
    tx, ty = cal.tilted
    if tx < limits.min_tilted or ty < limits.min_tilted:
        out.append(
            f"{tx} views tilted about x and {ty} about y by {TILTED_DEG:.0f}° or more, "
            f"{limits.min_tilted} of each needed: without tilt the focal length is not observable"
        )
    focal_std = max(cal.std_intrinsics[0] / cal.fx_px, cal.std_intrinsics[1] / cal.fy_px)
    if focal_std > limits.max_focal_std:
        out.append(
            f"the focal length is uncertain to {focal_std:.1%} (limit {limits.max_focal_std:.0%}): tilt more"
        )
    return out
