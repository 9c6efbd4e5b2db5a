"""The pad pose's compiled arithmetic: IPPE's two planar candidates, the flip, one Gauss-Newton step.

IPPE (Collins and Bartoli, "Infinitesimal Plane-based Pose Estimation", IJCV 2014) from a
homography, written for our case (model points on the pad's plane z = 0): the two rotations that
fit the homography's first-order behaviour at the model's centroid, a linear least-squares
translation for each.  It replaces ``cv2.solvePnPGeneric(SOLVEPNP_IPPE)``, whose call cost half
of the pose (36 µs of 76 on this machine); the same candidates come out (tested against it).
The flip between them is chosen here too, from gravity.  Kernels: plain arrays in and out.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lander.perception.compiled import compiled, inverse_spd, matmul, matvec, rodrigues, rot_from_rpy

# refine_pose returns one flat array (one allocation, one return value); these index it
OUT_STATUS, OUT_RMS = 0, 1
STATUS_ILL_CONDITIONED, STATUS_BEHIND, STATUS_FACING_AWAY = 1.0, 2.0, 3.0  # 0.0: a good pose
OUT_POSITION_CAM = slice(2, 5)
OUT_ROT_CAM_PAD = slice(5, 14)
OUT_COV_CAM = slice(14, 23)
OUT_POSITION_FRD = slice(23, 26)
OUT_OFFSET_NED = slice(26, 29)
OUT_COV_NED = slice(29, 38)
OUT_YAW_CAM, OUT_YAW_FRD, OUT_YAW_NED = 38, 39, 40  # of the pad's +y axis (the robot's forward), degrees
OUT_SIZE = 41


def _refine_pose_py(
    jac: NDArray[Any],
    projected_px: NDArray[Any],
    image_px: NDArray[np.float64],
    rvec: NDArray[Any],
    tvec: NDArray[Any],
    roll_rad: float,
    pitch_rad: float,
    yaw_rad: float,
    rot_frd_cam: NDArray[np.float64],
    mount_position_frd_m: NDArray[np.float64],
    yaw_axes: NDArray[np.float64],
    noise_floor_px: float,
) -> NDArray[np.float64]:
    """One Gauss-Newton step from the PnP solution, its covariance, and the pose in every frame."""
    out = np.zeros(OUT_SIZE)
    j6 = np.ascontiguousarray(jac[:, :6])
    residual = (projected_px - image_px).ravel()
    j6t = np.ascontiguousarray(j6.T)
    ok, info_inv = inverse_spd(matmul(j6t, j6))
    if not ok:
        out[OUT_STATUS] = STATUS_ILL_CONDITIONED
        return out
    step = matvec(info_inv, matvec(j6t, residual))
    # the residual after the step, to first order (the step is a fraction of a pixel)
    after = residual - matvec(j6, step)
    rms_px = math.sqrt(np.sum(after * after) / (after.size / 2))
    rvec_new = rvec - step[:3]
    position_cam = tvec - step[3:]
    rot_cam_pad = rodrigues(rvec_new)
    if position_cam[2] <= 0.0:
        out[OUT_STATUS] = STATUS_BEHIND
    elif np.sum(rot_cam_pad[:, 2] * position_cam) >= 0.0:
        out[OUT_STATUS] = STATUS_FACING_AWAY  # the pad's face must look back at the camera
    # σ²(JᵀJ)⁻¹ with σ the observed corner error (never below the noise floor); the translation
    # block is the pad-centre covariance because the pad origin is its centre
    sigma_px = max(rms_px, noise_floor_px)
    cov_cam = np.ascontiguousarray(info_inv[3:, 3:]) * sigma_px**2
    rot_ned_frd = rot_from_rpy(roll_rad, pitch_rad, yaw_rad)
    rot_ned_cam = matmul(rot_ned_frd, rot_frd_cam)
    position_frd = matvec(rot_frd_cam, position_cam) + mount_position_frd_m
    out[OUT_RMS] = rms_px
    out[OUT_POSITION_CAM] = position_cam
    out[OUT_ROT_CAM_PAD] = rot_cam_pad.ravel()
    out[OUT_COV_CAM] = cov_cam.ravel()
    out[OUT_POSITION_FRD] = position_frd
    out[OUT_OFFSET_NED] = matvec(rot_ned_frd, position_frd)
    out[OUT_COV_NED] = matmul(matmul(rot_ned_cam, cov_cam), np.ascontiguousarray(rot_ned_cam.T)).ravel()
    # yaw of the pad's +y axis in each frame, with that frame's forward and right (lander.frames)
    pad_y_cam = np.ascontiguousarray(rot_cam_pad[:, 1])
    pad_y = (pad_y_cam, matvec(rot_frd_cam, pad_y_cam), matvec(rot_ned_cam, pad_y_cam))
    for f in range(3):
        forward = np.sum(pad_y[f] * yaw_axes[f, 0])
        right = np.sum(pad_y[f] * yaw_axes[f, 1])
        out[OUT_YAW_CAM + f] = math.degrees(math.atan2(right, forward))
    return out


refine_pose = compiled(_refine_pose_py)


def _normalise(pts: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hartley's normalisation: the points moved to centroid 0 and scaled to mean distance √2."""
    n = pts.shape[0]
    mx = np.mean(pts[:, 0])
    my = np.mean(pts[:, 1])
    dist = 0.0
    for i in range(n):
        dist += math.hypot(pts[i, 0] - mx, pts[i, 1] - my)
    scale = math.sqrt(2.0) / max(dist / n, 1e-12)
    scaled = np.empty((n, 2))
    for i in range(n):
        scaled[i, 0] = (pts[i, 0] - mx) * scale
        scaled[i, 1] = (pts[i, 1] - my) * scale
    transform = np.array([[scale, 0.0, -scale * mx], [0.0, scale, -scale * my], [0.0, 0.0, 1.0]])
    return scaled, transform


_normalise_compiled = compiled(_normalise)


def _homography(
    model_xy: NDArray[np.float64], image_xy: NDArray[np.float64]
) -> tuple[bool, NDArray[np.float64]]:
    """H (H[2, 2] = 1) taking model (x, y) to image points, by DLT on normalised data."""
    model_n, t_model = _normalise_compiled(model_xy)
    image_n, t_image = _normalise_compiled(image_xy)
    ata = np.zeros((8, 8))
    atb = np.zeros(8)
    row = np.empty(8)
    for i in range(model_n.shape[0]):
        x, y = model_n[i, 0], model_n[i, 1]
        for axis in range(2):
            target = image_n[i, axis]
            row[:] = 0.0
            row[3 * axis] = x
            row[3 * axis + 1] = y
            row[3 * axis + 2] = 1.0
            row[6] = -target * x
            row[7] = -target * y
            for a in range(8):
                atb[a] += row[a] * target
                for b in range(8):
                    ata[a, b] += row[a] * row[b]
    ok, inv = inverse_spd(ata)
    if not ok:
        return False, np.eye(3)
    h = matvec(inv, atb)
    hn = np.array([[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], 1.0]])
    # undo the normalisations: H = T_image⁻¹ · Hn · T_model
    scale, ox, oy = t_image[0, 0], t_image[0, 2], t_image[1, 2]
    t_image_inv = np.array(
        [[1.0 / scale, 0.0, -ox / scale], [0.0, 1.0 / scale, -oy / scale], [0.0, 0.0, 1.0]]
    )
    hom = matmul(matmul(t_image_inv, hn), t_model)
    if abs(hom[2, 2]) < 1e-12:
        return False, hom
    return True, hom / hom[2, 2]


_homography_compiled = compiled(_homography)


def _ippe_rotations(hom: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """IPPE's two rotations from H (model centred at its origin, image in normalised coordinates)."""
    # the homography's Jacobian at the model origin, and where that origin lands
    j00 = hom[0, 0] - hom[2, 0] * hom[0, 2]
    j01 = hom[0, 1] - hom[2, 1] * hom[0, 2]
    j10 = hom[1, 0] - hom[2, 0] * hom[1, 2]
    j11 = hom[1, 1] - hom[2, 1] * hom[1, 2]
    p, q = hom[0, 2], hom[1, 2]
    # rv: the rotation taking the z axis onto the ray through (p, q, 1)
    nrm = math.sqrt(p * p + q * q + 1.0)
    ax, ay, az = p / nrm, q / nrm, 1.0 / nrm
    d = 1.0 / (1.0 + az)
    rv = np.array(
        [
            [1.0 - ax * ax * d, -ax * ay * d, ax],
            [-ax * ay * d, 1.0 - ay * ay * d, ay],
            [-ax, -ay, 1.0 - (ax * ax + ay * ay) * d],
        ]
    )
    b00 = rv[0, 0] - p * rv[2, 0]
    b01 = rv[0, 1] - p * rv[2, 1]
    b10 = rv[1, 0] - q * rv[2, 0]
    b11 = rv[1, 1] - q * rv[2, 1]
    inv_det = 1.0 / (b00 * b11 - b01 * b10)
    a00 = inv_det * (b11 * j00 - b01 * j10)
    a01 = inv_det * (b11 * j01 - b01 * j11)
    a10 = inv_det * (-b10 * j00 + b00 * j10)
    a11 = inv_det * (-b10 * j01 + b00 * j11)
    # A's largest singular value scales it to the top-left 2×2 of a rotation
    s00 = a00 * a00 + a01 * a01
    s01 = a00 * a10 + a01 * a11
    s11 = a10 * a10 + a11 * a11
    gamma = math.sqrt(0.5 * (s00 + s11 + math.sqrt((s00 - s11) ** 2 + 4.0 * s01 * s01)))
    r00, r01, r10, r11 = a00 / gamma, a01 / gamma, a10 / gamma, a11 / gamma
    c0 = math.sqrt(max(1.0 - r00 * r00 - r10 * r10, 0.0))
    c1 = math.sqrt(max(1.0 - r01 * r01 - r11 * r11, 0.0))
    if -r00 * r01 - r10 * r11 < 0.0:
        c1 = -c1
    # the two solutions differ in the sign of the third row of the first two columns (the flip)
    first = np.array(
        [[r00, r01, c1 * r10 - c0 * r11], [r10, r11, c0 * r01 - c1 * r00], [c0, c1, r00 * r11 - r01 * r10]]
    )
    second = np.array(
        [[r00, r01, c0 * r11 - c1 * r10], [r10, r11, c1 * r00 - c0 * r01], [-c0, -c1, r00 * r11 - r01 * r10]]
    )
    return matmul(rv, first), matmul(rv, second)


_ippe_rotations_compiled = compiled(_ippe_rotations)


def _translation(
    model_xy: NDArray[np.float64], image_xy: NDArray[np.float64], rot: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The least-squares translation for a given rotation (linear in normalised coordinates):
    u·(rz + tz) = rx + tx and v·(rz + tz) = ry + ty for every point."""
    ata = np.zeros((3, 3))
    atb = np.zeros(3)
    n = model_xy.shape[0]
    for i in range(n):
        x, y = model_xy[i, 0], model_xy[i, 1]
        rx = rot[0, 0] * x + rot[0, 1] * y
        ry = rot[1, 0] * x + rot[1, 1] * y
        rz = rot[2, 0] * x + rot[2, 1] * y
        u, v = image_xy[i, 0], image_xy[i, 1]
        # rows (1, 0, -u) and (0, 1, -v)
        ata[0, 2] -= u
        ata[1, 2] -= v
        ata[2, 2] += u * u + v * v
        atb[0] += u * rz - rx
        atb[1] += v * rz - ry
        atb[2] += -u * (u * rz - rx) - v * (v * rz - ry)
    ata[0, 0] = n
    ata[1, 1] = n
    ata[2, 0] = ata[0, 2]
    ata[2, 1] = ata[1, 2]
    ok, inv = inverse_spd(ata)
    return matvec(inv, atb) if ok else np.zeros(3)


_translation_compiled = compiled(_translation)


def _reprojection_rms_px(
    model_xy: NDArray[np.float64],
    image_norm: NDArray[np.float64],
    rot: NDArray[np.float64],
    t: NDArray[np.float64],
    fx_px: float,
    fy_px: float,
) -> float:
    sq = 0.0
    n = model_xy.shape[0]
    for i in range(n):
        x, y = model_xy[i, 0], model_xy[i, 1]
        pz = rot[2, 0] * x + rot[2, 1] * y + t[2]
        if pz <= 1e-9:
            return 1e12  # behind the camera: never the better candidate
        px = (rot[0, 0] * x + rot[0, 1] * y + t[0]) / pz
        py = (rot[1, 0] * x + rot[1, 1] * y + t[1]) / pz
        sq += (fx_px * (px - image_norm[i, 0])) ** 2 + (fy_px * (py - image_norm[i, 1])) ** 2
    return math.sqrt(sq / (2 * n))


_reprojection_rms_px_compiled = compiled(_reprojection_rms_px)


def _ippe_py(
    model_xy: NDArray[np.float64],
    image_norm: NDArray[Any],
    fx_px: float,
    fy_px: float,
    roll_rad: float,
    pitch_rad: float,
    yaw_rad: float,
    rot_frd_cam: NDArray[np.float64],
    use_gravity: bool,
    max_error_ratio: float,
    noise_floor_px: float,
) -> tuple[bool, NDArray[np.float64], NDArray[np.float64], float]:
    """IPPE's two poses of the pad (camera←pad, from normalised image points), then the flip:
    among the candidates whose reprojection error is within ``max_error_ratio`` (or the noise
    floor) of the best, the one whose face points up.  (ok, rotation, translation, its RMS px)."""
    n = model_xy.shape[0]
    mx = np.mean(model_xy[:, 0])
    my = np.mean(model_xy[:, 1])
    centred = np.empty((n, 2))
    for i in range(n):
        centred[i, 0] = model_xy[i, 0] - mx
        centred[i, 1] = model_xy[i, 1] - my
    ok, hom = _homography_compiled(centred, image_norm)
    if not ok:
        return False, np.eye(3), np.zeros(3), 0.0
    rot_a, rot_b = _ippe_rotations_compiled(hom)
    # back from the centred model: X_cam = R (X - m) + t = R X + (t - R m)
    t_a = _translation_compiled(centred, image_norm, rot_a) - (rot_a[:, 0] * mx + rot_a[:, 1] * my)
    t_b = _translation_compiled(centred, image_norm, rot_b) - (rot_b[:, 0] * mx + rot_b[:, 1] * my)
    err_a = _reprojection_rms_px_compiled(model_xy, image_norm, rot_a, t_a, fx_px, fy_px)
    err_b = _reprojection_rms_px_compiled(model_xy, image_norm, rot_b, t_b, fx_px, fy_px)
    pick_a = err_a <= err_b
    if use_gravity:
        best = min(err_a, err_b)
        limit = max(best * max_error_ratio, best + noise_floor_px)
        if err_a <= limit and err_b <= limit:
            # NED down (0, 0, 1) in camera axes: rot_frd_camᵀ @ (third row of rot_ned_frd); the
            # pad's normal (third column) should point against it
            rot_ned_frd = rot_from_rpy(roll_rad, pitch_rad, yaw_rad)
            down = matvec(np.ascontiguousarray(rot_frd_cam.T), np.ascontiguousarray(rot_ned_frd[2]))
            up_a = -(rot_a[0, 2] * down[0] + rot_a[1, 2] * down[1] + rot_a[2, 2] * down[2])
            up_b = -(rot_b[0, 2] * down[0] + rot_b[1, 2] * down[1] + rot_b[2, 2] * down[2])
            pick_a = up_a >= up_b
    if pick_a:
        return True, rot_a, t_a, err_a
    return True, rot_b, t_b, err_b


ippe = compiled(_ippe_py)


def warm_up() -> None:
    """Compile (or load from the cache) before the first frame, not during it."""
    model = np.array([[-0.1, 0.1], [0.1, 0.1], [0.1, -0.1], [-0.1, -0.1]])
    image = model * np.array([1.0, -1.0]) / 2.0  # a pad 2 m below, seen from above
    t = ippe(model, image, 600.0, 600.0, 0.0, 0.0, 0.0, np.eye(3), True, 3.0, 0.3)[2]
    jac = np.zeros((8, 14))
    jac[:, :6] = np.tile(np.eye(6), (2, 1))[:8]
    refine_pose(
        jac,
        image * 600.0,
        image * 600.0,
        np.zeros(3),
        t,
        0.0,
        0.0,
        0.0,
        np.eye(3),
        np.zeros(3),
        np.zeros((3, 2, 3)),
        0.3,
    )
