"""Keeping the pad in view of a body-fixed camera that the flight itself tilts.

To hold a speed against drag a multicopter leans into it, and its downward camera then looks
back along the track: at 7 m/s a 20° lean moves the image centre 2 m behind the drone at 6 m,
where the ±21° field of view ends.  Flying over the pad then loses it.  So the drone aims ahead
of the pad by where its lean will put the image centre: ``height × lean``, with the lean that
the pad's velocity needs.

That lean is fitted, not measured tick by tick: feeding the current tilt back into the aim point
closes a positive loop (more acceleration, more tilt, an aim further ahead, more acceleration).
The fit is a slow least squares of tan(tilt) against the vehicle's own velocity, which is the
drag of this airframe in this wind.  Pure: samples and time steps come in as arguments.

The image is wider one way than the other (69° × 43° on the thesis camera), so which way the
vehicle faces decides how much of that lean and of the pad's along-track errors it can take:
:func:`wide_axis_heading_deg` says where the wide axis points on the airframe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lander.config import CameraConfig
from lander.frames import CameraMount, wrap_angle_deg

Vec = NDArray[np.float64]


def wide_axis_heading_deg(camera: CameraConfig) -> float:
    """Heading in the body frame (0: the nose, 90: right) of the image axis with the wider field
    of view, from the intrinsics and the mount."""
    intr = camera.intrinsics
    wide_x = intr.width_px / intr.fx_px >= intr.height_px / intr.fy_px
    mount = CameraMount.from_config(camera.mount.position_frd_m, camera.mount.tilt_rpy_deg)
    axis_frd = mount.rot_frd_cam @ (np.array([1.0, 0.0, 0.0]) if wide_x else np.array([0.0, 1.0, 0.0]))
    return math.degrees(math.atan2(float(axis_frd[1]), float(axis_frd[0])))


def wide_axis_yaw_deg(course_deg: float, axis_heading_deg: float, current_yaw_deg: float) -> float:
    """The vehicle yaw that lays the wide axis (at ``axis_heading_deg`` on the body) along
    ``course_deg``: of the two that do (the axis has no front), the one nearer
    ``current_yaw_deg``, wrapped to ±180°."""
    yaw_deg = course_deg - axis_heading_deg
    if abs(wrap_angle_deg(yaw_deg - current_yaw_deg)) > 90.0:
        yaw_deg += 180.0
    return wrap_angle_deg(yaw_deg)


@dataclass
class LeanModel:
    """tan(lean) ≈ k · velocity, k fitted with exponential forgetting (per second of flight)."""

    forget_s: float = 10.0
    max_k_s_per_m: float = 0.1  # tan(lean) per m/s: 0.1 is 35° at 7 m/s
    _svv: float = 0.0
    _stv: float = 0.0

    def observe(self, dt_s: float, lean_ne: tuple[float, float], velocity_ned_mps: Vec) -> None:
        """One lean (:func:`lean_of` the vehicle's attitude) and velocity sample, from telemetry."""
        if not np.all(np.isfinite(velocity_ned_mps)):
            return
        lean = np.array(lean_ne)
        v = np.asarray(velocity_ned_mps[:2], np.float64)
        w = math.exp(-max(dt_s, 0.0) / self.forget_s)
        self._svv = w * self._svv + float(v @ v) * dt_s
        self._stv = w * self._stv + float(lean @ v) * dt_s

    @property
    def k_s_per_m(self) -> float:
        if self._svv < 1.0:  # not enough motion yet to say anything about drag
            return 0.0
        return min(max(self._stv / self._svv, 0.0), self.max_k_s_per_m)

    def view_lead_m(self, pad_velocity_ned_mps: Vec, height_m: float) -> Vec:
        """Horizontal offset (NED) to aim at, ahead of the pad, so the image centre falls on it."""
        k = self.k_s_per_m
        h = max(height_m, 0.0)
        return np.array([k * h * float(pad_velocity_ned_mps[0]), k * h * float(pad_velocity_ned_mps[1]), 0.0])


def lean_of(rot_ned_frd: NDArray[np.float64]) -> tuple[float, float] | None:
    """The lean as a horizontal tangent (north, east): where the thrust points, per metre up."""
    down = rot_ned_frd[:, 2]  # the body's down axis in NED
    if not np.all(np.isfinite(down)) or down[2] < 0.5:
        return None
    return (-float(down[0]) / float(down[2]), -float(down[1]) / float(down[2]))


@dataclass(frozen=True, slots=True)
class ViewLimit:
    """Bounds on the change of the horizontal velocity setpoint that keep the pad in view.

    The camera's ground footprint at height h is centred at ``vehicle - h × lean``: with the lean
    of now, the pad's offset from that centre is where it is in the image.  A setpoint step of Δ
    leans the vehicle by about ``K·Δ/g`` more (K: the autopilot's velocity loop gain), moving the
    centre by ``h·K·Δ/g``.  Per body axis the offset must stay within ``margin`` of the footprint's
    half size, which bounds the step.  It only ever holds a setpoint back, never drives it (a tilt
    fed back into the aim would be a positive loop), and it is off while the pad is already
    outside the bound: a pad out of view is chased on its prediction.
    """

    pad_offset_ne_m: tuple[float, float]  # pad minus vehicle, horizontal
    height_m: float
    yaw_rad: float
    lean_ne: tuple[float, float]  # the lean now, as a tangent (lean_of)
    half_forward_m: float  # the footprint's half size along the body's forward axis
    half_right_m: float
    velocity_gain_per_s: float  # the autopilot's velocity loop: acceleration per m/s of error
    margin: float = 0.8

    def offset_in_view_m(self) -> tuple[float, float]:
        """The pad's offset from the footprint's centre along body forward and right."""
        cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        h = self.height_m
        dn = self.pad_offset_ne_m[0] + h * self.lean_ne[0]
        de = self.pad_offset_ne_m[1] + h * self.lean_ne[1]
        return (dn * cy + de * sy, -dn * sy + de * cy)

    def clamp(
        self, setpoint_ne: tuple[float, float], previous_ne: tuple[float, float]
    ) -> tuple[float, float]:
        h = self.height_m
        if h <= 0.0:
            return setpoint_ne
        cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        axes = ((cy, sy), (-sy, cy))  # body forward, body right, in north/east
        halves = (self.half_forward_m, self.half_right_m)
        out = [setpoint_ne[0], setpoint_ne[1]]
        gain = 9.81 / (h * self.velocity_gain_per_s)
        for (an, ae), half, d_b in zip(axes, halves, self.offset_in_view_m(), strict=True):
            bound = self.margin * half
            if abs(d_b) > bound:
                continue  # out of view (or about to be) already: no bound to keep
            prev_b = previous_ne[0] * an + previous_ne[1] * ae
            sp_b = out[0] * an + out[1] * ae
            # a step of Δ moves the pad's offset by +h·K·Δ/g (the centre moves back)
            lo = prev_b + gain * (-bound - d_b)
            hi = prev_b + gain * (bound - d_b)
            clamped = min(max(sp_b, lo), hi)
            out[0] += (clamped - sp_b) * an
            out[1] += (clamped - sp_b) * ae
        return (out[0], out[1])
