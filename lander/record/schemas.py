"""Channel topics and their schemas.

Foxglove reads all of them without plugins: its well-known schemas (``foxglove.*``) where one fits
— images, marker annotations, transforms, poses, logs — and our own ``lander.*`` schemas for the
rest.  Images are protobuf (:mod:`lander.record.protobuf`: bytes need no base64 there); every other
channel is JSON (encoding ``json``, schema encoding ``jsonschema``), where NaN is written as null.
"""

from __future__ import annotations

import json
from typing import Any

from lander.record.protobuf import COMPRESSED_IMAGE, RAW_IMAGE

FORMAT_VERSION = "3"  # bump when a replay-critical record changes shape

IMAGE_TOPIC = "/camera/image"


def image_schema(raw_frames: bool) -> str:
    """A JPEG ``foxglove.CompressedImage``, or the camera's own pixels as ``foxglove.RawImage``."""
    return RAW_IMAGE if raw_frames else COMPRESSED_IMAGE


_TIME: dict[str, Any] = {
    "type": "object",
    "title": "time",
    "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}},
}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in ("x", "y", "z")}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in ("x", "y", "z", "w")}}
_POINT2 = {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in ("r", "g", "b", "a")}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_ANY_OBJECT: dict[str, Any] = {"type": "object"}

FOXGLOVE: dict[str, dict[str, Any]] = {
    "foxglove.ImageAnnotations": {
        "type": "object",
        "properties": {
            "circles": {"type": "array", "items": _ANY_OBJECT},
            "points": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": _TIME,
                        "type": {"type": "integer"},
                        "points": {"type": "array", "items": _POINT2},
                        "outline_color": _COLOR,
                        "outline_colors": {"type": "array", "items": _COLOR},
                        "fill_color": _COLOR,
                        "thickness": {"type": "number"},
                    },
                },
            },
            "texts": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": _TIME,
                        "position": _POINT2,
                        "text": {"type": "string"},
                        "font_size": {"type": "number"},
                        "text_color": _COLOR,
                        "background_color": _COLOR,
                    },
                },
            },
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
                        "timestamp": _TIME,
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
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE},
    },
    "foxglove.Log": {
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "level": {"type": "integer"},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer"},
        },
    },
}

# JSON topic -> schema name (the image topic's schema depends on the recording config)
TOPICS: dict[str, str] = {
    "/camera/markers": "foxglove.ImageAnnotations",
    "/camera/frame": "lander.Frame",  # capture stamps and the attitude perception used: for replay
    "/perception/detection": "lander.Detection",
    "/pad/pose": "foxglove.PoseInFrame",
    "/estimator/state": "lander.TargetEstimate",
    "/telemetry": "lander.Telemetry",
    "/control/internals": "lander.ControlInternals",
    "/control/setpoint": "lander.Setpoint",
    "/fsm/state": "lander.FsmState",
    "/fsm/transition": "lander.Transition",
    "/timing": "lander.TickTiming",
    "/tick": "lander.Tick",  # the pipeline's whole input and output: what replay reads
    "/tf": "foxglove.FrameTransforms",
    "/truth/uav": "foxglove.PoseInFrame",
    "/truth/ugv": "foxglove.PoseInFrame",
    "/log": "foxglove.Log",
}


def schema_bytes(name: str) -> bytes:
    if name in FOXGLOVE:
        body = dict(FOXGLOVE[name])
    else:
        body = {"type": "object", "description": f"{name}: see docs/recording.md"}
    body["title"] = name
    return json.dumps(body).encode()
