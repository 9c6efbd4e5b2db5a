"""Sub-pixel marker corners: OpenCV's contour corners moved out by a bias, then fitted to the edges.

OpenCV's contour-fitted corners sit inside the black square (the contour runs along the dark
pixels' centres) by an amount that varies from frame to frame, about 0.4 px on our frames.  The
corners are first moved out by ``bias_px`` across both of their edges; then each of the four edges
is measured from intensity profiles across it, centred on it by that first step: each profile's
area gives the edge's offset (a step edge at x on [-r, r] leaves a normalised area of r - x, and a
symmetric blur keeps that area), a least-squares line through the offsets along the edge, and the
intersection of neighbouring lines gives each corner.  A marker keeps its bias-corrected corners
where an edge lacks contrast or the fit wanders.  Measured in docs/perception.md.

Compiled (:mod:`lander.perception.compiled`): the same arithmetic as about sixty small numpy calls
cost 0.15-0.3 ms per frame in call overhead alone; compiled it is about 15 µs.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lander.perception.compiled import compiled

ACROSS_SAMPLES = 7  # samples across an edge (7 and 13 measured alike)
ALONG_SAMPLES = 8  # profiles along an edge (8 and 16 measured alike)
_ALONG = np.linspace(0.12, 0.88, ALONG_SAMPLES)  # fractions of the edge, clear of the corners
_ACROSS = np.linspace(-1.0, 1.0, ACROSS_SAMPLES)  # in units of the reach
_TRAPEZOID = np.ones(ACROSS_SAMPLES)
_TRAPEZOID[[0, -1]] = 0.5
# offset(s) = a + b·s by least squares over the fixed sample positions: [a, b] = offsets @ _LINE_FIT
_LINE_FIT = np.ascontiguousarray(np.linalg.pinv(np.stack([np.ones(ALONG_SAMPLES), _ALONG], axis=1)).T)
MIN_CONTRAST = 20.0  # grey levels between the black square and the paper, below which an edge is unusable


def _bilinear(grey: NDArray[np.uint8], x: float, y: float) -> float:
    """Intensity at (x, y), pixel centres at integers, zero outside (as ``cv2.remap`` borders)."""
    h, w = grey.shape
    x0 = math.floor(x)
    y0 = math.floor(y)
    fx = x - x0
    fy = y - y0
    value = 0.0
    for dy in range(2):
        yy = y0 + dy
        if yy < 0 or yy >= h:
            continue
        wy = fy if dy else 1.0 - fy
        for dx in range(2):
            xx = x0 + dx
            if xx < 0 or xx >= w:
                continue
            value += (fx if dx else 1.0 - fx) * wy * grey[yy, xx]
    return value


_bilinear_compiled = compiled(_bilinear)


def _refine(
    grey: NDArray[np.uint8],
    corners: NDArray[np.float64],
    bits: int,
    bias_px: float,
    fit_edges: bool,
    along: NDArray[np.float64],
    across: NDArray[np.float64],
    trapezoid: NDArray[np.float64],
    line_fit: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n_markers = corners.shape[0]
    n_along = along.size
    n_across = across.size
    out = np.empty((n_markers, 4, 2))
    sides = np.empty(n_markers)
    c = np.empty((4, 2))
    d = np.empty((4, 2))
    nrm = np.empty((4, 2))
    length = np.empty(4)
    p0 = np.empty((4, 2))
    direction = np.empty((4, 2))
    fitted = np.empty((4, 2))
    areas = np.empty(n_along)
    shift = bias_px * math.sqrt(2.0)  # across both edges: along the diagonal from the centre
    for m in range(n_markers):
        mx = 0.25 * (corners[m, 0, 0] + corners[m, 1, 0] + corners[m, 2, 0] + corners[m, 3, 0])
        my = 0.25 * (corners[m, 0, 1] + corners[m, 1, 1] + corners[m, 2, 1] + corners[m, 3, 1])
        for i in range(4):
            vx = corners[m, i, 0] - mx
            vy = corners[m, i, 1] - my
            r = max(math.hypot(vx, vy), 1e-9)
            c[i, 0] = corners[m, i, 0] + vx / r * shift
            c[i, 1] = corners[m, i, 1] + vy / r * shift
        perimeter = 0.0
        for i in range(4):
            j = (i + 1) % 4
            d[i, 0] = c[j, 0] - c[i, 0]
            d[i, 1] = c[j, 1] - c[i, 1]
            length[i] = math.hypot(d[i, 0], d[i, 1])
            perimeter += length[i]
            # ArUco corners run clockwise in the image, so (dy, -dx) points out of the square
            nrm[i, 0] = d[i, 1] / max(length[i], 1e-9)
            nrm[i, 1] = -d[i, 0] / max(length[i], 1e-9)
        sides[m] = perimeter / 4.0
        out[m] = c
        if not fit_edges or min(length[0], length[1], length[2], length[3]) < 4.0:
            continue
        cell = perimeter / 4.0 / (bits + 2)
        # within ±0.45 of a cell neither the inner bits nor anything beyond the paper is reached
        reach = min(max(0.45 * cell, 0.6), 3.0)
        ok = True
        for e in range(4):
            inner = 0.0
            outer = 0.0
            for j in range(n_along):
                bx = c[e, 0] + along[j] * d[e, 0]
                by = c[e, 1] + along[j] * d[e, 1]
                area = 0.0
                for k in range(n_across):
                    t = across[k] * reach
                    v = _bilinear_compiled(grey, bx + t * nrm[e, 0], by + t * nrm[e, 1])
                    area += trapezoid[k] * v
                    if k == 0:
                        inner += v
                    elif k == n_across - 1:
                        outer += v
                areas[j] = area
            inner /= n_along
            outer /= n_along
            contrast = outer - inner
            if contrast <= MIN_CONTRAST:
                ok = False
                break
            a = 0.0
            b = 0.0
            for j in range(n_along):
                normalised = (areas[j] - (n_across - 1) * inner) / contrast
                offset = reach * (1.0 - normalised * (2.0 / (n_across - 1)))
                a += line_fit[j, 0] * offset
                b += line_fit[j, 1] * offset
            p0[e, 0] = c[e, 0] + a * nrm[e, 0]
            p0[e, 1] = c[e, 1] + a * nrm[e, 1]
            direction[e, 0] = d[e, 0] + b * nrm[e, 0]
            direction[e, 1] = d[e, 1] + b * nrm[e, 1]
        if not ok:
            continue
        limit = max(2.0, 0.5 * cell)  # further than this, the fit wandered off
        for i in range(4):
            e = (i + 3) % 4  # corner i is where edge i-1 (ending there) meets edge i
            det = direction[e, 0] * direction[i, 1] - direction[e, 1] * direction[i, 0]
            if abs(det) <= 1e-6:
                ok = False
                break
            rx = p0[i, 0] - p0[e, 0]
            ry = p0[i, 1] - p0[e, 1]
            t = (rx * direction[i, 1] - ry * direction[i, 0]) / det
            fitted[i, 0] = p0[e, 0] + t * direction[e, 0]
            fitted[i, 1] = p0[e, 1] + t * direction[e, 1]
            if abs(fitted[i, 0] - c[i, 0]) > limit or abs(fitted[i, 1] - c[i, 1]) > limit:
                ok = False
                break
        if ok:
            out[m] = fitted
    return out, sides


_refine_compiled = compiled(_refine)


def refine_corners(
    grey: NDArray[np.uint8], corners: NDArray[np.float64], bits: int, bias_px: float, fit_edges: bool = True
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Corners (N×4×2, ArUco order) moved out by ``bias_px`` and, with ``fit_edges``, fitted to the
    edges of each black square; also each marker's mean side in pixels (after the bias step)."""
    if corners.shape[0] == 0:
        return np.empty((0, 4, 2)), np.empty(0)
    refined, sides = _refine_compiled(
        np.ascontiguousarray(grey, np.uint8),
        np.ascontiguousarray(corners, np.float64),
        int(bits),
        float(bias_px),
        bool(fit_edges),
        _ALONG,
        _ACROSS,
        _TRAPEZOID,
        _LINE_FIT,
    )
    return refined, sides


def warm_up() -> None:
    """Compile (or load from the cache) before the first frame, not during it."""
    square = np.full((40, 40), 230, np.uint8)
    square[10:30, 10:30] = 25
    refine_corners(square, np.array([[[10.0, 10.0], [29.0, 10.0], [29.0, 29.0], [10.0, 29.0]]]), 4, 0.4)
