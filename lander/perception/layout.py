"""The pad layout as geometry: marker corners in the pad frame, the restricted dictionary, the print.

Corner order follows ArUco: top-left, top-right, bottom-right, bottom-left of the marker as printed.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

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


def _png_with_dpi(png: bytes, dpi: float) -> bytes:
    """Insert a pHYs chunk so printers and viewers know the true scale."""
    ppm = int(round(dpi / 0.0254))
    body = b"pHYs" + struct.pack(">IIB", ppm, ppm, 1)
    chunk = struct.pack(">I", 9) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)
    ihdr_end = 8 + 8 + 13 + 4  # signature, IHDR length+type, IHDR data, CRC
    return png[:ihdr_end] + chunk + png[ihdr_end:]


def _pdf_of(image: NDArray[np.uint8], width_m: float, height_m: float) -> bytes:
    """A one-page PDF whose page is the pad's true size, holding the grey image (Flate)."""
    h, w = image.shape
    wpt, hpt = width_m / 0.0254 * 72.0, height_m / 0.0254 * 72.0
    data = zlib.compress(image.tobytes(), 9)
    content = f"q {wpt:.3f} 0 0 {hpt:.3f} 0 0 cm /Im0 Do Q".encode()
    objects = [
        b"<< /Type /Catalog /Pages 2 0 R >>",
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        (
            f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {wpt:.3f} {hpt:.3f}] "
            "/Resources << /XObject << /Im0 4 0 R >> >> /Contents 5 0 R >>"
        ).encode(),
        (
            f"<< /Type /XObject /Subtype /Image /Width {w} /Height {h} /ColorSpace /DeviceGray "
            f"/BitsPerComponent 8 /Filter /FlateDecode /Length {len(data)} >>\nstream\n"
        ).encode()
        + data
        + b"\nendstream",
        f"<< /Length {len(content)} >>\nstream\n".encode() + content + b"\nendstream",
    ]
    out = bytearray(b"%PDF-1.4\n")
    offsets = []
    for i, obj in enumerate(objects, start=1):
        offsets.append(len(out))
        out += f"{i} 0 obj\n".encode() + obj + b"\nendobj\n"
    xref = len(out)
    out += f"xref\n0 {len(objects) + 1}\n0000000000 65535 f \n".encode()
    out += b"".join(f"{o:010d} 00000 n \n".encode() for o in offsets)
    out += f"trailer\n<< /Size {len(objects) + 1} /Root 1 0 R >>\nstartxref\n{xref}\n%%EOF\n".encode()
    return bytes(out)


def write_printable(layout: PadLayout, out: Path, dpi: float) -> PadImage:
    """Write the pad at true scale as PNG (with its DPI recorded) or PDF (page = pad size)."""
    pad_img = render_pad(layout, dpi / 0.0254)
    suffix = out.suffix.lower()
    if suffix == ".pdf":
        h, w = pad_img.image.shape
        out.write_bytes(_pdf_of(pad_img.image, w / pad_img.px_per_m, h / pad_img.px_per_m))
    elif suffix == ".png":
        ok, buf = cv2.imencode(".png", pad_img.image)
        if not ok:
            raise OSError("PNG encoding failed")
        out.write_bytes(_png_with_dpi(buf.tobytes(), dpi))
    else:
        raise ValueError(f"unsupported output type {suffix!r}: use .png or .pdf")
    return pad_img
