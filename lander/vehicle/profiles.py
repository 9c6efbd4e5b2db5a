"""What differs between autopilots, as data: one small profile each, chosen from the heartbeat.

The MAVSDK adapter is one class; where PX4 and ArduPilot behave differently it asks the profile:
which flight modes our own commands lead to (anything else while we fly is a pilot's takeover),
which messages must be requested at connect (ArduPilot streams nothing unasked, and MAVSDK's
``is_armable`` comes from SYS_STATUS), and which simulator message carries the true state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from lander.telemetry import FlightMode, TargetFrame

# MAVLink message ids (common dialect)
SYS_STATUS = 1
SIM_STATE = 108
HIL_STATE_QUATERNION = 115
HOME_POSITION = 242
EXTENDED_SYS_STATE = 245


@dataclass(frozen=True, slots=True)
class TruthSample:
    """A simulator's true state, geodetic, as the autopilot's SITL sends it."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    velocity_ned_mps: tuple[float, float, float]
    quaternion_wxyz: tuple[float, float, float, float]


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def px4_truth(f: Mapping[str, Any]) -> TruthSample | None:
    """PX4 SIH's HIL_STATE_QUATERNION: degE7, mm, cm/s."""
    q = f.get("attitude_quaternion")
    if not q or len(q) != 4:
        return None
    s = TruthSample(
        f["lat"] * 1e-7,
        f["lon"] * 1e-7,
        f["alt"] * 1e-3,
        (f["vx"] * 0.01, f["vy"] * 0.01, f["vz"] * 0.01),
        (float(q[0]), float(q[1]), float(q[2]), float(q[3])),
    )
    return s if _finite(s.lat_deg, s.lon_deg, s.alt_m, *s.velocity_ned_mps, *s.quaternion_wxyz) else None


def ardupilot_truth(f: Mapping[str, Any]) -> TruthSample | None:
    """ArduPilot SITL's SIM_STATE: the integer degE7 fields when sent (float32 degrees resolve only
    ~0.4 m), metres, m/s."""
    lat = f["lat_int"] * 1e-7 if f.get("lat_int") else float(f["lat"])
    lon = f["lon_int"] * 1e-7 if f.get("lon_int") else float(f["lon"])
    s = TruthSample(
        lat,
        lon,
        float(f["alt"]),
        (float(f["vn"]), float(f["ve"]), float(f["vd"])),
        (float(f["q1"]), float(f["q2"]), float(f["q3"]), float(f["q4"])),
    )
    return s if _finite(s.lat_deg, s.lon_deg, s.alt_m, *s.velocity_ned_mps, *s.quaternion_wxyz) else None


@dataclass(frozen=True, slots=True)
class AutopilotProfile:
    name: str
    truth_message: str
    truth_message_id: int
    parse_truth: Callable[[Mapping[str, Any]], TruthSample | None]
    # messages requested by MAV_CMD_SET_MESSAGE_INTERVAL at connect, with their rates
    streams_hz: tuple[tuple[int, float], ...]
    # the modes our own commands lead to: any other mode while we fly is a takeover
    after_takeoff: frozenset[FlightMode]
    after_stop: frozenset[FlightMode]
    after_land: frozenset[FlightMode]
    after_hold: frozenset[FlightMode]
    # delegate mode: the LANDING_TARGET form the autopilot takes, the modes its precision landing
    # shows, and its parameters: each with the values it must have (None: any, reported)
    target_frame: TargetFrame = TargetFrame.LOCAL_NED
    after_precision_land: frozenset[FlightMode] = frozenset()
    precision_land_params: tuple[tuple[str, float | None], ...] = ()
    # of those, the gain its precision landing flies to the target with (control.delegate.lead_advice)
    target_gain_param: str | None = None
    # whether a forced disarm may follow its precision landing: ArduPilot's LAND following a moving
    # target never disarmed by itself; PX4's land detector does, and PX4 reports LANDING while its
    # precision landing hovers (a timed-out target 0.2 m over the ground, measured on SITL), where
    # a forced disarm would drop the vehicle
    force_disarm_when_delegating: bool = True
    # the estimator parameter whose bit 0 fuses GNSS position (controller.delegate.pad_reference_after_s
    # clears it, so the estimator navigates on the camera's position aid); None: not offered
    gnss_position_param: str | None = None


PX4 = AutopilotProfile(
    name="px4",
    truth_message="HIL_STATE_QUATERNION",
    truth_message_id=HIL_STATE_QUATERNION,
    parse_truth=px4_truth,
    streams_hz=(),
    after_takeoff=frozenset({FlightMode.TAKEOFF, FlightMode.HOLD}),
    after_stop=frozenset({FlightMode.HOLD}),
    after_land=frozenset({FlightMode.LAND, FlightMode.HOLD}),
    after_hold=frozenset({FlightMode.HOLD}),
    # v1.17's MAVLink receiver takes a LANDING_TARGET position only in MAV_FRAME_LOCAL_NED (as the
    # target pose, no estimator); angles go to landing_target_estimator, which it runs only when
    # started (`landing_target_estimator start`; SIH's airframe does not): docs/delegate.md
    target_frame=TargetFrame.LOCAL_NED,
    after_precision_land=frozenset({FlightMode.OTHER, FlightMode.LAND}),  # AUTO_PRECLAND: MAVSDK's UNKNOWN
    precision_land_params=(
        ("PLD_BTOUT", None),
        ("PLD_HACC_RAD", None),
        ("PLD_FAPPR_ALT", None),
        ("PLD_SRCH_ALT", None),
        ("PLD_SRCH_TOUT", None),
        ("PLD_MAX_SRCH", None),
        # precision landing flies its target as an auto-mode position setpoint, through the
        # trajectory generator, whose gain this is (not MPC_XY_P, the position loop's under it):
        # on SITL the vehicle flew 0.48-0.60 m/s per metre to its target (docs/delegate.md)
        ("MPC_XY_TRAJ_P", None),
    ),
    target_gain_param="MPC_XY_TRAJ_P",
    force_disarm_when_delegating=False,
    # EKF2_GPS_CTRL: 1 position, 2 height, 4 velocity, 8 dual-antenna heading.  Cleared of 1 in
    # flight, v1.17's EKF2 stops GNSS position fusion and, with external vision position fused,
    # takes that as its reference (its frame continuous: the offset it had fitted stays)
    gnss_position_param="EKF2_GPS_CTRL",
)

# MAVSDK reports ArduCopter's GUIDED as offboard, BRAKE and LOITER as OTHER.
ARDUPILOT = AutopilotProfile(
    name="ardupilot",
    truth_message="SIM_STATE",
    truth_message_id=SIM_STATE,
    parse_truth=ardupilot_truth,
    streams_hz=((SYS_STATUS, 2.0), (EXTENDED_SYS_STATE, 5.0), (HOME_POSITION, 0.5)),
    after_takeoff=frozenset({FlightMode.TAKEOFF, FlightMode.HOLD, FlightMode.OFFBOARD}),
    after_stop=frozenset({FlightMode.HOLD, FlightMode.OTHER}),
    after_land=frozenset({FlightMode.LAND, FlightMode.OTHER}),
    after_hold=frozenset({FlightMode.HOLD, FlightMode.OTHER}),
    # AC_PrecLand's companion backend takes a position only in MAV_FRAME_BODY_FRD, else angles
    target_frame=TargetFrame.BODY_FRD,
    after_precision_land=frozenset({FlightMode.LAND}),
    precision_land_params=(
        ("PLND_ENABLED", 1.0),
        ("PLND_TYPE", 1.0),  # companion computer
        ("PLND_EST_TYPE", None),
        ("PLND_STRICT", None),
        ("PLND_TIMEOUT", None),
        ("PLND_XY_DIST_MAX", None),
        ("PLND_OPTIONS", None),
    ),
)


def profile_for(autopilot_type: str) -> AutopilotProfile:
    """From MAVSDK's ``Autopilot`` enum name (``PX4``, ``ARDUPILOT``, ``UNKNOWN``): PX4 unless
    it says ArduPilot, since PX4 is what MAVSDK assumes too."""
    return ARDUPILOT if "ARDU" in autopilot_type.upper() else PX4
