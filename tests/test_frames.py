from __future__ import annotations

import math

import numpy as np

from lander.frames import (
    Attitude,
    CameraMount,
    point_frd_to_ned_offset,
    rot_from_quaternion,
    rot_from_rpy,
    rpy_from_rot,
)


def test_default_mount_looks_down_with_image_top_forward() -> None:
    mount = CameraMount()
    # a point straight along the optical axis is below the camera
    below = mount.point_cam_to_frd(np.array([0.0, 0.0, 2.0]))
    assert np.allclose(below, [0.07, 0.0, 2.0])
    # image right is body right, image down is body backward
    assert np.allclose(mount.rot_frd_cam @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(mount.rot_frd_cam @ [0, 1, 0], [-1, 0, 0])
    p = np.array([0.3, -0.2, 4.0])
    assert np.allclose(mount.point_frd_to_cam(mount.point_cam_to_frd(p)), p)


def test_tilted_vehicle_gets_true_ned_offset() -> None:
    # Vehicle pitched nose-up 10°: a pad straight below in NED appears ahead... compensated here.
    att = Attitude(0.0, math.radians(10.0), math.radians(30.0))
    offset_ned = np.array([0.0, 0.0, 5.0])
    offset_frd = att.rot_ned_frd().T @ offset_ned
    assert abs(offset_frd[0]) > 0.5  # the camera sees it displaced
    assert np.allclose(point_frd_to_ned_offset(offset_frd, att), offset_ned)


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_written_out_rotation_is_yaw_pitch_roll() -> None:
    rng = np.random.default_rng(1)
    for roll, pitch, yaw in rng.uniform(-math.pi, math.pi, (50, 3)):
        product = _rot_z(yaw) @ _rot_y(pitch) @ _rot_x(roll)
        assert np.allclose(rot_from_rpy(roll, pitch, yaw), product, atol=1e-12)


def test_euler_and_quaternion_agree() -> None:
    roll, pitch, yaw = 0.1, -0.2, 2.5
    rot = rot_from_rpy(roll, pitch, yaw)
    assert np.allclose(rpy_from_rot(rot), (roll, pitch, yaw))
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    q = (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
    assert np.allclose(rot_from_quaternion(*q), rot)


def test_quaternion_from_rot_inverts_rot_from_quaternion_everywhere() -> None:
    from lander.frames import ROT_ENU_NED, quaternion_from_rot, rot_from_quaternion

    rng = np.random.default_rng(4)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        rot = rot_from_quaternion(*q)
        assert np.allclose(rot_from_quaternion(*quaternion_from_rot(rot)), rot, atol=1e-12)
    # pitch ±90° (a camera looking straight down is a yaw, but a tilted mount can be this)
    for rot in (rot_from_rpy(0.3, math.pi / 2, -1.0), rot_from_rpy(0.0, -math.pi / 2, 2.0), ROT_ENU_NED):
        assert np.allclose(rot_from_quaternion(*quaternion_from_rot(rot)), rot, atol=1e-12)
    # the z-up frame: north is ENU's y, down its -z
    assert np.allclose(ROT_ENU_NED @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert np.allclose(ROT_ENU_NED @ [0.0, 0.0, 1.0], [0.0, 0.0, -1.0])
