"""The pad's pose from every visible marker at once, with its flip resolved and its covariance.

One PnP over all detected corners against the known layout (not an average of per-marker poses):
IPPE's two planar candidates, gravity (the vehicle attitude) to pick the one whose face points
up, one Gauss-Newton step on the reprojection error, then a covariance from the PnP Jacobian
scaled by the observed reprojection error, so a far, small marker weighs less than a near, large
one.  This module holds the estimator and its outputs; the arithmetic is compiled, in
:mod:`lander.perception.pose_kernels`, and OpenCV does undistortion and projection.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.config import IntrinsicsConfig, PerceptionConfig
from lander.frames import YAW_AXES_CAM_FRD_NED, Attitude, CameraMount
from lander.perception.detector import MarkerDetection
from lander.perception.layout import PadLayout
from lander.perception.pose_kernels import (
    OUT_COV_CAM,
    OUT_COV_NED,
    OUT_OFFSET_NED,
    OUT_POSITION_CAM,
    OUT_POSITION_FRD,
    OUT_RMS,
    OUT_ROT_CAM_PAD,
    OUT_STATUS,
    OUT_YAW_CAM,
    OUT_YAW_FRD,
    OUT_YAW_NED,
    STATUS_BEHIND,
    STATUS_FACING_AWAY,
    STATUS_ILL_CONDITIONED,
    ippe,
    refine_pose,
    warm_up,
)

Vec = NDArray[np.float64]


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
        # per set of ids seen: the model corners, and their (x, y) on the pad's plane
        self._object_points: dict[tuple[int, ...], tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self._mount_position_frd_m = np.asarray(mount.position_frd_m, np.float64)
        warm_up()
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
        # Corners of tiny markers are several times noisier than a large one's; while a marker
        # big enough is in view, the tiny ones only add error to the single PnP.
        known, big = [], []
        for m in markers:
            if m.id in self._layout.corners_pad_m:
                known.append(m)
                if m.side_px >= self._cfg.min_pose_marker_px:
                    big.append(m)
        if not known:
            return Rejection("no pad marker")
        if big:
            known = big
        ids = tuple(m.id for m in known)
        model = self._object_points.get(ids)
        if model is None:
            obj = np.concatenate([self._layout.corners_pad_m[i] for i in ids])
            model = self._object_points[ids] = (obj, np.ascontiguousarray(obj[:, :2]))
        obj, obj_xy = model
        img = np.concatenate([m.corners_px for m in known])
        image_norm = cv2.undistortPoints(img.reshape(-1, 1, 2), self.camera_matrix, self.distortion)
        # no attitude known: assume level (and let the reprojection error alone pick the flip)
        rpy = (
            (0.0, 0.0, 0.0) if attitude is None else (attitude.roll_rad, attitude.pitch_rad, attitude.yaw_rad)
        )
        ok, rot, tvec, _ = ippe(
            obj_xy,
            image_norm.reshape(-1, 2),
            self.camera_matrix[0, 0],
            self.camera_matrix[1, 1],
            *rpy,
            self._mount.rot_frd_cam,
            attitude is not None,
            self._cfg.max_flip_error_ratio,
            self._cfg.pixel_noise_floor_px,
        )
        if not ok:
            return Rejection("PnP failed")
        rvec = cv2.Rodrigues(rot)[0]
        # IPPE fits an algebraic homography; one Gauss-Newton step on the true reprojection error
        # reaches what eight LM steps do (measured), and its normal matrix gives the covariance.
        projected, jac = cv2.projectPoints(obj, rvec, tvec, self.camera_matrix, self.distortion)
        out = refine_pose(
            jac,
            projected.reshape(-1, 2),
            img,
            rvec.reshape(3),
            tvec,
            *rpy,
            self._mount.rot_frd_cam,
            self._mount_position_frd_m,
            YAW_AXES_CAM_FRD_NED,
            self._cfg.pixel_noise_floor_px,
        )
        rms_px = float(out[OUT_RMS])
        status = out[OUT_STATUS]
        if status == STATUS_ILL_CONDITIONED:
            return Rejection("PnP ill-conditioned")
        if not rms_px <= self._cfg.max_reprojection_error_px:
            return Rejection("reprojection error over threshold", rms_px)
        if status == STATUS_BEHIND:
            return Rejection("pose behind the camera", rms_px)
        if status == STATUS_FACING_AWAY:
            return Rejection("pad facing away from the camera", rms_px)
        return PadFix(
            capture_time_s=capture_time_s,
            markers=tuple(known),
            position_cam_m=out[OUT_POSITION_CAM],
            rot_cam_pad=out[OUT_ROT_CAM_PAD].reshape(3, 3),
            covariance_cam_m2=out[OUT_COV_CAM].reshape(3, 3),
            yaw_cam_deg=float(out[OUT_YAW_CAM]),
            position_frd_m=out[OUT_POSITION_FRD],
            yaw_frd_deg=float(out[OUT_YAW_FRD]),
            offset_ned_m=out[OUT_OFFSET_NED],
            covariance_ned_m2=out[OUT_COV_NED].reshape(3, 3),
            yaw_ned_deg=float(out[OUT_YAW_NED]),
            reprojection_error_px=rms_px,
            markers_used=len(known),
            largest_marker_px=max([m.side_px for m in known]),
        )
