"""Delegate mode's one decision: the LANDING_TARGET that tells the autopilot where the pad is.

The pad comes from the same estimate the offboard controller flies to (the filter's position now:
latency taken out, noise filtered) or, with ``controller.delegate.source: fix``, from each raw fix;
in every form an autopilot may want.  The vehicle adapter puts the one its autopilot takes on the
wire.  Pure: no I/O, no clock.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lander.control.pid import limit_norm
from lander.estimation.ground_velocity import GroundVelocity
from lander.frames import Attitude, rot_from_rpy
from lander.telemetry import LandingTarget, PositionAid, TargetFrame, VelocityAid

Vec = NDArray[np.float64]


def lead_advice(lead_s: float, gain_param: str | None, gain_per_s: float | None) -> str | None:
    """What to say when ``controller.delegate.lead_s`` does not undo the autopilot's approach to
    its target: flown with a proportional gain (PX4: ``MPC_XY_TRAJ_P``), it settles a velocity v
    v / gain beside the target, so the lead that cancels that is 1 / gain."""
    if gain_param is None or gain_per_s is None or not math.isfinite(gain_per_s) or gain_per_s <= 0.0:
        return None
    wanted_s = 1.0 / gain_per_s
    if lead_s <= 0.0 or abs(lead_s - wanted_s) <= 0.2 * wanted_s:
        return None
    return (
        f"controller.delegate.lead_s is {lead_s:g} s, but this autopilot's {gain_param} is "
        f"{gain_per_s:g}: a lead of {wanted_s:.2f} s cancels what its approach leaves (docs/delegate.md)"
    )


class OffsetTrim:
    """An integral of the pad's measured horizontal offset from the vehicle, added to the target.

    A proportional position loop (PX4's) flies its setpoint minus whatever its own velocity is
    biased by, and so settles that bias ÷ its gain beside the pad; the lead takes out the part
    lander observes, this takes out the rest, as the integral of a PI loop would.  Integrated on
    accepted fixes only (a gap of more than ``max_gap_s`` adds nothing), bounded by ``max_m``.
    """

    def __init__(self, rate_per_s: float, max_m: float, max_gap_s: float = 0.25) -> None:
        self.rate_per_s = rate_per_s
        self.max_m = max_m
        self.max_gap_s = max_gap_s
        self.trim_ne_m = np.zeros(2)
        self.last_time_s: float | None = None

    def reset(self) -> None:
        self.trim_ne_m = np.zeros(2)
        self.last_time_s = None

    def update(self, time_s: float, offset_ne_m: Vec) -> Vec:
        """The trim after a fix that puts the pad ``offset_ne_m`` from the vehicle (north, east)."""
        if self.rate_per_s > 0.0 and self.last_time_s is not None and np.all(np.isfinite(offset_ne_m)):
            dt = time_s - self.last_time_s
            if 0.0 < dt <= self.max_gap_s:
                step = self.rate_per_s * dt
                n, e, _ = limit_norm(
                    float(self.trim_ne_m[0] + step * offset_ne_m[0]),
                    float(self.trim_ne_m[1] + step * offset_ne_m[1]),
                    self.max_m,
                )
                self.trim_ne_m = np.array([n, e])
        self.last_time_s = time_s
        return self.trim_ne_m


def velocity_aid(
    ground: GroundVelocity | None,
    attitude: Attitude,
    min_sd_mps: float,
    sd_per_height_per_s: float,
    max_height_m: float,
) -> VelocityAid | None:
    """The camera's ground velocity as the autopilot's estimator takes it: body FRD (PX4 v1.17 takes
    ODOMETRY velocity in no other frame, and rotates it back with its own attitude).  Its
    uncertainty grows with the height: the offsets are tilted into NED with the autopilot's
    attitude, whose error moves them by the height times that error (on PX4 SIH about 1 degree,
    0.09 m at 5 m).  None above ``max_height_m``, without a slope, or when not finite."""
    if ground is None or not (0.0 < ground.height_m <= max_height_m):
        return None
    angles = (attitude.roll_rad, attitude.pitch_rad, attitude.yaw_rad)
    if not all(math.isfinite(a) for a in angles):
        return None
    frd = rot_from_rpy(*angles).T @ ground.velocity_ned_mps
    sd_mps = max(min_sd_mps, ground.sd_mps, sd_per_height_per_s * ground.height_m)
    if not (np.all(np.isfinite(frd)) and math.isfinite(sd_mps)):
        return None
    return VelocityAid(ground.time_s, (float(frd[0]), float(frd[1]), float(frd[2])), sd_mps)


class UnbrokenRun:
    """How long something has happened on every tick it should without a gap over ``break_s``: the
    targets fed before a hand-over, the position aids before the pad becomes the reference."""

    def __init__(self, break_s: float) -> None:
        self.break_s = break_s
        self.since_s = 0.0
        self.last_s: float | None = None

    def mark(self, time_s: float) -> None:
        if self.duration_s(time_s) is None:  # the first, or the first after a break
            self.since_s = time_s
        self.last_s = time_s

    def duration_s(self, time_s: float) -> float | None:
        """How long it has run without a break; None: not now."""
        if self.last_s is None or time_s - self.last_s > self.break_s:
            return None
        return time_s - self.since_s


class PadReference:
    """Whether the autopilot's estimator should navigate on the pad (GNSS position fusion off) this
    tick (``controller.delegate.pad_reference_after_s``).

    On once position aids have gone out ``after_s`` without a break while the autopilot lands
    (``landing``); kept through contact and disarming (``settling``); off when the landing is left
    for anything else, or when the aids stop while the vehicle is still over
    ``release_height_m``: the estimator must have GNSS back before it coasts far.  Lower than that
    the reference stays to the ground, because the camera loses the pad 0.3-0.5 m up on every
    landing, and a GNSS reset there would move the estimate (and the vehicle) just before contact."""

    def __init__(self, after_s: float | None, release_height_m: float, break_s: float) -> None:
        self.after_s = after_s
        self.release_height_m = release_height_m
        self.aids = UnbrokenRun(break_s)
        self.on = False
        self.height_m: float | None = None  # over the pad, the last known

    def update(
        self, time_s: float, aided: bool, landing: bool, settling: bool, height_m: float | None
    ) -> bool:
        if self.after_s is None:
            return False
        if aided:
            self.aids.mark(time_s)
        if height_m is not None and math.isfinite(height_m):
            self.height_m = height_m
        aided_s = self.aids.duration_s(time_s)
        if not (landing or settling):
            self.on = False
        elif not self.on:
            self.on = landing and aided_s is not None and aided_s >= self.after_s
        elif aided_s is None and landing and (self.height_m is None or self.height_m > self.release_height_m):
            self.on = False
        return self.on


def position_aid(
    capture_time_s: float,
    offset_ned_m: Vec,
    anchor_ned_m: Vec,
    min_sd_m: float,
    sd_per_height: float,
    max_height_m: float,
) -> PositionAid | None:
    """The vehicle's position from one fix that puts the pad ``offset_ned_m`` from it (pad minus
    vehicle, NED, tilted with the autopilot's attitude), in the frame pinned at ``anchor_ned_m``
    (where the pad lay in the autopilot's frame at the first aid).  Its uncertainty grows with the
    height, by the attitude's error.  None above ``max_height_m`` or when not finite."""
    offset = np.asarray(offset_ned_m, np.float64)
    height_m = float(offset[2])
    if not (0.0 < height_m <= max_height_m):
        return None
    position = np.asarray(anchor_ned_m, np.float64) - offset
    sd_m = max(min_sd_m, sd_per_height * height_m)
    if not (np.all(np.isfinite(position)) and math.isfinite(sd_m)):
        return None
    return PositionAid(capture_time_s, (float(position[0]), float(position[1]), float(position[2])), sd_m)


def landing_target(
    time_s: float,
    pad_ned_m: Vec,
    nav_ned_m: Vec,
    autopilot_ned_m: Vec,
    attitude: Attitude,
    pad_radius_m: float,
    frame: TargetFrame | None,
    offset_gain: float = 1.0,
    aid: VelocityAid | None = None,
    position: PositionAid | None = None,
) -> LandingTarget | None:
    """The pad as a landing target; None when any of it would not be finite (never send NaN).

    ``pad_ned_m`` (the estimate, or a fix) and ``nav_ned_m`` are in the dead-reckoned frame the
    estimate lives in, ``autopilot_ned_m`` is the autopilot's own position: the offset between pad
    and vehicle is carried over into the autopilot's frame.  The position carries the horizontal
    offset times ``offset_gain`` (an approach that quicker); the body-frame forms the pad itself.
    """
    offset_ned = np.asarray(pad_ned_m, np.float64) - nav_ned_m
    position_ned = autopilot_ned_m + offset_ned
    position_ned[:2] += (offset_gain - 1.0) * offset_ned[:2]
    angles = (attitude.roll_rad, attitude.pitch_rad, attitude.yaw_rad)
    if not all(math.isfinite(a) for a in angles):
        return None
    frd = rot_from_rpy(*angles).T @ offset_ned  # body-to-NED, transposed: NED to body
    distance_m = float(np.linalg.norm(offset_ned))
    if not (np.all(np.isfinite(position_ned)) and np.all(np.isfinite(frd))) or distance_m <= 1e-3:
        return None
    down = max(float(frd[2]), 1e-3)  # below the vehicle; angles are off the body's down axis
    return LandingTarget(
        time_s=time_s,
        position_ned_m=(float(position_ned[0]), float(position_ned[1]), float(position_ned[2])),
        offset_frd_m=(float(frd[0]), float(frd[1]), float(frd[2])),
        angle_x_rad=math.atan2(float(frd[1]), down),
        angle_y_rad=math.atan2(-float(frd[0]), down),
        distance_m=distance_m,
        size_rad=2.0 * math.atan2(pad_radius_m, distance_m),
        frame=frame,
        velocity_aid=aid,
        position_aid=position,
    )
