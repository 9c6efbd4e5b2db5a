"""The ChArUco calibration board: its geometry, a true-scale print, and the check that the print
detects back to that geometry (every corner found, the squares their true size)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.printout import M_PER_INCH, Paper, PrintError, Sheet, compose, read_back, write_sheet

Grey = NDArray[np.uint8]


@dataclass(frozen=True)
class BoardSpec:
    """9 × 6 squares of 28 mm: 252 × 168 mm, on one A4 or Letter sheet in landscape.  A dictionary other
    than the pad's (4×4) so the pad's markers are never taken for the board's."""

    squares_x: int = 9
    squares_y: int = 6
    square_m: float = 0.028
    marker_m: float = 0.021
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if self.squares_x < 3 or self.squares_y < 3:
            raise ValueError("a ChArUco board needs at least 3 × 3 squares")
        if not 0.0 < self.marker_m < self.square_m:
            raise ValueError("the marker must be smaller than its square")
        if not hasattr(cv2.aruco, self.dictionary):
            raise ValueError(f"unknown ArUco dictionary {self.dictionary!r}")

    @property
    def corners(self) -> int:
        return (self.squares_x - 1) * (self.squares_y - 1)

    def board(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary
        )

    def describe(self) -> str:
        return (
            f"ChArUco {self.squares_x} x {self.squares_y} squares of {self.square_m * 1000:.1f} mm, "
            f"markers {self.marker_m * 1000:.1f} mm, {self.dictionary}"
        )


def render_board(spec: BoardSpec, px_per_m: float) -> Grey:
    """The board alone at ``px_per_m``, its outer squares' edges at the image's edges."""
    w = int(round(spec.squares_x * spec.square_m * px_per_m))
    h = int(round(spec.squares_y * spec.square_m * px_per_m))
    img = spec.board().generateImage((w, h), marginSize=0, borderBits=1)
    return np.asarray(img, np.uint8)


def detector(spec: BoardSpec) -> cv2.aruco.CharucoDetector:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.CharucoDetector(spec.board(), cv2.aruco.CharucoParameters(), params)


@dataclass(frozen=True)
class BoardCheck:
    ok: bool
    lines: list[str]


def check_board_image(spec: BoardSpec, img: Grey, px_per_m: float, tolerance: float = 0.01) -> BoardCheck:
    """Detect the board in an image of the print and compare with its geometry: every inner
    corner found, and their spacing within ±1 % of the square size."""
    padded = np.pad(img, 40, constant_values=255)  # a quiet zone around the outer markers
    corners, ids, _, _ = detector(spec).detectBoard(padded)
    found = 0 if ids is None else len(ids)
    lines = [f"{found} of {spec.corners} corners detected"]
    if ids is None or found < spec.corners:
        return BoardCheck(False, lines)
    pts = corners.reshape(-1, 2)[np.argsort(ids.ravel())].reshape(spec.squares_y - 1, spec.squares_x - 1, 2)
    steps_px = np.concatenate(
        [
            np.linalg.norm(np.diff(pts, axis=1), axis=2).ravel(),
            np.linalg.norm(np.diff(pts, axis=0), axis=2).ravel(),
        ]
    )
    square_m = float(np.median(steps_px)) / px_per_m
    spread_m = float(np.max(np.abs(steps_px / px_per_m - spec.square_m)))
    ok = abs(square_m - spec.square_m) <= tolerance * spec.square_m and spread_m <= 0.02 * spec.square_m
    lines.append(
        f"square {square_m * 1000:.2f} mm (board {spec.square_m * 1000:.2f} mm), "
        f"worst square {spread_m * 1000:.2f} mm off" + ("" if ok else " MISMATCH")
    )
    return BoardCheck(ok, lines)


def write_board(spec: BoardSpec, out: Path, dpi: float, paper: Paper = Paper.A4) -> tuple[Sheet, BoardCheck]:
    """Write the board's print (PDF or PNG) and check the written file, read back through PDFium
    for a PDF, detects to the board's geometry."""
    px_per_m = dpi / M_PER_INCH
    sheet = compose(
        render_board(spec, px_per_m), px_per_m, paper, f"lander calibration board: {spec.describe()}"
    )
    write_sheet(sheet, out, dpi)
    try:
        back = read_back(sheet, out)
    except PrintError as exc:
        return sheet, BoardCheck(False, [str(exc)])
    return sheet, check_board_image(spec, back, px_per_m)
