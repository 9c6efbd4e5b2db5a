"""Replay a flight log through the same pipeline code and say where it diverges from the record.

From detections (default): the recorded perception results, telemetry and tick times go through
the estimator, controller and state machine again.  From frames: the recorded images go through
perception too, in their recorded order with the attitude perception was given then.  With the
code and config that made the log, both give zero divergence (frames: on a lossless log, or on
one whose JPEGs are an MJPEG camera's own, which perception's images were decoded from).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from lander.camera.base import decode_jpeg_grey
from lander.config import MissionConfig
from lander.frames import Attitude
from lander.perception.frame import FrameResult, Perception, TrackingPerception
from lander.pipeline import LandingPipeline, TickInputs
from lander.record.codec import (
    frame_result_from_json,
    landing_target_from_json,
    setpoint_from_json,
    telemetry_from_json,
)
from lander.record.protobuf import DecodedImage
from lander.record.reader import FlightLog, LogError


@dataclass
class ReplayReport:
    ticks: int
    diverged_ticks: int
    max_setpoint_diff_mps: float
    first_divergence_s: float | None
    replay_speed_x: float
    source: str
    frames_reprocessed: int = 0
    frames_missing: int = 0
    truncated: str | None = None
    first_divergence: str | None = None
    decision_ticks: int = 0  # ticks whose phase, command or transition differ

    def verdict(self, tolerance_mps: float = 1e-3) -> str:
        """exact; within tolerance (the same decisions, setpoints within ``tolerance_mps``: what
        re-decoding JPEG frames leaves); or diverged."""
        if self.diverged_ticks == 0:
            return "exact"
        if self.decision_ticks == 0 and self.max_setpoint_diff_mps <= tolerance_mps:
            return "within tolerance"
        return "diverged"

    def as_json(self) -> dict[str, Any]:
        return {
            "verdict": self.verdict(),
            "ticks": self.ticks,
            "diverged_ticks": self.diverged_ticks,
            "decision_ticks": self.decision_ticks,
            "max_setpoint_diff_mps": self.max_setpoint_diff_mps,
            "first_divergence_s": self.first_divergence_s,
            "replay_speed_x": self.replay_speed_x,
        }


def mission_of(log: FlightLog) -> MissionConfig:
    raw = log.metadata.get("mission", {}).get("json")
    if raw is None:
        raise LogError(f"{log.path}: the log holds no mission config; pass --config")
    return MissionConfig.model_validate_json(raw)


def _decode(image: DecodedImage) -> np.ndarray[Any, np.dtype[np.uint8]] | None:
    if image.image_format == "raw":
        if image.encoding != "mono8" or image.step * image.height != len(image.data):
            return None  # perception reads grey frames; a colour log would be a different camera
        pixels = np.frombuffer(image.data, np.uint8).reshape(image.height, image.step)
        return np.ascontiguousarray(pixels[:, : image.width])
    return decode_jpeg_grey(image.data)  # as the camera source decoded an MJPEG camera's frames


def _reperceive(log: FlightLog, mission: MissionConfig) -> tuple[dict[int, FrameResult], int, int]:
    images = {int(b["sequence"]): b for b in log.topic("/camera/image")}
    frames = sorted(log.topic("/camera/frame"), key=lambda b: int(b["sequence"]))
    tracker = TrackingPerception(Perception(mission))
    out: dict[int, FrameResult] = {}
    missing = 0
    for f in frames:
        seq = int(f["sequence"])
        body = images.get(seq)
        img = _decode(body["image"]) if body is not None else None
        if img is None:
            missing += 1
            continue
        att = f["attitude_rpy_rad"]
        attitude = None if att is None else Attitude(float(att[0]), float(att[1]), float(att[2]))
        out[seq] = tracker.process(img, float(f["capture_time_s"]), attitude)
    return out, len(out), missing


def _setpoint_diff(a: Any, b: Any) -> float:
    if a is None and b is None:
        return 0.0
    if a is None or b is None:
        v = (a or b).velocity_ned_mps
        return float(math.sqrt(sum(x * x for x in v))) or math.inf
    return float(max(abs(x - y) for x, y in zip(a.velocity_ned_mps, b.velocity_ned_mps, strict=True)))


def _target_diff(a: Any, b: Any) -> float:
    """Delegate mode's decision is the message sent: how far two landing targets differ, m (a
    message sent on one side only is a divergence of any size)."""
    if a is None and b is None:
        return 0.0
    if a is None or b is None:
        return math.inf
    pairs = zip((*a.position_ned_m, *a.offset_frd_m), (*b.position_ned_m, *b.offset_frd_m), strict=True)
    diff = float(max(abs(x - y) for x, y in pairs))
    aid_a, aid_b = a.velocity_aid, b.velocity_aid
    if (aid_a is None) != (aid_b is None):
        return math.inf
    if aid_a is not None and aid_b is not None:  # m/s, on the same footing: a divergence is any
        speeds = zip(aid_a.velocity_frd_mps, aid_b.velocity_frd_mps, strict=True)
        diff = max(diff, *(abs(x - y) for x, y in speeds))
    pos_a, pos_b = a.position_aid, b.position_aid
    if (pos_a is None) != (pos_b is None):
        return math.inf
    if pos_a is not None and pos_b is not None:
        places = zip(pos_a.position_ned_m, pos_b.position_ned_m, strict=True)
        diff = max(diff, *(abs(x - y) for x, y in places))
    return diff


def replay(log: FlightLog, mission: MissionConfig | None = None, source: str = "detections") -> ReplayReport:
    if source not in ("detections", "frames"):
        raise ValueError(f"unknown replay source {source!r}")
    mission = mission or mission_of(log)
    ticks = log.ticks
    started = time.perf_counter()
    reprocessed = missing = 0
    perceived: dict[int, FrameResult] = {}
    if source == "frames":
        perceived, reprocessed, missing = _reperceive(log, mission)
    recorded = {int(d["sequence"]): d for d in log.topic("/perception/detection")}
    pipeline = LandingPipeline(mission, start_time_s=log.start_time_s)
    diverged = decisions = 0
    max_diff = 0.0
    first_s: float | None = None
    first_what: str | None = None
    for tick in ticks:
        frame = None
        seq = tick.get("frame_sequence")
        if source == "frames" and seq is not None and int(seq) in perceived:
            frame = perceived[int(seq)]
        elif tick.get("frame") is not None:
            frame = frame_result_from_json(tick["frame"])
        elif seq is not None:
            if int(seq) not in recorded:
                raise LogError(f"{log.path}: tick {tick['seq']} used frame {seq}, which is not in the log")
            frame = frame_result_from_json(recorded[int(seq)])
        out = pipeline.step(TickInputs(float(tick["time_s"]), telemetry_from_json(tick["telemetry"]), frame))
        recorded_sp = setpoint_from_json(tick["setpoint"])
        diff = _setpoint_diff(out.setpoint, recorded_sp)
        recorded_target = landing_target_from_json(tick.get("landing_target"))
        diff = max(diff, _target_diff(out.landing_target, recorded_target))
        recorded_tr = tick.get("transition")
        tr = out.transition
        transition_differs = (tr is None) != (recorded_tr is None) or (
            tr is not None
            and recorded_tr is not None
            and (tr.target.value != recorded_tr["to"] or tr.event.value != recorded_tr["event"])
        )
        phase_differs = (
            out.phase.value != tick["phase"]
            or out.command.value != tick["command"]
            or out.pad_reference != bool(tick.get("pad_reference", False))
        )
        decisions += transition_differs or phase_differs
        if diff > 0.0 or transition_differs or phase_differs:
            diverged += 1
            if first_s is None:
                first_s = float(tick["time_s"]) - log.start_time_s
                first_what = (
                    f"phase {out.phase.value} vs recorded {tick['phase']}"
                    if phase_differs
                    else "transition differs"
                    if transition_differs
                    else f"setpoint differs by {diff:.3g} m/s"
                )
        max_diff = max(max_diff, diff) if math.isfinite(diff) else math.inf
    wall = time.perf_counter() - started
    span = (float(ticks[-1]["time_s"]) - float(ticks[0]["time_s"])) if len(ticks) > 1 else 0.0
    return ReplayReport(
        ticks=len(ticks),
        diverged_ticks=diverged,
        max_setpoint_diff_mps=max_diff,
        first_divergence_s=first_s,
        replay_speed_x=span / wall if wall > 0 else math.inf,
        source=source,
        frames_reprocessed=reprocessed,
        frames_missing=missing,
        truncated=log.truncated,
        first_divergence=first_what,
        decision_ticks=decisions,
    )
