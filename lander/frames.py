"""Every coordinate frame of lander and every conversion between them.

Frames (all right-handed, metres and radians unless a name says otherwise):

* ``ned``  — world, North-East-Down, as PX4 and MAVSDK report local position.
* ``frd``  — vehicle body, Forward-Right-Down, origin at the vehicle centre.
* ``cam``  — camera optical frame as OpenCV uses it: x right in the image, y down, z along the
  optical axis (out of the lens).
* ``pad``  — the landing pad: origin at the pad centre, x right and y up on the printed pad
  (y is the robot's forward), z out of the pad's face (up, when the pad lies on a roof).

Naming: ``rot_a_b`` is the rotation matrix taking a vector expressed in frame b to frame a, so
``v_a = rot_a_b @ v_b``.  Attitude is roll, pitch, yaw of ``frd`` relative to ``ned`` (ZYX order,
as MAVLink ATTITUDE reports it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]
Mat = NDArray[np.float64]

# A camera looking straight down with the image top towards the vehicle's nose: image x is body
# right, image y is body backward, the optical axis is body down.  Columns are cam axes in frd.
ROT_FRD_CAM_DOWN: Mat = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def rot_from_rpy(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Mat:
    """ZYX (yaw, then pitch, then roll) rotation: body→parent for aerospace Euler angles.

    Written out as the product Rz(yaw)·Ry(pitch)·Rx(roll): it runs once per frame and per tick.
    """
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_from_rot(rot: Mat) -> tuple[float, float, float]:
    """Inverse of :func:`rot_from_rpy` (pitch limited to ±90°)."""
    pitch = -math.asin(max(-1.0, min(1.0, float(rot[2, 0]))))
    roll = math.atan2(float(rot[2, 1]), float(rot[2, 2]))
    yaw = math.atan2(float(rot[1, 0]), float(rot[0, 0]))
    return roll, pitch, yaw


def rot_from_quaternion(w: float, x: float, y: float, z: float) -> Mat:
    """Rotation matrix of a unit quaternion (Hamilton, scalar first, as MAVLink sends it)."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n == 0.0 or not math.isfinite(n):
        raise ValueError("quaternion has zero or non-finite norm")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_from_rpy(
    roll_rad: float, pitch_rad: float, yaw_rad: float
) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the ZYX Euler angles, as MAVLink's ATTITUDE_QUATERNION."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quaternion_from_rot(rot: Mat) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method: no Euler angles, so
    no gimbal lock)."""
    m = np.asarray(rot, np.float64)
    trace = float(m[0, 0] + m[1, 1] + m[2, 2])
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    w, x, y, z = (float(v) for v in q)
    return (w, x, y, z) if w >= 0.0 else (-w, -x, -y, -z)


# NED's axes in ENU (the z-up frame of viewers such as Foxglove's 3D panel): north is ENU's y,
# east its x, down its -z.
ROT_ENU_NED: Mat = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def ned_to_geodetic(
    position_ned_m: tuple[float, float, float], origin_lat_lon_alt: tuple[float, float, float]
) -> tuple[float, float, float]:
    """Latitude and longitude (degrees) and altitude AMSL (m) of a local NED point (flat earth)."""
    lat0, lon0, alt0 = origin_lat_lon_alt
    earth_radius_m = 6_371_000.0
    lat = lat0 + math.degrees(position_ned_m[0] / earth_radius_m)
    lon = lon0 + math.degrees(position_ned_m[1] / (earth_radius_m * math.cos(math.radians(lat0))))
    return lat, lon, alt0 - position_ned_m[2]


def geodetic_to_ned(
    lat_deg: float, lon_deg: float, alt_m: float, origin_lat_lon_alt: tuple[float, float, float]
) -> tuple[float, float, float]:
    """Inverse of :func:`ned_to_geodetic` (flat earth about the origin)."""
    lat0, lon0, alt0 = origin_lat_lon_alt
    earth_radius_m = 6_371_000.0
    north = math.radians(lat_deg - lat0) * earth_radius_m
    east = math.radians(lon_deg - lon0) * earth_radius_m * math.cos(math.radians(lat0))
    return north, east, alt0 - alt_m


def wrap_angle_rad(angle_rad: float) -> float:
    """Wrap to [-π, π)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def wrap_angle_deg(angle_deg: float) -> float:
    """Wrap to [-180°, 180°)."""
    return math.degrees(wrap_angle_rad(math.radians(angle_deg)))


@dataclass(frozen=True, slots=True)
class Attitude:
    """Vehicle attitude: body FRD relative to NED, radians."""

    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0

    def rot_ned_frd(self) -> Mat:
        return rot_from_rpy(self.roll_rad, self.pitch_rad, self.yaw_rad)


@dataclass(frozen=True, slots=True)
class CameraMount:
    """Where the camera sits on the body: its optical centre in FRD and its orientation."""

    position_frd_m: tuple[float, float, float] = (0.07, 0.0, 0.0)
    rot_frd_cam: Mat = field(default_factory=ROT_FRD_CAM_DOWN.copy)

    @staticmethod
    def from_config(
        position_frd_m: tuple[float, float, float], tilt_rpy_deg: tuple[float, float, float]
    ) -> CameraMount:
        """A mount tilted by ``tilt_rpy_deg`` (about body axes) away from looking straight down."""
        r, p, y = (math.radians(a) for a in tilt_rpy_deg)
        return CameraMount(position_frd_m, rot_from_rpy(r, p, y) @ ROT_FRD_CAM_DOWN)

    def point_cam_to_frd(self, p_cam: Vec) -> Vec:
        return np.asarray(self.rot_frd_cam @ p_cam + self.position_frd_m, np.float64)

    def point_frd_to_cam(self, p_frd: Vec) -> Vec:
        return np.asarray(self.rot_frd_cam.T @ (p_frd - np.asarray(self.position_frd_m)), np.float64)


def point_frd_to_ned_offset(p_frd: Vec, attitude: Attitude) -> Vec:
    """Offset in NED (from the vehicle centre) of a point given in body FRD: tilt-compensated."""
    return attitude.rot_ned_frd() @ p_frd


# Forward/right axes used to report yaw in each frame.
CAM_FORWARD: Vec = np.array([0.0, -1.0, 0.0])  # image up
CAM_RIGHT: Vec = np.array([1.0, 0.0, 0.0])
FRD_FORWARD: Vec = np.array([1.0, 0.0, 0.0])
FRD_RIGHT: Vec = np.array([0.0, 1.0, 0.0])
NED_NORTH: Vec = np.array([1.0, 0.0, 0.0])
NED_EAST: Vec = np.array([0.0, 1.0, 0.0])

# A direction's yaw in a frame is atan2(v·right, v·forward) with that frame's axes below; the pad's
# yaw is its +y axis's (the robot's forward).  As one array for compiled code: per frame (camera,
# body, NED), forward then right.
YAW_AXES_CAM_FRD_NED: Mat = np.array(
    [[CAM_FORWARD, CAM_RIGHT], [FRD_FORWARD, FRD_RIGHT], [NED_NORTH, NED_EAST]], np.float64
)


def attitude_at(samples: Sequence[tuple[float, Attitude]], time_s: float) -> Attitude | None:
    """Linear interpolation in a time-ordered attitude history (yaw across ±π handled)."""
    if not samples:
        return None
    if time_s <= samples[0][0]:
        return samples[0][1]
    if time_s >= samples[-1][0]:
        return samples[-1][1]
    for (t0, a0), (t1, a1) in zip(samples, list(samples)[1:], strict=False):
        if t0 <= time_s <= t1:
            w = (time_s - t0) / (t1 - t0) if t1 > t0 else 1.0
            return Attitude(
                a0.roll_rad + w * (a1.roll_rad - a0.roll_rad),
                a0.pitch_rad + w * (a1.pitch_rad - a0.pitch_rad),
                wrap_angle_rad(a0.yaw_rad + w * wrap_angle_rad(a1.yaw_rad - a0.yaw_rad)),
            )
    return samples[-1][1]
