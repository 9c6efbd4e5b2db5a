"""The pad's pose from every visible marker at once, with its flip resolved and its covariance.

One PnP over all detected corners against the known layout (not an average of per-marker poses),
IPPE for its two planar candidates, gravity (the vehicle attitude) to pick the one whose face
points up, one Gauss-Newton step on the reprojection error, then a covariance from the PnP
Jacobian scaled by the observed reprojection error, so a far, small marker weighs less than a near,
large one.  It runs on every frame, so it keeps to few array calls (each costs microseconds).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.config import IntrinsicsConfig, PerceptionConfig
from lander.frames import Attitude, CameraMount, pad_yaws_deg
from lander.perception.detector import MarkerDetection
from lander.perception.layout import PadLayout

Vec = NDArray[np.float64]

_LEVEL = np.eye(3)


@dataclass(frozen=True, slots=True)
class PadFix:
    """One frame's measurement of the pad.

    ``offset_ned_m`` is the pad centre relative to the vehicle centre, in NED axes (the vehicle's
    attitude at capture applied: tilt-compensated).  Covariances are 3×3 in the named frame.
    """

    capture_time_s: float
    markers: tuple[MarkerDetection, ...]
    position_cam_m: Vec
    rot_cam_pad: NDArray[np.float64]
    covariance_cam_m2: NDArray[np.float64]
    yaw_cam_deg: float
    position_frd_m: Vec
    yaw_frd_deg: float
    offset_ned_m: Vec
    covariance_ned_m2: NDArray[np.float64]
    yaw_ned_deg: float
    reprojection_error_px: float
    markers_used: int
    largest_marker_px: float


@dataclass(frozen=True, slots=True)
class Rejection:
    """Why a frame with markers gave no pad fix."""

    reason: str
    reprojection_error_px: float | None = None


class PadPoseEstimator:
    """Turns marker detections into a :class:`PadFix` (pure; no I/O, no clock)."""

    def __init__(
        self, layout: PadLayout, intrinsics: IntrinsicsConfig, mount: CameraMount, cfg: PerceptionConfig
    ) -> None:
        self._layout = layout
        self._mount = mount
        self._cfg = cfg
        self._object_points: dict[tuple[int, ...], NDArray[np.float64]] = {}  # per set of ids seen
        self.camera_matrix = np.array(
            [
                [intrinsics.fx_px, 0.0, intrinsics.cx_px],
                [0.0, intrinsics.fy_px, intrinsics.cy_px],
                [0.0, 0.0, 1.0],
            ]
        )
        self.distortion = np.asarray(intrinsics.distortion, np.float64).reshape(-1, 1)
        if self.distortion.size == 0:
            self.distortion = np.zeros((4, 1))

    def estimate(
        self, markers: list[MarkerDetection], capture_time_s: float, attitude: Attitude | None
    ) -> PadFix | Rejection:
        known = [m for m in markers if m.id in self._layout.corners_pad_m]
        if not known:
            return Rejection("no pad marker")
        # Corners of tiny markers are several times noisier than a large one's; while a marker
        # big enough is in view, the tiny ones only add error to the single PnP.
        big = [m for m in known if m.side_px >= self._cfg.min_pose_marker_px]
        if big:
            known = big
        ids = tuple(m.id for m in known)
        obj = self._object_points.get(ids)
        if obj is None:
            obj = self._object_points[ids] = np.concatenate([self._layout.corners_pad_m[i] for i in ids])
        img = np.concatenate([m.corners_px for m in known])
        ok, rvecs, tvecs, errors = cv2.solvePnPGeneric(
            obj, img, self.camera_matrix, self.distortion, flags=cv2.SOLVEPNP_IPPE
        )
        if not ok or not rvecs:
            return Rejection("PnP failed")
        # no attitude known: assume level (and let the reprojection error alone pick the flip)
        rot_ned_frd = attitude.rot_ned_frd() if attitude is not None else _LEVEL
        rot_ned_cam = rot_ned_frd @ self._mount.rot_frd_cam
        errors_px: list[float] = np.asarray(errors, np.float64).ravel().tolist()
        rvec, tvec = self._choose(rvecs, tvecs, errors_px, rot_ned_cam if attitude is not None else None)
        # IPPE fits an algebraic homography; one Gauss-Newton step on the true reprojection error
        # reaches what eight LM steps do (measured), and its normal matrix gives the covariance.
        img_flat = img.reshape(-1)
        projected, jac = cv2.projectPoints(obj, rvec, tvec, self.camera_matrix, self.distortion)
        j6 = jac[:, :6]
        info = j6.T @ j6
        ok_inv, info_inv = cv2.invert(info, flags=cv2.DECOMP_CHOLESKY)
        if not ok_inv:
            info_inv = np.linalg.pinv(info)
        step = info_inv @ (j6.T @ (projected.reshape(-1) - img_flat))
        rvec = rvec.reshape(3) - step[:3]
        tvec = tvec.reshape(3) - step[3:]
        projected = cv2.projectPoints(obj, rvec, tvec, self.camera_matrix, self.distortion)[0]
        residual = projected.reshape(-1) - img_flat
        rms_px = math.sqrt(float(residual @ residual) / len(known) / 4.0)
        if not rms_px <= self._cfg.max_reprojection_error_px:
            return Rejection("reprojection error over threshold", rms_px)
        position_cam = tvec.astype(np.float64)
        if position_cam[2] <= 0.0:
            return Rejection("pose behind the camera", rms_px)
        rot_cam_pad = np.asarray(cv2.Rodrigues(rvec)[0], np.float64)
        if rot_cam_pad[:, 2] @ position_cam >= 0.0:
            # The pad's face must look back at the camera.
            return Rejection("pad facing away from the camera", rms_px)

        # σ²(JᵀJ)⁻¹ with σ the observed corner error (never below the noise floor); the
        # translation block is the pad-centre covariance because the pad origin is its centre.
        sigma_px = max(rms_px, self._cfg.pixel_noise_floor_px)
        cov_cam = np.asarray(info_inv[3:, 3:] * sigma_px**2, np.float64)  # symmetric: a Cholesky inverse
        position_frd = self._mount.point_cam_to_frd(position_cam)
        # The pad's +y axis (the robot's forward) in camera, body and NED axes gives its yaw in each.
        pad_y_cam = rot_cam_pad[:, 1]
        pad_y = np.stack([pad_y_cam, self._mount.rot_frd_cam @ pad_y_cam, rot_ned_cam @ pad_y_cam])
        yaw_cam, yaw_frd, yaw_ned = pad_yaws_deg(pad_y)
        offset_ned = rot_ned_frd @ position_frd
        cov_ned = rot_ned_cam @ cov_cam @ rot_ned_cam.T
        return PadFix(
            capture_time_s=capture_time_s,
            markers=tuple(known),
            position_cam_m=position_cam,
            rot_cam_pad=rot_cam_pad,
            covariance_cam_m2=cov_cam,
            yaw_cam_deg=yaw_cam,
            position_frd_m=position_frd,
            yaw_frd_deg=yaw_frd,
            offset_ned_m=offset_ned,
            covariance_ned_m2=cov_ned,
            yaw_ned_deg=yaw_ned,
            reprojection_error_px=rms_px,
            markers_used=len(known),
            largest_marker_px=max(m.side_px for m in known),
        )

    def _choose(
        self,
        rvecs: Sequence[NDArray[Any]],
        tvecs: Sequence[NDArray[Any]],
        errors_px: list[float],
        rot_ned_cam: NDArray[np.float64] | None,
    ) -> tuple[Vec, Vec]:
        """Resolve the planar flip: among candidates that fit, the one whose face points up."""
        best = min(errors_px)
        limit = max(best * self._cfg.max_flip_error_ratio, best + self._cfg.pixel_noise_floor_px)
        candidates = [i for i in range(len(rvecs)) if errors_px[i] <= limit]
        if rot_ned_cam is None or len(candidates) == 1:
            i = min(candidates, key=lambda k: errors_px[k])
        else:
            up_cam = -rot_ned_cam[2]  # NED up (0, 0, -1) in camera axes: rot_ned_camᵀ @ up

            def tilt_from_up(k: int) -> float:
                rot, _ = cv2.Rodrigues(rvecs[k])
                return -float(rot[:, 2] @ up_cam)

            i = min(candidates, key=tilt_from_up)
        return np.asarray(rvecs[i], np.float64), np.asarray(tvecs[i], np.float64)
