"""Channel topics and their schemas.

Foxglove reads all of them without plugins: its well-known schemas (``foxglove.*``) where one fits
— images, marker annotations, transforms, poses, logs — and our own ``lander.*`` schemas for the
rest.  Images are protobuf (:mod:`lander.record.protobuf`: bytes need no base64 there); every other
channel is JSON (encoding ``json``, schema encoding ``jsonschema``), where NaN is written as null.
"""

from __future__ import annotations

import json

from lander.record.jsonschemas import FOXGLOVE, LANDER
from lander.record.protobuf import COMPRESSED_IMAGE, RAW_IMAGE

FORMAT_VERSION = "3"  # bump when a replay-critical record changes shape

IMAGE_TOPIC = "/camera/image"


def image_schema(raw_frames: bool) -> str:
    """A JPEG ``foxglove.CompressedImage``, or the camera's own pixels as ``foxglove.RawImage``."""
    return RAW_IMAGE if raw_frames else COMPRESSED_IMAGE


# JSON topic -> schema name (the image topic's schema depends on the recording config)
TOPICS: dict[str, str] = {
    "/camera/markers": "foxglove.ImageAnnotations",
    "/camera/calibration": "foxglove.CameraCalibration",  # so Foxglove projects the image into 3D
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
    body = dict(FOXGLOVE.get(name) or LANDER[name])
    body["title"] = name
    return json.dumps(body).encode()
