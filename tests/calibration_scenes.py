"""Views of the calibration board through a camera whose intrinsics and distortion are known:
rendered per pixel through the distorted lens (lander/sim/lens.py), blurred and noisy like a real
sensor, the board moved over the whole image and tilted both ways."""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.calibration.board import BoardSpec, render_board
from lander.sim.lens import Lens, LensRenderer

# A RealSense-like colour camera with a visibly barrel-distorted lens.
TRUE_LENS = Lens(
    np.array([[612.0, 0.0, 431.0], [0.0, 608.0, 236.0], [0.0, 0.0, 1.0]]),
    np.array([-0.28, 0.09, 0.0011, -0.0008, 0.0]),
    (848, 480),
)
TEXTURE_PX_PER_M = 4000.0
PAPER_MARGIN_M = 0.015  # white paper around the board


def _rot(rx_deg: float, ry_deg: float, rz_deg: float) -> NDArray[np.float64]:
    r, _ = cv2.Rodrigues(np.radians([rx_deg, 0.0, 0.0]))
    p, _ = cv2.Rodrigues(np.radians([0.0, ry_deg, 0.0]))
    y, _ = cv2.Rodrigues(np.radians([0.0, 0.0, rz_deg]))
    return np.asarray(y @ p @ r, np.float64)


def board_views(
    n: int, seed: int = 0, spec: BoardSpec | None = None, lens: Lens = TRUE_LENS
) -> list[NDArray[np.uint8]]:
    spec = spec or BoardSpec()
    rng = np.random.default_rng(seed)
    renderer = LensRenderer(lens)
    board = render_board(spec, TEXTURE_PX_PER_M)
    margin_px = int(round(PAPER_MARGIN_M * TEXTURE_PX_PER_M))
    texture = np.pad(board, margin_px, constant_values=255)
    centre_b = np.array([spec.squares_x * spec.square_m / 2, spec.squares_y * spec.square_m / 2, 0.0])
    k_inv = np.linalg.inv(lens.camera_matrix)
    w, h = lens.size_px
    out = []
    for i in range(n):
        # the board's centre walks a 4 × 3 grid over the image, tilted a different way each time
        u = w * (0.2 + 0.6 * ((i % 4) / 3.0)) + rng.uniform(-30, 30)
        v = h * (0.22 + 0.56 * (((i // 4) % 3) / 2.0)) + rng.uniform(-20, 20)
        tilt = 35.0 if i % 3 else 10.0
        angle = rng.uniform(0, 2 * math.pi)
        rot = _rot(tilt * math.cos(angle), tilt * math.sin(angle), rng.uniform(-20, 20))
        depth_m = rng.uniform(0.38, 0.55)
        t = depth_m * (k_inv @ np.array([u, v, 1.0])) - rot @ centre_b
        # the texture's origin is the paper's corner, the board's a margin in
        t_tex = t - rot @ np.array([PAPER_MARGIN_M, PAPER_MARGIN_M, 0.0])
        img = renderer.render(texture, TEXTURE_PX_PER_M, rot, t_tex, background=int(rng.integers(60, 160)))
        img = cv2.GaussianBlur(img, (0, 0), 0.6)
        noisy = img.astype(np.float64) + rng.normal(0.0, 2.0, img.shape)
        out.append(np.clip(noisy, 0, 255).astype(np.uint8))
    return out
