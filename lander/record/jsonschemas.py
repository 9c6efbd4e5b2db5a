"""The JSON Schemas of every JSON channel: Foxglove's well-known messages as Foxglove defines them
today, and lander's own (``lander.*``), field by field with units, so Foxglove lists, plots and
filters every field.  A NaN is written as null, so every number may be null."""

from __future__ import annotations

from typing import Any

Schema = dict[str, Any]


def _num(description: str) -> Schema:
    return {"type": ["number", "null"], "description": description}


def _int(description: str) -> Schema:
    return {"type": "integer", "description": description}


def _str(description: str, enum: list[str] | None = None) -> Schema:
    out: Schema = {"type": "string", "description": description}
    if enum is not None:
        out["enum"] = enum
    return out


def _bool(description: str) -> Schema:
    return {"type": "boolean", "description": description}


def _vec(n: int, description: str) -> Schema:
    return {
        "type": "array",
        "items": {"type": ["number", "null"]},
        "minItems": n,
        "maxItems": n,
        "description": description,
    }


def _matrix(rows: int, cols: int, description: str) -> Schema:
    return {
        "type": "array",
        "items": _vec(cols, "a row"),
        "minItems": rows,
        "maxItems": rows,
        "description": description,
    }


def _obj(description: str, properties: dict[str, Schema], nullable: bool = False) -> Schema:
    return {
        "type": ["object", "null"] if nullable else "object",
        "description": description,
        "properties": properties,
        "required": list(properties),
    }


# --- Foxglove's well-known messages (https://docs.foxglove.dev/docs/sdk/schemas) ----------------

TIME = {
    "type": "object",
    "title": "time",
    "description": "wall-clock time (lander's own clock is in the messages' time_s fields)",
    "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}},
}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in ("x", "y", "z")}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in ("x", "y", "z", "w")}}
_POINT2 = {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in ("r", "g", "b", "a")}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_KEY_VALUES = {
    "type": "array",
    "items": {"type": "object", "properties": {"key": {"type": "string"}, "value": {"type": "string"}}},
}

FOXGLOVE: dict[str, Schema] = {
    "foxglove.ImageAnnotations": {
        "type": "object",
        "properties": {
            "timestamp": TIME,
            "circles": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": TIME,
                        "position": _POINT2,
                        "diameter": {"type": "number"},
                        "thickness": {"type": "number"},
                        "fill_color": _COLOR,
                        "outline_color": _COLOR,
                        "metadata": _KEY_VALUES,
                    },
                },
            },
            "points": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": TIME,
                        "type": {
                            "type": "integer",
                            "description": "0 unknown, 1 points, 2 line loop, 3 line strip, 4 line list",
                        },
                        "points": {"type": "array", "items": _POINT2},
                        "outline_color": _COLOR,
                        "outline_colors": {"type": "array", "items": _COLOR},
                        "fill_color": _COLOR,
                        "thickness": {"type": "number"},
                        "metadata": _KEY_VALUES,
                    },
                },
            },
            "texts": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": TIME,
                        "position": _POINT2,
                        "text": {"type": "string"},
                        "font_size": {"type": "number"},
                        "text_color": _COLOR,
                        "background_color": _COLOR,
                        "metadata": _KEY_VALUES,
                    },
                },
            },
            "metadata": _KEY_VALUES,
        },
    },
    "foxglove.FrameTransforms": {
        "type": "object",
        "properties": {
            "transforms": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": TIME,
                        "parent_frame_id": {"type": "string"},
                        "child_frame_id": {"type": "string"},
                        "translation": _VEC3,
                        "rotation": _QUAT,
                    },
                },
            }
        },
    },
    "foxglove.PoseInFrame": {
        "type": "object",
        "properties": {"timestamp": TIME, "frame_id": {"type": "string"}, "pose": _POSE},
    },
    "foxglove.CameraCalibration": {
        "type": "object",
        "properties": {
            "timestamp": TIME,
            "frame_id": {"type": "string"},
            "width": {"type": "integer", "minimum": 0},
            "height": {"type": "integer", "minimum": 0},
            "distortion_model": {"type": "string"},
            "D": {"type": "array", "items": {"type": "number"}},
            "K": {"type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9},
            "R": {"type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9},
            "P": {"type": "array", "items": {"type": "number"}, "minItems": 12, "maxItems": 12},
        },
    },
    "foxglove.Log": {
        "type": "object",
        "properties": {
            "timestamp": TIME,
            "level": {"type": "integer", "description": "1 debug, 2 info, 3 warning, 4 error, 5 fatal"},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer", "minimum": 0},
        },
    },
}

# --- lander's own channels -------------------------------------------------------------------

_T = "lander's clock, s (monotonic in flight, simulated time in the lockstep simulator)"
_MARKER = _obj(
    "one detected marker",
    {
        "id": _int("marker id in the pad's dictionary"),
        "corners_px": _matrix(4, 2, "corners, image pixels, OpenCV order"),
    },
)
_FIX = _obj(
    "the pad's pose from this frame",
    {
        "capture_time_s": _num(_T),
        "markers": {"type": "array", "items": _MARKER, "description": "markers the pose used"},
        "position_cam_m": _vec(3, "pad centre in the camera's optical frame (x right, y down, z forward), m"),
        "rot_cam_pad": _matrix(3, 3, "pad axes in the camera frame"),
        "covariance_cam_m2": _matrix(3, 3, "position covariance in the camera frame, m²"),
        "yaw_cam_deg": _num("pad yaw in the image, degrees"),
        "position_frd_m": _vec(3, "pad centre in body FRD, m"),
        "yaw_frd_deg": _num("pad yaw in body FRD, degrees"),
        "offset_ned_m": _vec(3, "pad centre minus vehicle, NED, m (tilt compensated)"),
        "covariance_ned_m2": _matrix(3, 3, "offset covariance in NED, m²"),
        "yaw_ned_deg": _num("pad heading in NED, degrees"),
        "reprojection_error_px": _num("RMS reprojection error of the pose, px"),
        "markers_used": _int("markers in the pose"),
        "largest_marker_px": _num("side of the largest marker seen, px"),
    },
    nullable=True,
)
_FRAME_RESULT = _obj(
    "perception's result for one frame",
    {
        "capture_time_s": _num(_T),
        "markers": {"type": "array", "items": _MARKER, "description": "every pad marker detected"},
        "fix": _FIX,
        "rejection": _obj(
            "why no pose was accepted",
            {"reason": _str("the reason"), "reprojection_error_px": _num("its reprojection error, px")},
            nullable=True,
        ),
    },
)
_TELEMETRY_PROPS = {
    "time_s": _num(_T),
    "position_ned_m": _vec(3, "the autopilot's position, NED from home, m"),
    "velocity_ned_mps": _vec(3, "the autopilot's velocity, NED, m/s"),
    "attitude_rpy_rad": _vec(3, "roll, pitch, yaw, rad"),
    "armed": _bool("armed"),
    "landed_state": _str("the autopilot's landed state"),
    "flight_mode": _str("the autopilot's flight mode"),
    "battery_fraction": _num("battery remaining, 0-1"),
    "gnss_velocity_ne_mps": {
        **_vec(2, "the GNSS receiver's own velocity, north and east, m/s"),
        "type": ["array", "null"],
    },
    "gnss_time_s": _num("when the receiver's latest velocity arrived, s"),
}
_SETPOINT = _obj(
    "a velocity setpoint",
    {"velocity_ned_mps": _vec(3, "velocity, NED, m/s"), "yaw_deg": _num("heading, degrees from north")},
    nullable=True,
)
_LANDING_TARGET = _obj(
    "delegate mode: the LANDING_TARGET sent this tick, every form of it (frame: the one on the wire; "
    "null: the autopilot's own)",
    {
        "time_s": _num(_T),
        "position_ned_m": _vec(3, "the pad in the autopilot's local NED frame, m"),
        "offset_frd_m": _vec(3, "pad minus vehicle, body forward-right-down, m"),
        "angle_x_rad": _num("off the optical axis to the right, rad"),
        "angle_y_rad": _num("off the optical axis towards the tail, rad"),
        "distance_m": _num("to the pad, m"),
        "size_rad": _num("the pad's angular size, rad"),
        "frame": {"type": ["string", "null"], "description": "local_ned, body_frd, angles, or null"},
        "velocity_aid": _obj(
            "the ODOMETRY sent beside it: the vehicle's velocity over the standing pad, seen by the "
            "camera (controller.delegate.velocity_aid)",
            {
                "time_s": _num(_T),
                "velocity_frd_mps": _vec(3, "velocity, body forward-right-down, m/s"),
                "sd_mps": _num("horizontal standard deviation sent, m/s"),
            },
            nullable=True,
        ),
        "position_aid": _obj(
            "and in the same ODOMETRY: the vehicle's position over the standing pad from the fix, in "
            "the frame pinned at the first aid (controller.delegate.position_aid)",
            {
                "time_s": _num("the fix's capture, s"),
                "position_ned_m": _vec(3, "position, NED, m"),
                "sd_m": _num("horizontal standard deviation sent, m"),
            },
            nullable=True,
        ),
    },
    nullable=True,
)
_TRANSITION_PROPS = {
    "time_s": _num(_T),
    "from": _str("phase left"),
    "to": _str("phase entered"),
    "event": _str("the event that fired"),
    "reason": _str("why, in words"),
}

LANDER: dict[str, Schema] = {
    "lander.Frame": _obj(
        "a camera frame's bookkeeping (what replay needs to re-run perception)",
        {
            "sequence": _int("the frame's sequence number (the image message carries it too)"),
            "capture_time_s": _num("exposure time, " + _T),
            "received_s": _num("time lander received it, " + _T),
            "attitude_rpy_rad": {
                **_vec(3, "attitude at capture that perception used, rad"),
                "type": ["array", "null"],
            },
        },
    ),
    "lander.Detection": {
        **_FRAME_RESULT,
        "properties": {**_FRAME_RESULT["properties"], "sequence": _int("the frame's sequence number")},
        "required": [*_FRAME_RESULT["required"], "sequence"],
    },
    "lander.TargetEstimate": _obj(
        "the pad's estimate (in the dead-reckoned NED frame, see /control/internals)",
        {
            "time_s": _num(_T),
            "position_ned_m": _vec(3, "pad centre, NED, m"),
            "velocity_ned_mps": _vec(3, "pad velocity, NED, m/s"),
            "position_std_m": _num("horizontal position uncertainty, one standard deviation, m"),
            "velocity_std_mps": _num("horizontal velocity uncertainty, one standard deviation, m/s"),
            "age_s": _num("time since the last accepted detection, s"),
            "yaw_ned_deg": _num("pad heading, degrees"),
            "model_probabilities": {
                "type": ["object", "null"],
                "description": "probability of each motion model of the filter bank",
                "additionalProperties": {"type": "number"},
            },
            "covariance": {"type": ["array", "null"], "description": "the filter's state covariance"},
            "update": _obj(
                "this tick's measurement update",
                {
                    "accepted": _bool("the detection passed the innovation gate"),
                    "reset": _bool("the filter re-initialised on it"),
                    "mahalanobis2": _num("squared Mahalanobis distance of the innovation"),
                },
                nullable=True,
            ),
        },
    ),
    "lander.Telemetry": _obj("one telemetry sample from the autopilot", _TELEMETRY_PROPS),
    "lander.ControlInternals": {
        "type": "object",
        "description": "what the pipeline measured and the controller reported this tick",
        "properties": {
            "time_s": _num(_T),
            "height_over_pad_m": _num("height of the vehicle over the pad, m"),
            "horizontal_error_m": _num("horizontal error to the aim point, lead included, m"),
            "predicted_miss_m": _num("horizontal miss at touchdown on the final descent's profile, m"),
            "search_target_ne_m": {
                **_vec(2, "the search pattern's current point, north and east, m"),
                "type": ["array", "null"],
            },
            "dead_reckoned_ned_m": {
                **_vec(3, "the vehicle position the pad is placed from, NED, m"),
                "type": ["array", "null"],
            },
            "velocity_error_ne_mps": {
                **_vec(
                    2, "the autopilot's observed velocity error, north and east, m/s (added to the setpoint)"
                ),
                "type": ["array", "null"],
            },
            "delegate_trim_ne_m": {
                **_vec(2, "delegate mode: the offset trim added to the target, north and east, m"),
                "type": ["array", "null"],
            },
            "velocity_ned_mps": _vec(3, "the controller's velocity output, NED, m/s"),
            "controller": {
                "type": "object",
                "description": "the controller's own diagnostics, as it reports them (control/base.py)",
                "properties": {"type": _str("controller type")},
                "additionalProperties": True,
            },
            "descent_gate": _obj(
                "why the descent law chose its vertical speed",
                {
                    "height_m": _num("height over the pad, m"),
                    "horizontal_error_m": _num("horizontal error, m"),
                    "cone_radius_m": _num("descent cone radius at this height, m"),
                    "fresh_fix": _bool("a detection fresh enough to descend on"),
                    "aligned": _bool("inside the cone"),
                    "descend_speed_mps": _num("down speed chosen, m/s"),
                    "pad_standing": _bool("the estimator's stationary model says the pad stands"),
                },
                nullable=True,
            ),
        },
        "required": ["time_s", "height_over_pad_m", "horizontal_error_m", "predicted_miss_m"],
    },
    "lander.Setpoint": _obj(
        "a setpoint sent to the autopilot",
        {
            "time_s": _num(_T),
            "velocity_ned_mps": _vec(3, "velocity, NED, m/s"),
            "yaw_deg": _num("heading, degrees"),
        },
    ),
    "lander.FsmState": _obj(
        "the state machine's phase and command this tick",
        {"time_s": _num(_T), "phase": _str("phase"), "command": _str("command to the vehicle this tick")},
    ),
    "lander.Transition": _obj("a state machine transition", _TRANSITION_PROPS),
    "lander.TickTiming": _obj(
        "when each step of this tick happened, " + _T,
        {
            k: _num(d + ", " + _T)
            for k, d in (
                ("capture_s", "frame exposure"),
                ("received_s", "frame received"),
                ("detect_start_s", "perception started"),
                ("detect_end_s", "perception done"),
                ("tick_start_s", "tick started"),
                ("tick_end_s", "tick done"),
                ("sent_s", "setpoint sent"),
            )
        },
    ),
    "lander.Tick": _obj(
        "the pipeline's whole input and output this tick: what replay reads",
        {
            "seq": _int("tick number"),
            "time_s": _num(_T),
            "telemetry": _obj("the telemetry the tick used", _TELEMETRY_PROPS),
            "frame_sequence": {"type": ["integer", "null"], "description": "the frame delivered this tick"},
            "frame": {**_FRAME_RESULT, "type": ["object", "null"]},
            "setpoint": _SETPOINT,
            "command": _str("command to the vehicle"),
            "phase": _str("phase after the tick"),
            "transition": {**_obj("the transition this tick", _TRANSITION_PROPS), "type": ["object", "null"]},
            "sent": _SETPOINT,
            "landing_target": _LANDING_TARGET,
            "pad_reference": {
                "type": "boolean",
                "description": "delegate mode: the autopilot navigates on the pad, its GNSS position "
                "off (absent from older logs: false)",
            },
        },
    ),
}
