"""Check that a rendered pad detects back to its own layout: ids and true sizes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lander.config import PerceptionConfig
from lander.perception.detector import MarkerDetector
from lander.perception.layout import PadImage, PadLayout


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
