"""The pad's print, and the check that it detects back to its own layout: ids and true sizes.

The print is checked as written: the PNG decoded, or the PDF rendered by PDFium and its tiles put
back together (lander/printout.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from lander.config import PerceptionConfig
from lander.perception.detector import MarkerDetector
from lander.perception.layout import PadImage, PadLayout, render_pad
from lander.printout import M_PER_INCH, Paper, PrintError, Sheet, check_dpi, compose, read_back, write_sheet


@dataclass
class VerifyReport:
    ok: bool = True
    lines: list[str] = field(default_factory=list)
    sizes_m: dict[int, float] = field(default_factory=dict)


def verify_printed_pad(layout: PadLayout, pad_img: PadImage, tolerance: float = 0.01) -> VerifyReport:
    """Detect the markers in the rendered image and compare ids and side lengths (±1 %)."""
    detector = MarkerDetector(layout, PerceptionConfig(adaptive_window_px=31))
    # A wide white border so markers at the print's edge keep their quiet zone.
    img = np.pad(pad_img.image, 40, constant_values=255)
    found = {m.id: m for m in detector.detect(img)}
    report = VerifyReport()
    for marker_id in layout.ids:
        det = found.get(marker_id)
        if det is None:
            report.ok = False
            report.lines.append(f"marker {marker_id}: NOT detected")
            continue
        size_m = det.side_px / pad_img.px_per_m
        report.sizes_m[marker_id] = size_m
        want = layout.side_m[marker_id]
        good = abs(size_m - want) <= tolerance * want
        report.ok &= good
        report.lines.append(
            f"marker {marker_id}: detected, side {size_m * 1000:.1f} mm (layout {want * 1000:.1f} mm)"
            + ("" if good else " MISMATCH")
        )
    return report


def _centre_ticks(pad_img: PadImage) -> None:
    """Ticks in the white print margin on the pad's centre lines: where its frame's origin is,
    to centre the print on the robot's roof."""
    img = pad_img.image
    u, v, _ = pad_img.pad_to_px() @ np.array([0.0, 0.0, 1.0])
    length = int(round(0.012 * pad_img.px_per_m))
    thick = max(int(round(0.0008 * pad_img.px_per_m)), 1)
    h, w = img.shape
    cu, cv_ = int(round(u)), int(round(v))
    cv2.line(img, (cu, 0), (cu, length), 0, thick)
    cv2.line(img, (cu, h - 1 - length), (cu, h - 1), 0, thick)
    cv2.line(img, (0, cv_), (length, cv_), 0, thick)
    cv2.line(img, (w - 1 - length, cv_), (w - 1, cv_), 0, thick)


def pad_legend(layout: PadLayout) -> tuple[str, ...]:
    lines = []
    for marker_id in layout.ids:
        centre = layout.corners_pad_m[marker_id][:, :2].mean(axis=0) * 1000.0
        lines.append(
            f"marker {marker_id}: side {layout.side_m[marker_id] * 1000:.1f} mm, centre "
            f"({centre[0]:+.1f}, {centre[1]:+.1f}) mm from the pad centre (x right, y up)"
        )
    lines.append("the ticks at the edges mark the pad's centre lines: centre them on the robot's roof")
    return tuple(lines)


def print_pad(
    layout: PadLayout, out: Path, dpi: float, paper: Paper = Paper.FIT, title: str = "lander landing pad"
) -> tuple[Sheet, VerifyReport]:
    """Write the pad's print (PNG or PDF, on ``paper``, tiled when larger) and check the written
    file detects back to the layout."""
    px_per_m = check_dpi(dpi) / M_PER_INCH
    pad_img = render_pad(layout, px_per_m)
    _centre_ticks(pad_img)
    name = f"{title}: {layout.config.name}, {layout.config.dictionary}"
    sheet = compose(pad_img.image, px_per_m, paper, name, pad_legend(layout))
    write_sheet(sheet, out, dpi)
    try:
        back = read_back(sheet, out)
    except PrintError as exc:
        return sheet, VerifyReport(False, [str(exc)])
    return sheet, verify_printed_pad(layout, replace(pad_img, image=back))
