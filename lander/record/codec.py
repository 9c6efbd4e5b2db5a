"""Exact JSON forms of what crosses the pipeline: telemetry, perception results, setpoints.

Written by orjson, whose floats are the shortest text that reads back to the same double (as
Python's ``repr``), so a value read back is bit-for-bit the value written: replay from detections
can then diverge by exactly zero.  JSON has no NaN: it is written as null and read back as NaN.
Arrays stay numpy arrays until :func:`encode_json`, which writes them without a Python list.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import orjson

from lander.frames import Attitude
from lander.fsm import Transition
from lander.perception.detector import MarkerDetection
from lander.perception.frame import FrameResult
from lander.perception.pose import PadFix, Rejection
from lander.telemetry import (
    Command,
    FlightMode,
    LandedState,
    LandingTarget,
    PositionAid,
    Setpoint,
    TargetFrame,
    Telemetry,
    VelocityAid,
)

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY


def encode_json(body: dict[str, Any]) -> bytes:
    return orjson.dumps(body, option=_OPTIONS)


def decode_json(data: bytes) -> Any:
    return orjson.loads(data)


def _arr(a: Any) -> Any:
    return np.ascontiguousarray(a, np.float64)


def _num(x: Any) -> float:
    """A recorded number; null is how a NaN was written."""
    return math.nan if x is None else float(x)


def telemetry_to_json(t: Telemetry) -> dict[str, Any]:
    a = t.attitude
    return {
        "time_s": t.time_s,
        "position_ned_m": list(t.position_ned_m),
        "velocity_ned_mps": list(t.velocity_ned_mps),
        "attitude_rpy_rad": [a.roll_rad, a.pitch_rad, a.yaw_rad],
        "armed": t.armed,
        "landed_state": t.landed_state.value,
        "flight_mode": t.flight_mode.value,
        "battery_fraction": t.battery_fraction,
        "gnss_velocity_ne_mps": None if t.gnss_velocity_ne_mps is None else list(t.gnss_velocity_ne_mps),
        "gnss_time_s": t.gnss_time_s,
    }


def telemetry_from_json(d: dict[str, Any]) -> Telemetry:
    p, v, a = d["position_ned_m"], d["velocity_ned_mps"], d["attitude_rpy_rad"]
    g = d.get("gnss_velocity_ne_mps")
    return Telemetry(
        time_s=_num(d["time_s"]),
        position_ned_m=(_num(p[0]), _num(p[1]), _num(p[2])),
        velocity_ned_mps=(_num(v[0]), _num(v[1]), _num(v[2])),
        attitude=Attitude(_num(a[0]), _num(a[1]), _num(a[2])),
        armed=bool(d["armed"]),
        landed_state=LandedState(d["landed_state"]),
        flight_mode=FlightMode(d["flight_mode"]),
        battery_fraction=_num(d["battery_fraction"]),
        # absent from logs written before GNSS velocity was recorded
        gnss_velocity_ne_mps=None if g is None else (_num(g[0]), _num(g[1])),
        gnss_time_s=None if d.get("gnss_time_s") is None else _num(d["gnss_time_s"]),
    )


def _marker_to_json(m: MarkerDetection) -> dict[str, Any]:
    return {"id": m.id, "corners_px": _arr(m.corners_px)}


def _marker_from_json(d: dict[str, Any]) -> MarkerDetection:
    return MarkerDetection(int(d["id"]), np.asarray(d["corners_px"], np.float64))


def frame_result_to_json(r: FrameResult) -> dict[str, Any]:
    fix = None
    if r.fix is not None:
        f = r.fix
        fix = {
            "capture_time_s": f.capture_time_s,
            "markers": [_marker_to_json(m) for m in f.markers],
            "position_cam_m": _arr(f.position_cam_m),
            "rot_cam_pad": _arr(f.rot_cam_pad),
            "covariance_cam_m2": _arr(f.covariance_cam_m2),
            "yaw_cam_deg": f.yaw_cam_deg,
            "position_frd_m": _arr(f.position_frd_m),
            "yaw_frd_deg": f.yaw_frd_deg,
            "offset_ned_m": _arr(f.offset_ned_m),
            "covariance_ned_m2": _arr(f.covariance_ned_m2),
            "yaw_ned_deg": f.yaw_ned_deg,
            "reprojection_error_px": f.reprojection_error_px,
            "markers_used": f.markers_used,
            "largest_marker_px": f.largest_marker_px,
        }
    rejection = None
    if r.rejection is not None:
        rejection = {"reason": r.rejection.reason, "reprojection_error_px": r.rejection.reprojection_error_px}
    return {
        "capture_time_s": r.capture_time_s,
        "markers": [_marker_to_json(m) for m in r.markers],
        "fix": fix,
        "rejection": rejection,
    }


def frame_result_from_json(d: dict[str, Any]) -> FrameResult:
    fix = None
    f = d.get("fix")
    if f is not None:
        fix = PadFix(
            capture_time_s=_num(f["capture_time_s"]),
            markers=tuple(_marker_from_json(m) for m in f["markers"]),
            position_cam_m=np.asarray(f["position_cam_m"], np.float64),
            rot_cam_pad=np.asarray(f["rot_cam_pad"], np.float64),
            covariance_cam_m2=np.asarray(f["covariance_cam_m2"], np.float64),
            yaw_cam_deg=_num(f["yaw_cam_deg"]),
            position_frd_m=np.asarray(f["position_frd_m"], np.float64),
            yaw_frd_deg=_num(f["yaw_frd_deg"]),
            offset_ned_m=np.asarray(f["offset_ned_m"], np.float64),
            covariance_ned_m2=np.asarray(f["covariance_ned_m2"], np.float64),
            yaw_ned_deg=_num(f["yaw_ned_deg"]),
            reprojection_error_px=_num(f["reprojection_error_px"]),
            markers_used=int(f["markers_used"]),
            largest_marker_px=_num(f["largest_marker_px"]),
        )
    rej = d.get("rejection")
    rejection = None if rej is None else Rejection(str(rej["reason"]), rej["reprojection_error_px"])
    return FrameResult(
        capture_time_s=_num(d["capture_time_s"]),
        markers=tuple(_marker_from_json(m) for m in d["markers"]),
        fix=fix,
        rejection=rejection,
    )


def setpoint_to_json(s: Setpoint | None) -> dict[str, Any] | None:
    if s is None:
        return None
    return {"velocity_ned_mps": list(s.velocity_ned_mps), "yaw_deg": s.yaw_deg}


def setpoint_from_json(d: dict[str, Any] | None) -> Setpoint | None:
    if d is None:
        return None
    v = d["velocity_ned_mps"]
    return Setpoint((_num(v[0]), _num(v[1]), _num(v[2])), _num(d["yaw_deg"]))


def landing_target_to_json(t: LandingTarget | None) -> dict[str, Any] | None:
    if t is None:
        return None
    return {
        "time_s": t.time_s,
        "position_ned_m": list(t.position_ned_m),
        "offset_frd_m": list(t.offset_frd_m),
        "angle_x_rad": t.angle_x_rad,
        "angle_y_rad": t.angle_y_rad,
        "distance_m": t.distance_m,
        "size_rad": t.size_rad,
        "frame": None if t.frame is None else t.frame.value,
        "velocity_aid": None
        if t.velocity_aid is None
        else {
            "time_s": t.velocity_aid.time_s,
            "velocity_frd_mps": list(t.velocity_aid.velocity_frd_mps),
            "sd_mps": t.velocity_aid.sd_mps,
        },
        "position_aid": None
        if t.position_aid is None
        else {
            "time_s": t.position_aid.time_s,
            "position_ned_m": list(t.position_aid.position_ned_m),
            "sd_m": t.position_aid.sd_m,
        },
    }


def landing_target_from_json(d: dict[str, Any] | None) -> LandingTarget | None:
    if d is None:
        return None
    p, o = d["position_ned_m"], d["offset_frd_m"]
    a = d.get("velocity_aid")  # logs before it have none
    aid = None
    if a is not None:
        v = a["velocity_frd_mps"]
        aid = VelocityAid(_num(a["time_s"]), (_num(v[0]), _num(v[1]), _num(v[2])), _num(a["sd_mps"]))
    pa = d.get("position_aid")  # nor this
    position = None
    if pa is not None:
        x = pa["position_ned_m"]
        position = PositionAid(_num(pa["time_s"]), (_num(x[0]), _num(x[1]), _num(x[2])), _num(pa["sd_m"]))
    return LandingTarget(
        _num(d["time_s"]),
        (_num(p[0]), _num(p[1]), _num(p[2])),
        (_num(o[0]), _num(o[1]), _num(o[2])),
        _num(d["angle_x_rad"]),
        _num(d["angle_y_rad"]),
        _num(d["distance_m"]),
        _num(d["size_rad"]),
        None if d.get("frame") is None else TargetFrame(d["frame"]),
        aid,
        position,
    )


def transition_to_json(t: Transition | None) -> dict[str, Any] | None:
    if t is None:
        return None
    return {
        "time_s": t.time_s,
        "from": t.source.value,
        "to": t.target.value,
        "event": t.event.value,
        "reason": t.reason,
    }


def command_from_json(value: str) -> Command:
    return Command(value)
