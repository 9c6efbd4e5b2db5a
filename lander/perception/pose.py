"""The pad's pose from every visible marker at once, with its flip resolved and its covariance.

One PnP over all detected corners against the known layout (not an average of per-marker poses),
IPPE for its two planar candidates, gravity (the vehicle attitude) to pick the one whose face
points up, Levenberg-Marquardt refinement, then a covariance from the PnP Jacobian scaled by the
observed reprojection error, so a far, small marker weighs less than a near, large one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.config import IntrinsicsConfig, PerceptionConfig
from lander.frames import (
    CAM_FORWARD,
    CAM_RIGHT,
    FRD_FORWARD,
    FRD_RIGHT,
    NED_EAST,
    NED_NORTH,
    Attitude,
    CameraMount,
    pad_yaw_deg,
)
from lander.perception.detector import MarkerDetection
from lander.perception.layout import PadLayout

Vec = NDArray[np.float64]

# One or two LM steps after IPPE reach the accuracy of eight (measured on the test scenes).
_LM_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 2, 1e-10)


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
        obj = np.vstack([self._layout.corners_pad_m[m.id] for m in known])
        img = np.vstack([m.corners_px for m in known])
        ok, rvecs, tvecs, errors = cv2.solvePnPGeneric(
            obj, img, self.camera_matrix, self.distortion, flags=cv2.SOLVEPNP_IPPE
        )
        if not ok or not rvecs:
            return Rejection("PnP failed")
        rot_ned_cam = None
        if attitude is not None:
            rot_ned_cam = attitude.rot_ned_frd() @ self._mount.rot_frd_cam
        rvec, tvec = self._choose(
            [np.asarray(r, np.float64) for r in rvecs],
            [np.asarray(t, np.float64) for t in tvecs],
            [float(e) for e in np.asarray(errors).ravel()],
            rot_ned_cam,
        )
        # IPPE fits an algebraic homography; a few LM steps minimise the true reprojection error.
        refined = cv2.solvePnPRefineLM(
            obj, img, self.camera_matrix, self.distortion, rvec.copy(), tvec.copy(), _LM_CRITERIA
        )
        rvec, tvec = np.asarray(refined[0], np.float64), np.asarray(refined[1], np.float64)
        projected, jac = cv2.projectPoints(obj, rvec, tvec, self.camera_matrix, self.distortion)
        residual = projected.reshape(-1, 2) - img
        rms_px = float(math.sqrt(np.mean(np.sum(residual**2, axis=1))))
        if rms_px > self._cfg.max_reprojection_error_px:
            return Rejection("reprojection error over threshold", rms_px)
        position_cam = tvec.reshape(3).astype(np.float64)
        if position_cam[2] <= 0.0:
            return Rejection("pose behind the camera", rms_px)
        rot_cam_pad = np.asarray(cv2.Rodrigues(rvec)[0], np.float64)
        if rot_cam_pad[:, 2] @ position_cam >= 0.0:
            # The pad's face must look back at the camera.
            return Rejection("pad facing away from the camera", rms_px)

        cov_cam = self._covariance(np.asarray(jac[:, :6], np.float64), rms_px, len(known))
        position_frd = self._mount.point_cam_to_frd(position_cam)
        rot_frd_pad = self._mount.rot_frd_cam @ rot_cam_pad
        cov_frd = self._mount.rot_frd_cam @ cov_cam @ self._mount.rot_frd_cam.T
        # no attitude known: assume level
        rot_ned_frd = attitude.rot_ned_frd() if attitude is not None else np.eye(3)
        offset_ned = rot_ned_frd @ position_frd
        cov_ned = rot_ned_frd @ cov_frd @ rot_ned_frd.T
        return PadFix(
            capture_time_s=capture_time_s,
            markers=tuple(known),
            position_cam_m=position_cam,
            rot_cam_pad=rot_cam_pad,
            covariance_cam_m2=cov_cam,
            yaw_cam_deg=pad_yaw_deg(rot_cam_pad, CAM_FORWARD, CAM_RIGHT),
            position_frd_m=position_frd,
            yaw_frd_deg=pad_yaw_deg(rot_frd_pad, FRD_FORWARD, FRD_RIGHT),
            offset_ned_m=offset_ned,
            covariance_ned_m2=cov_ned,
            yaw_ned_deg=pad_yaw_deg(rot_ned_frd @ rot_frd_pad, NED_NORTH, NED_EAST),
            reprojection_error_px=rms_px,
            markers_used=len(known),
            largest_marker_px=max(m.side_px for m in known),
        )

    def _choose(
        self,
        rvecs: list[Vec],
        tvecs: list[Vec],
        errors_px: list[float],
        rot_ned_cam: NDArray[np.float64] | None,
    ) -> tuple[Vec, Vec]:
        """Resolve the planar flip: among candidates that fit, the one whose face points up."""
        best = min(errors_px)
        limit = max(best * self._cfg.max_flip_error_ratio, best + self._cfg.pixel_noise_floor_px)
        candidates = [i for i, e in enumerate(errors_px) if e <= limit]
        if rot_ned_cam is None or len(candidates) == 1:
            i = min(candidates, key=lambda k: errors_px[k])
        else:
            up_cam = rot_ned_cam.T @ np.array([0.0, 0.0, -1.0])

            def tilt_from_up(k: int) -> float:
                rot, _ = cv2.Rodrigues(rvecs[k])
                return -float(rot[:, 2] @ up_cam)

            i = min(candidates, key=tilt_from_up)
        return rvecs[i], tvecs[i]

    def _covariance(self, jac_rt: NDArray[np.float64], rms_px: float, n_markers: int) -> NDArray[np.float64]:
        # σ² (JᵀJ)⁻¹ with σ the observed corner error (never below the noise floor); the
        # translation block is the pad-centre covariance because the pad origin is its centre.
        sigma_px = max(rms_px, self._cfg.pixel_noise_floor_px)
        info = jac_rt.T @ jac_rt
        try:
            cov6 = np.linalg.inv(info) * sigma_px**2
        except np.linalg.LinAlgError:
            cov6 = np.linalg.pinv(info) * sigma_px**2
        cov = cov6[3:, 3:]
        return 0.5 * (cov + cov.T)
