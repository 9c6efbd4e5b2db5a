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


@dataclass(frozen=True, slots=True)
class Setpoint:
    """Velocity setpoint in NED (m/s) with an absolute yaw (degrees, NED heading)."""

    velocity_ned_mps: tuple[float, float, float]
    yaw_deg: float
