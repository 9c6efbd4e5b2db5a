"""Printable sheets at true scale: paper sizes, pages with a scale bar and "print at 100 %", tiling
of a target larger than the paper with alignment marks, PNG with its DPI, PDF, and reading a PDF
back through a real renderer (PDFium) so what is printed is what was checked.

Used by the pad print (``lander pad``) and the calibration board (``lander calibrate board``).
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

Grey = NDArray[np.uint8]
M_PER_INCH = 0.0254
MARGIN_M = 0.010  # most printers cannot print the outer 4-6 mm
LINE_M = 0.0056  # one line of the footer under the target: labels, then the scale bar
OVERLAP_M = 0.015  # tiles share this much, so a sheet can be laid over its neighbour


class Paper(StrEnum):
    A4 = "a4"
    A3 = "a3"
    LETTER = "letter"
    FIT = "fit"  # one page the size of the target plus its margins


PAPER_M = {Paper.A4: (0.210, 0.297), Paper.A3: (0.297, 0.420), Paper.LETTER: (0.2159, 0.2794)}


class PrintError(ValueError):
    """A sheet that cannot be made (no resolution, nothing to print)."""


@dataclass(frozen=True)
class Page:
    image: Grey  # the whole page, white paper
    width_m: float
    height_m: float
    # where the page's target area sits, in the target's pixels: (x0, y0) of the piece and its
    # top-left on the page, both in pixels at the sheet's resolution
    piece_xy_px: tuple[int, int]
    page_xy_px: tuple[int, int]
    piece_size_px: tuple[int, int]


@dataclass(frozen=True)
class Sheet:
    pages: list[Page]
    px_per_m: float
    target_size_px: tuple[int, int]  # width, height
    grid: tuple[int, int]  # columns, rows of tiles

    @property
    def tiled(self) -> bool:
        return len(self.pages) > 1


def check_dpi(dpi: float) -> float:
    if not math.isfinite(dpi) or dpi < 50.0 or dpi > 2400.0:
        raise PrintError(f"--dpi must be between 50 and 2400 (a printer's resolution), got {dpi:g}")
    return dpi


def _text(img: Grey, text: str, xy: tuple[int, int], height_px: int, right_px: int) -> None:
    """Black text, shrunk to end before ``right_px``."""
    scale = max(height_px / 22.0, 0.2)
    room_px = right_px - xy[0]
    width_px = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]
    if width_px > room_px > 0:
        scale *= room_px / width_px
    thick = max(int(round(scale * 1.5)), 1)
    cv2.putText(img, text, xy, cv2.FONT_HERSHEY_SIMPLEX, scale, 0, thick, cv2.LINE_AA)


def _scale_bar(
    img: Grey, x0: int, y0: int, px_per_m: float, height_px: int, note: str, right_px: int
) -> None:
    """A 100 mm bar with a tick every 10 mm: measure it on the print to check the scale."""
    length = int(round(0.100 * px_per_m))
    thick = max(int(round(0.0006 * px_per_m)), 1)
    cv2.line(img, (x0, y0), (x0 + length, y0), 0, thick)
    for i in range(11):
        x = x0 + int(round(i * 0.010 * px_per_m))
        tick = height_px if i % 5 == 0 else height_px // 2
        cv2.line(img, (x, y0), (x, y0 - tick), 0, thick)
    _text(img, f"100 mm  {note}", (x0 + length + height_px // 2, y0), height_px, right_px)


def _cross(img: Grey, x: int, y: int, size_px: int, thick: int) -> None:
    cv2.line(img, (x - size_px, y), (x + size_px, y), 0, thick)
    cv2.line(img, (x, y - size_px), (x, y + size_px), 0, thick)


def compose(target: Grey, px_per_m: float, paper: Paper, title: str, legend: tuple[str, ...] = ()) -> Sheet:
    """Lay the target out on sheets of ``paper``: one page when it fits (either orientation),
    else tiles that overlap by ``OVERLAP_M`` with alignment crosses at the overlap's edges.
    Under it on every page: the title, the legend's lines, a 100 mm scale bar and "print at 100 %"."""
    th, tw = target.shape
    margin = int(round(MARGIN_M * px_per_m))
    line = int(round(LINE_M * px_per_m))
    footer = line * (len(legend) + 2) + line // 2
    text_h = max(int(round(0.0035 * px_per_m)), 8)
    if paper is Paper.FIT:
        page_w, page_h = tw + 2 * margin, th + 2 * margin + footer
    else:
        pw_m, ph_m = PAPER_M[paper]
        page_w, page_h = int(round(pw_m * px_per_m)), int(round(ph_m * px_per_m))
        fits = tw <= page_w - 2 * margin and th <= page_h - 2 * margin - footer
        fits_turned = tw <= page_h - 2 * margin and th <= page_w - 2 * margin - footer
        if not fits and (fits_turned or tw > th):
            page_w, page_h = page_h, page_w  # landscape
    area_w, area_h = page_w - 2 * margin, page_h - 2 * margin - footer
    if area_w <= 0 or area_h <= 0:
        raise PrintError("the paper leaves no room to print on at this resolution")
    overlap = int(round(OVERLAP_M * px_per_m))
    cols = 1 if tw <= area_w else math.ceil((tw - overlap) / (area_w - overlap))
    rows = 1 if th <= area_h else math.ceil((th - overlap) / (area_h - overlap))
    step_x, step_y = area_w - overlap, area_h - overlap
    pages: list[Page] = []
    thick = max(int(round(0.0003 * px_per_m)), 1)
    for r in range(rows):
        for c in range(cols):
            x0 = 0 if cols == 1 else min(c * step_x, tw - area_w)
            y0 = 0 if rows == 1 else min(r * step_y, th - area_h)
            piece = target[y0 : y0 + area_h, x0 : x0 + area_w]
            ph, pw = piece.shape
            page = np.full((page_h, page_w), 255, np.uint8)
            # a single page is centred; tiles sit at the area's corner so they line up
            px = margin + ((area_w - pw) // 2 if cols == 1 else 0)
            py = margin + ((area_h - ph) // 2 if rows == 1 else 0)
            page[py : py + ph, px : px + pw] = piece
            if cols > 1 or rows > 1:
                # crosses in the margin at the piece's overlap lines: cut one sheet there and
                # lay it over the next so the crosses meet
                arm = margin // 2
                for ex in {px, px + pw - 1, px + overlap, px + pw - 1 - overlap}:
                    _cross(page, ex, py - arm, arm - 2, thick)
                    _cross(page, ex, py + ph - 1 + arm, arm - 2, thick)
                for ey in {py, py + ph - 1, py + overlap, py + ph - 1 - overlap}:
                    _cross(page, px - arm, ey, arm - 2, thick)
                    _cross(page, px + pw - 1 + arm, ey, arm - 2, thick)
            base_y = page_h - margin - line // 4
            note = "print at 100 % (actual size, no fit to page)"
            if cols > 1 or rows > 1:
                note += f"  -  tile row {r + 1}/{rows}, column {c + 1}/{cols}"
            for k, text in enumerate((title, *legend)):
                y = base_y - line * (len(legend) + 1 - k)
                _text(page, text, (margin, y), text_h, page_w - margin)
            _scale_bar(page, margin, base_y, px_per_m, text_h, note, page_w - margin)
            pages.append(Page(page, page_w / px_per_m, page_h / px_per_m, (x0, y0), (px, py), (pw, ph)))
    return Sheet(pages, px_per_m, (tw, th), (cols, rows))


def assemble(sheet: Sheet, pages: list[Grey]) -> Grey:
    """The target put back together from (rasterised) pages, by the sheet's own geometry."""
    tw, th = sheet.target_size_px
    out = np.full((th, tw), 255, np.uint8)
    for page, img in zip(sheet.pages, pages, strict=True):
        (x0, y0), (px, py), (pw, ph) = page.piece_xy_px, page.page_xy_px, page.piece_size_px
        out[y0 : y0 + ph, x0 : x0 + pw] = img[py : py + ph, px : px + pw]
    return out


def png_with_dpi(png: bytes, dpi: float) -> bytes:
    """Insert a pHYs chunk so printers and viewers know the true scale."""
    ppm = int(round(dpi / M_PER_INCH))
    body = b"pHYs" + struct.pack(">IIB", ppm, ppm, 1)
    chunk = struct.pack(">I", 9) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)
    ihdr_end = 8 + 8 + 13 + 4  # signature, IHDR length+type, IHDR data, CRC
    return png[:ihdr_end] + chunk + png[ihdr_end:]


def pdf_of(pages: list[Page]) -> bytes:
    """A PDF with one page per sheet page, each the paper's true size holding its grey image."""
    objects: list[bytes] = [b"<< /Type /Catalog /Pages 2 0 R >>", b""]
    kids = []
    for page in pages:
        h, w = page.image.shape
        wpt, hpt = page.width_m / M_PER_INCH * 72.0, page.height_m / M_PER_INCH * 72.0
        data = zlib.compress(page.image.tobytes(), 9)
        content = f"q {wpt:.3f} 0 0 {hpt:.3f} 0 0 cm /Im0 Do Q".encode()
        n = len(objects) + 1  # this page's object number; its image and content follow
        kids.append(f"{n} 0 R")
        objects.append(
            (
                f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {wpt:.3f} {hpt:.3f}] "
                f"/Resources << /XObject << /Im0 {n + 1} 0 R >> >> /Contents {n + 2} 0 R >>"
            ).encode()
        )
        objects.append(
            (
                f"<< /Type /XObject /Subtype /Image /Width {w} /Height {h} /ColorSpace /DeviceGray "
                f"/BitsPerComponent 8 /Filter /FlateDecode /Length {len(data)} >>\nstream\n"
            ).encode()
            + data
            + b"\nendstream"
        )
        objects.append(f"<< /Length {len(content)} >>\nstream\n".encode() + content + b"\nendstream")
    objects[1] = f"<< /Type /Pages /Kids [{' '.join(kids)}] /Count {len(pages)} >>".encode()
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


def write_sheet(sheet: Sheet, out: Path, dpi: float) -> None:
    """PDF (every page), or PNG (one page only: a tiled sheet needs the PDF)."""
    suffix = out.suffix.lower()
    if suffix == ".pdf":
        out.write_bytes(pdf_of(sheet.pages))
    elif suffix == ".png":
        if sheet.tiled:
            raise PrintError(f"the target needs {len(sheet.pages)} pages at this paper size: write a .pdf")
        ok, buf = cv2.imencode(".png", sheet.pages[0].image)
        if not ok:
            raise OSError("PNG encoding failed")
        out.write_bytes(png_with_dpi(buf.tobytes(), dpi))
    else:
        raise PrintError(f"unsupported output type {suffix!r}: use .png or .pdf")


def rasterise_pdf(path: Path, dpi: float) -> list[tuple[Grey, float, float]]:
    """Every page of a PDF rendered by PDFium in grey at ``dpi``, with its page size in metres."""
    import pypdfium2 as pdfium  # local: only printing needs it

    doc = pdfium.PdfDocument(str(path))
    try:
        out = []
        for i in range(len(doc)):
            page = doc[i]
            w_pt, h_pt = page.get_size()
            bitmap = page.render(scale=dpi / 72.0, grayscale=True)
            img = np.ascontiguousarray(bitmap.to_numpy()).astype(np.uint8)
            if img.ndim == 3:
                img = img[:, :, 0]
            out.append((img, w_pt / 72.0 * M_PER_INCH, h_pt / 72.0 * M_PER_INCH))
        return out
    finally:
        doc.close()


def read_back(sheet: Sheet, out: Path) -> Grey:
    """The target as the written file shows it: the PNG decoded, or the PDF rendered by PDFium at
    the sheet's resolution and its tiles put back together."""
    if out.suffix.lower() == ".png":
        img = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise PrintError(f"cannot read back {out}")
        page = sheet.pages[0]
        (px, py), (pw, ph) = page.page_xy_px, page.piece_size_px
        return np.asarray(img[py : py + ph, px : px + pw], np.uint8)
    rendered = rasterise_pdf(out, sheet.px_per_m * M_PER_INCH)
    images = []
    for page, (img, w_m, h_m) in zip(sheet.pages, rendered, strict=True):
        if abs(w_m - page.width_m) > 0.5e-3 or abs(h_m - page.height_m) > 0.5e-3:
            raise PrintError(
                f"page size {w_m * 1000:.1f} x {h_m * 1000:.1f} mm, expected "
                f"{page.width_m * 1000:.1f} x {page.height_m * 1000:.1f} mm"
            )
        want_h, want_w = page.image.shape
        if img.shape != (want_h, want_w):  # PDFium rounds the page's pixel size
            img = cv2.resize(img, (want_w, want_h), interpolation=cv2.INTER_AREA)
        images.append(np.asarray(img, np.uint8))
    return assemble(sheet, images)
