"""Which camera frames become calibration views, and why the others do not.

A frame is kept when the board is found with enough corners, sharp enough, and unlike every view
kept so far (a new place in the image, a new distance or a new tilt).  What the views cover is
tracked for the guidance printed while capturing: the share of the image the corners have
reached (and which parts are missing) and the spread of tilts, which the focal length needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.calibration.board import BoardSpec, detector

Grey = NDArray[np.uint8]
GRID = (8, 6)  # coverage cells across and down the image
TILTED_DEG = 15.0  # a view this far from facing the camera counts as tilted


@dataclass(frozen=True)
class View:
    index: int  # frame number in its source
    corners_px: NDArray[np.float32]  # (N, 2)
    ids: NDArray[np.int32]  # (N,)
    tilt_x_deg: float  # board turned about the camera's x axis (top away / towards)
    tilt_y_deg: float  # about its y axis (left side away / towards)
    sharpness: float

    @property
    def tilt_deg(self) -> float:
        return math.degrees(
            math.atan(
                math.hypot(math.tan(math.radians(self.tilt_x_deg)), math.tan(math.radians(self.tilt_y_deg)))
            )
        )

    @property
    def centre_px(self) -> NDArray[np.float32]:
        return np.asarray(self.corners_px.mean(axis=0), np.float32)

    @property
    def size_px(self) -> float:
        return float(math.sqrt(max(cv2.contourArea(cv2.convexHull(self.corners_px)), 1.0)))


@dataclass(frozen=True)
class Verdict:
    index: int
    kept: bool
    reason: str
    kind: str = "kept"  # the reason's category, for counting rejections


def _nominal_matrix(size_px: tuple[int, int]) -> NDArray[np.float64]:
    """A guess at the camera before it is calibrated (about 65° across), for judging tilt only."""
    w, h = size_px
    f = 0.8 * w
    return np.array([[f, 0.0, w / 2.0], [0.0, f, h / 2.0], [0.0, 0.0, 1.0]])


@dataclass
class ViewCollector:
    spec: BoardSpec
    size_px: tuple[int, int]
    min_corners: int = 12
    camera_matrix: NDArray[np.float64] | None = None  # a better guess than the nominal one
    views: list[View] = field(default_factory=list)
    verdicts: list[Verdict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._detector = detector(self.spec)
        self._board = self.spec.board()
        self._cells = np.zeros((GRID[1], GRID[0]), bool)
        if self.camera_matrix is None:
            self.camera_matrix = _nominal_matrix(self.size_px)

    def offer(self, index: int, image: Grey) -> Verdict:
        verdict = self._judge(index, image)
        self.verdicts.append(verdict)
        return verdict

    def _judge(self, index: int, image: Grey) -> Verdict:
        h, w = image.shape[:2]
        if (w, h) != self.size_px:
            return Verdict(
                index,
                False,
                f"image is {w}x{h}, the others {self.size_px[0]}x{self.size_px[1]}",
                "other size",
            )
        corners, ids, _, _ = self._detector.detectBoard(image)
        n = 0 if ids is None else len(ids)
        if ids is None or n == 0:
            return Verdict(index, False, "no board (out of view, too far, or blurred)", "no board")
        if n < self.min_corners:
            return Verdict(
                index,
                False,
                f"only {n} corners (need {self.min_corners}): bring the whole board in",
                "few corners",
            )
        pts = corners.reshape(-1, 2).astype(np.float32)
        # charuco corners are one array, not the markers' list the stubs expect
        obj, img = self._board.matchImagePoints(corners, ids)  # type: ignore[call-overload]
        homography, _ = cv2.findHomography(obj.reshape(-1, 3)[:, :2], img.reshape(-1, 2))
        if homography is None:
            return Verdict(index, False, "corners in a line: tilt the board less", "degenerate")
        tilt_x, tilt_y = self._tilts_deg(homography)
        sharp = _sharpness(image, pts)
        view = View(index, pts, ids.ravel().astype(np.int32), tilt_x, tilt_y, sharp)
        if self.views:
            median = float(np.median([v.sharpness for v in self.views]))
            if sharp < 0.6 * median:
                return Verdict(
                    index,
                    False,
                    f"blurred ({sharp:.0f} against {median:.0f}): hold the board still",
                    "blurred",
                )
        for kept in self.views:
            if _alike(view, kept, self.size_px):
                return Verdict(
                    index,
                    False,
                    f"too like view of frame {kept.index}: move or tilt the board",
                    "like a kept view",
                )
        self.views.append(view)
        self._cover(pts)
        return Verdict(index, True, f"kept: {n} corners, tilt {view.tilt_deg:.0f}°")

    def _tilts_deg(self, homography: NDArray[np.float64]) -> tuple[float, float]:
        assert self.camera_matrix is not None
        m = np.linalg.inv(self.camera_matrix) @ homography
        r1, r2 = m[:, 0] / np.linalg.norm(m[:, 0]), m[:, 1] / np.linalg.norm(m[:, 1])
        normal = np.cross(r1, r2)
        normal = normal if normal[2] < 0.0 else -normal  # facing the camera
        return (
            math.degrees(math.atan2(normal[1], -normal[2])),
            math.degrees(math.atan2(normal[0], -normal[2])),
        )

    def _cover(self, pts: NDArray[np.float32]) -> None:
        w, h = self.size_px
        cols = np.clip((pts[:, 0] / w * GRID[0]).astype(int), 0, GRID[0] - 1)
        rows = np.clip((pts[:, 1] / h * GRID[1]).astype(int), 0, GRID[1] - 1)
        self._cells[rows, cols] = True

    @property
    def coverage(self) -> float:
        """Share of the image's cells a kept corner has reached."""
        return float(self._cells.mean())

    def missing(self) -> list[str]:
        """The image's thirds no corner has reached yet, in words."""
        names = (("top", "middle", "bottom"), ("left", "centre", "right"))
        out = []
        for r3 in range(3):
            for c3 in range(3):
                rows = slice(r3 * GRID[1] // 3, (r3 + 1) * GRID[1] // 3)
                cols = slice(c3 * GRID[0] // 3, (c3 + 1) * GRID[0] // 3)
                if not self._cells[rows, cols].any():
                    out.append("centre" if (r3, c3) == (1, 1) else f"{names[0][r3]} {names[1][c3]}")
        return out

    def tilt_variety(self) -> tuple[int, int]:
        """Kept views tilted at least ``TILTED_DEG`` about the camera's x axis, and about its y axis."""
        return (
            sum(abs(v.tilt_x_deg) >= TILTED_DEG for v in self.views),
            sum(abs(v.tilt_y_deg) >= TILTED_DEG for v in self.views),
        )

    def progress(self) -> str:
        kept = len(self.views)
        rejected = len(self.verdicts) - kept
        tx, ty = self.tilt_variety()
        line = (
            f"{kept} views kept, {rejected} frames rejected; corners over {self.coverage:.0%} of the image; "
            f"tilted views: {tx} about x, {ty} about y"
        )
        missing = self.missing()
        if missing:
            line += "; not yet covered: " + ", ".join(missing)
        return line

    def enough(self, views: int) -> bool:
        tx, ty = self.tilt_variety()
        return len(self.views) >= views and self.coverage >= 0.7 and tx >= 3 and ty >= 3


def _sharpness(image: Grey, pts: NDArray[np.float32]) -> float:
    """Variance of the Laplacian inside the corners' hull, times the square's size in pixels (the
    share of pixels on an edge falls as the board grows): falls as motion blur grows."""
    hull = cv2.convexHull(pts).astype(np.int32)
    mask = np.zeros(image.shape[:2], np.uint8)
    cv2.fillConvexPoly(mask, hull, 1)
    inside = cv2.Laplacian(image, cv2.CV_64F)[mask.astype(bool)]
    if inside.size < 16:
        return 0.0
    square_px = math.sqrt(max(cv2.contourArea(hull), 1.0) / max(len(pts), 1))
    return float(inside.var() * square_px)


def _alike(a: View, b: View, size_px: tuple[int, int]) -> bool:
    diag = math.hypot(*size_px)
    near = float(np.linalg.norm(a.centre_px - b.centre_px)) < 0.06 * diag
    same_size = abs(a.size_px - b.size_px) < 0.12 * max(a.size_px, b.size_px)
    same_tilt = abs(a.tilt_x_deg - b.tilt_x_deg) < 7.0 and abs(a.tilt_y_deg - b.tilt_y_deg) < 7.0
    return near and same_size and same_tilt
