"""What the vehicle tells the pipeline each tick, and what the pipeline tells the vehicle."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from lander.frames import Attitude


class LandedState(StrEnum):
    UNKNOWN = "unknown"
    ON_GROUND = "on_ground"
    IN_AIR = "in_air"
    TAKING_OFF = "taking_off"
    LANDING = "landing"


class FlightMode(StrEnum):
    """The autopilot modes lander cares about (PX4 names; ArduPilot's GUIDED maps to OFFBOARD)."""

    OFFBOARD = "offboard"
    HOLD = "hold"
    TAKEOFF = "takeoff"
    LAND = "land"
    RETURN = "return"
    MANUAL = "manual"
    POSCTL = "posctl"
    ALTCTL = "altctl"
    OTHER = "other"


@dataclass(frozen=True, slots=True)
class Telemetry:
    """Vehicle state as the autopilot reports it (its EKF's NED frame, its clock mapped to ours)."""

    time_s: float
    position_ned_m: tuple[float, float, float]
    velocity_ned_mps: tuple[float, float, float]
    attitude: Attitude
    armed: bool
    landed_state: LandedState
    flight_mode: FlightMode
    battery_fraction: float = 1.0
    # the GNSS receiver's own horizontal velocity (GPS_RAW_INT: speed and course), north and east,
    # and when its latest fix arrived on our clock; None: none seen
    gnss_velocity_ne_mps: tuple[float, float] | None = None
    gnss_time_s: float | None = None


class Command(StrEnum):
    """A discrete request alongside (or instead of) the velocity setpoint."""

    NONE = "none"
    DISARM = "disarm"
    # disarm whatever the autopilot's land detector says: only on the ground, pressing down and
    # not moving vertically, after normal disarms were refused for fsm.force_disarm_after_s
    FORCE_DISARM = "force_disarm"
    LAND = "land"  # hand over to the autopilot's own landing
    HOLD = "hold"  # leave offboard and hover
    RELEASE = "release"  # stop commanding at once: a pilot took over
    # delegate mode: the autopilot's own precision landing flies; lander sends it the target
    DELEGATE = "delegate"


class TargetFrame(StrEnum):
    """How a LANDING_TARGET message carries the pad (which autopilot takes which: docs/delegate.md)."""

    LOCAL_NED = "local_ned"  # position in the autopilot's local NED frame (PX4)
    BODY_FRD = "body_frd"  # position relative to the vehicle, body axes (ArduPilot)
    ANGLES = "angles"  # irlock-style angles off the optical axis, and a distance


@dataclass(frozen=True, slots=True)
class VelocityAid:
    """The vehicle's velocity over a standing pad, seen by the camera, for the autopilot's estimator
    to fuse (PX4: ODOMETRY, velocity only, body FRD; docs/delegate.md)."""

    time_s: float  # when it holds, on lander's clock
    velocity_frd_mps: tuple[float, float, float]  # body forward-right-down
    sd_mps: float  # horizontal; the vertical is sent three times as uncertain


@dataclass(frozen=True, slots=True)
class PositionAid:
    """The vehicle's position over a standing pad, seen by the camera, for the autopilot's estimator
    to fuse (PX4: ODOMETRY position, LOCAL_NED; docs/delegate.md).  In a frame pinned where the pad
    lay in the autopilot's frame at the first aid: the estimator fits its offset from its own while
    GNSS holds the position, and follows it once GNSS lets go (``pad_reference_after_s``)."""

    time_s: float  # the fix's capture, on lander's clock
    position_ned_m: tuple[float, float, float]
    sd_m: float  # horizontal; the vertical is not for fusing (sent as unknown)


@dataclass(frozen=True, slots=True)
class LandingTarget:
    """The pad as delegate mode tells the autopilot, every form of it: the adapter puts the one
    its autopilot takes (``frame``) on the wire.  Stamped with the tick's time on lander's clock."""

    time_s: float
    position_ned_m: tuple[float, float, float]  # in the autopilot's local NED frame
    offset_frd_m: tuple[float, float, float]  # pad minus vehicle, body forward-right-down
    angle_x_rad: float  # to the right of the optical axis (LANDING_TARGET.angle_x)
    angle_y_rad: float  # towards the tail (LANDING_TARGET.angle_y, as ArduPilot reads it)
    distance_m: float
    size_rad: float  # the pad's angular size
    frame: TargetFrame | None  # None: the one the autopilot takes (its profile says)
    velocity_aid: VelocityAid | None = None  # sent beside it (controller.delegate.velocity_aid)
    position_aid: PositionAid | None = None  # and in the same message (controller.delegate.position_aid)


@dataclass(frozen=True, slots=True)
class Setpoint:
    """Velocity setpoint in NED (m/s) with an absolute yaw (degrees, NED heading)."""

    velocity_ned_mps: tuple[float, float, float]
    yaw_deg: float
