"""A lens with distortion: renders a planar target (a texture on the plane z = 0 of its own frame)
through a pinhole camera with OpenCV's distortion model, exactly per pixel.

Every output pixel is undistorted to its ray once per camera (``cv2.undistortPoints`` on the whole
pixel grid, supersampled); each view then only maps those rays onto the plane by its homography.
Used to test the camera calibration against a camera whose intrinsics are known.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

Mat = NDArray[np.float64]
Grey = NDArray[np.uint8]


@dataclass(frozen=True)
class Lens:
    camera_matrix: Mat  # 3 × 3
    distortion: NDArray[np.float64]  # OpenCV order: k1 k2 p1 p2 [k3 ...]
    size_px: tuple[int, int]  # width, height


class LensRenderer:
    def __init__(self, lens: Lens, supersample: int = 2) -> None:
        self.lens = lens
        self.supersample = supersample
        w, h = lens.size_px
        s = supersample
        # sample centres of the supersampled grid, in output pixels
        us = (np.arange(w * s, dtype=np.float64) + 0.5) / s - 0.5
        vs = (np.arange(h * s, dtype=np.float64) + 0.5) / s - 0.5
        grid = np.stack(np.meshgrid(us, vs), axis=-1).reshape(-1, 1, 2)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
        rays = cv2.undistortPoints(grid, lens.camera_matrix, lens.distortion, criteria=criteria)
        self._rays = np.concatenate([rays.reshape(-1, 2), np.ones((w * h * s * s, 1))], axis=1)  # (N, 3)

    def render(
        self,
        texture: Grey,
        texture_px_per_m: float,
        rot_cam_plane: Mat,
        t_cam_plane_m: NDArray[np.float64],
        background: int = 128,
    ) -> Grey:
        """The target seen from a pose: plane point p maps to camera point R·p + t (OpenCV's
        rvec/tvec convention); the texture's pixel (0, 0) is the plane's origin."""
        w, h = self.lens.size_px
        s = self.supersample
        plane_to_cam = np.column_stack([rot_cam_plane[:, 0], rot_cam_plane[:, 1], t_cam_plane_m])
        xy1 = self._rays @ np.linalg.inv(plane_to_cam).T  # (X, Y, 1) on the plane, up to scale
        scale = xy1[:, 2:3]
        in_front = scale[:, 0] > 1e-12  # (X, Y, 1) = depth · H⁻¹·ray: positive depth only
        plane_m = xy1[:, :2] / np.where(in_front[:, None], scale, 1.0)
        # texture pixel i covers [i - 0.5, i + 0.5] in pixel units
        map_px = (plane_m * texture_px_per_m - 0.5).astype(np.float32)
        map_px[~in_front] = -1e6
        map_x = map_px[:, 0].reshape(h * s, w * s)
        map_y = map_px[:, 1].reshape(h * s, w * s)
        big = cv2.remap(
            texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=background
        )
        return np.asarray(cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA), np.uint8)
