"""The pad layout as geometry: marker corners in the pad frame, the restricted dictionary, the print.

Corner order follows ArUco: top-left, top-right, bottom-right, bottom-left of the marker as printed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.config import MarkerConfig, PadConfig


def marker_corners_pad_m(marker: MarkerConfig) -> NDArray[np.float64]:
    """The marker's four corners in the pad frame (4×3, z = 0)."""
    h = marker.side_m / 2.0
    local = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])
    a = math.radians(marker.yaw_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    xy = local @ rot.T + np.asarray(marker.center_xy_m)
    return np.hstack([xy, np.zeros((4, 1))])


@dataclass(frozen=True)
class PadLayout:
    """A pad ready for detection: ids, corner geometry and the dictionary of only its markers."""

    config: PadConfig
    ids: tuple[int, ...]
    corners_pad_m: dict[int, NDArray[np.float64]]
    side_m: dict[int, float]

    @staticmethod
    def from_config(config: PadConfig) -> PadLayout:
        return PadLayout(
            config=config,
            ids=tuple(m.id for m in config.markers),
            corners_pad_m={m.id: marker_corners_pad_m(m) for m in config.markers},
            side_m={m.id: m.side_m for m in config.markers},
        )

    def full_dictionary(self) -> cv2.aruco.Dictionary:
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.config.dictionary))

    def restricted_dictionary(self, max_corrected_bits: int = 0) -> cv2.aruco.Dictionary:
        """Only the pad's own codes: index i of this dictionary is marker ``self.ids[i]``.

        The full DICT_4X4_1000 has no error-correction margin (its codes are one or two bits
        apart), so small far markers decode as foreign ids; a dictionary of four codes leaves a
        wide margin and rejects them.  Up to ``max_corrected_bits`` wrong bits are corrected, never
        more than the pad's own codes keep unambiguous (see :meth:`code_distance_bits`).
        """
        full = self.full_dictionary()
        safe = max(0, (self.code_distance_bits() - 1) // 2)
        return cv2.aruco.Dictionary(
            full.bytesList[list(self.ids)], full.markerSize, min(max_corrected_bits, safe)
        )

    def code_distance_bits(self) -> int:
        """The fewest bits in which two of the pad's codes differ, in any of the four rotations
        (a code against its own rotations too: that is what tells a marker's orientation)."""
        full = self.full_dictionary()
        size = int(full.markerSize)
        codes = [full.getBitsFromByteList(full.bytesList[i : i + 1], size) for i in self.ids]
        best = size * size
        for a, code_a in enumerate(codes):
            for b, code_b in enumerate(codes):
                for turns in range(4):
                    if a == b and turns == 0:
                        continue
                    best = min(best, int(np.count_nonzero(code_a != np.rot90(code_b, turns))))
        return best

    def extent_m(self) -> tuple[float, float, float, float]:
        """Bounding box of the printed area (markers plus margin): x_min, x_max, y_min, y_max."""
        pts = np.vstack(list(self.corners_pad_m.values()))
        m = self.config.print_margin_m
        return (
            float(pts[:, 0].min()) - m,
            float(pts[:, 0].max()) + m,
            float(pts[:, 1].min()) - m,
            float(pts[:, 1].max()) + m,
        )


@dataclass(frozen=True)
class PadImage:
    """A rendered pad: a grey image and the affine map from pad metres to its pixels."""

    image: NDArray[np.uint8]
    px_per_m: float
    x_min_m: float
    y_max_m: float

    def pad_to_px(self) -> NDArray[np.float64]:
        """3×3 map taking homogeneous pad (x, y, 1) to texture (u, v, 1)."""
        s = self.px_per_m
        return np.array([[s, 0.0, -s * self.x_min_m], [0.0, -s, s * self.y_max_m], [0.0, 0.0, 1.0]])


def render_pad(layout: PadLayout, px_per_m: float) -> PadImage:
    """Render the pad at ``px_per_m``: white background, each marker at its true size and place."""
    x_min, x_max, y_min, y_max = layout.extent_m()
    width = int(math.ceil((x_max - x_min) * px_per_m))
    height = int(math.ceil((y_max - y_min) * px_per_m))
    canvas = np.full((height, width), 255, np.uint8)
    pad_img = PadImage(canvas, px_per_m, x_min, y_max)
    dictionary = layout.full_dictionary()
    to_px = pad_img.pad_to_px()
    for marker in layout.config.markers:
        side_px = max(int(round(marker.side_m * px_per_m)), dictionary.markerSize + 2)
        tile = cv2.aruco.generateImageMarker(dictionary, marker.id, side_px, borderBits=1)
        # Pixel centres sit at integer coordinates: the tile's outer edges are at -0.5 and side-0.5.
        e0, e1 = -0.5, side_px - 0.5
        src = np.array([[e0, e0], [e1, e0], [e1, e1], [e0, e1]], np.float32)
        corners = layout.corners_pad_m[marker.id]
        dst_h = (to_px @ np.hstack([corners[:, :2], np.ones((4, 1))]).T).T
        dst = (dst_h[:, :2] / dst_h[:, 2:]).astype(np.float32)
        warp = cv2.getPerspectiveTransform(src, dst)
        placed = cv2.warpPerspective(
            tile,
            warp,
            (width, height),
            flags=cv2.INTER_NEAREST,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=255,
        )
        np.minimum(canvas, placed, out=canvas)
    return pad_img
