"""The MCAP flight recorder: every tick, frame and transition, written by a thread behind queues.

Live, the flight only ever appends to two deques (never waits on disk, never wakes a thread: the
writer drains them on its own timer, which costs far less CPU than a notified queue's wake-up per
record).  Ticks and small records are unbounded, frames bounded: if the disk cannot keep up,
frames are dropped (counted, logged), never ticks.  In the lockstep simulator there is no real
time to keep, so the caller writes each record itself, in line (``drop_frames=False``): nothing is
dropped, and no second thread competes with the simulation for the cores.  Chunks are closed at
least once a second, so a SIGKILL loses at most the last second; ``close()`` finishes the file
with its summary.  A failing disk stops the recording, not the flight.
"""

from __future__ import annotations

import collections
import contextlib
import io
import json
import math
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import structlog
from mcap.writer import CompressionType, Writer

from lander import __version__
from lander.camera.base import Frame
from lander.config import MissionConfig
from lander.frames import ROT_ENU_NED, Attitude, quaternion_from_rot, quaternion_from_rpy
from lander.perception.frame import FrameResult
from lander.pipeline import TickInputs, TickOutput
from lander.record import protobuf
from lander.record.base import TickTimings
from lander.record.codec import (
    encode_json,
    frame_result_to_json,
    landing_target_to_json,
    setpoint_to_json,
    telemetry_to_json,
    transition_to_json,
)
from lander.record.live import LiveServer
from lander.record.schemas import FORMAT_VERSION, IMAGE_TOPIC, TOPICS, image_schema, schema_bytes
from lander.sim.camera import CameraView
from lander.telemetry import Setpoint, Telemetry

log = structlog.get_logger("lander.record")

_FLUSH_EVERY_S = 0.5  # a SIGKILL loses at most this much (plus one write)
_FRAME_QUEUE = 64
# The writer's own timer: records wait at most this long in memory.  Each wake-up has a fixed cost
# (caches gone cold, the GIL handed over): live, at 20 ms they were a third of the writer's CPU.
_DRAIN_EVERY_S = 0.25
# Serving Foxglove live, a tick's messages go out as they come: a quarter second's batch at once
# woke the SDK's sender threads and the viewer together, and on two cores that burst doubled the
# frame-to-setpoint latency's p95 (make bench: 2.09x at 0.25 s, 0.91x at 1/30 s).
_LIVE_DRAIN_EVERY_S = 1.0 / 30.0
_LOG_LEVELS = {"debug": 1, "info": 2, "warning": 3, "error": 4}


class RecorderError(Exception):
    pass


def git_revision() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=2.0,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def _ns(t_s: float) -> int:
    return max(0, int(round(t_s * 1e9)))


def _stamp_of_ns(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _quat_of(rot: Any) -> dict[str, float]:
    w, x, y, z = quaternion_from_rot(rot)
    return {"x": x, "y": y, "z": z, "w": w}


# Foxglove's 3D view is z-up: a root frame `map` (ENU) holds the NED `world` frame, so a view
# fixed to `map` shows the drone above the ground.
_MAP_TO_WORLD = _quat_of(ROT_ENU_NED)


def _quat(yaw_rad: float, roll_rad: float = 0.0, pitch_rad: float = 0.0) -> dict[str, float]:
    w, x, y, z = quaternion_from_rpy(roll_rad, pitch_rad, yaw_rad)
    return {"x": x, "y": y, "z": z, "w": w}


def _vec(v: Any) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


class McapRecorder:
    """:class:`lander.record.base.Recorder` writing one MCAP file."""

    def __init__(
        self, path: Path, writer: Writer, stream: Any, mission: MissionConfig, drop_frames: bool = True
    ) -> None:
        self.path = path
        self._writer = writer
        self._stream = stream
        self._mission = mission
        self._channels: dict[str, int] = {}
        self._records: collections.deque[tuple[Any, ...]] = collections.deque()
        self._frames: collections.deque[tuple[Any, ...]] = collections.deque()
        self._closing = threading.Event()
        self._thread: threading.Thread | None = None
        self._failed: str | None = None
        self._closed = False
        self.frames_dropped = 0
        self.messages = 0
        self.ticks_written = 0
        self.frames_written = 0
        self.writer_cpu_s = 0.0  # the writer's own CPU time (its thread's, or the in-line writes')
        self._inline = not drop_frames
        self._last_flush_s = time.monotonic()
        self._controller_type = mission.controller.type
        self._frame_every_n = mission.recording.frame_every_n
        self._raw_frames = _raw_frames(mission)
        self._jpeg_params = [int(cv2.IMWRITE_JPEG_QUALITY), mission.recording.jpeg_quality]
        self._frame_count = 0
        self._tick_seq = 0
        # log times and Foxglove timestamps are wall-clock (lander's clock stays in the bodies'
        # time_s): in flight the offset from the monotonic clock; the lockstep simulator's clock
        # starts at 0 and is re-based at run start
        self._clock_offset_ns = time.time_ns() - time.monotonic_ns()
        self._last_calibration_s = -math.inf
        self._camera_to_body = _camera_transform(mission)
        self._live: LiveServer | None = None
        self._live_images = 0
        self._live_image_every_n = mission.recording.live_image_every_n

    @classmethod
    def open(
        cls,
        path: str | Path,
        mission: MissionConfig,
        source_file: str | None = None,
        drop_frames: bool = True,
        live: LiveServer | None = None,
    ) -> McapRecorder:
        """A recorder on a new file.  ``drop_frames=False`` (lockstep: no real time to keep) makes
        the caller write every record itself instead of queueing it for the writer thread.  With
        ``live``, every message written is also served to Foxglove live (record/live.py)."""
        p = Path(path)
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            stream = p.open("wb")
        except OSError as exc:
            raise RecorderError(f"cannot record to {p}: {exc.strerror or exc}") from exc
        return cls.open_stream(stream, p, mission, source_file, drop_frames, live)

    @classmethod
    def open_stream(
        cls,
        stream: Any,
        path: Path,
        mission: MissionConfig,
        source_file: str | None = None,
        drop_frames: bool = True,
        live: LiveServer | None = None,
    ) -> McapRecorder:
        """A recorder on an open binary stream (``path`` names it in messages)."""
        p = path
        if isinstance(stream, io.RawIOBase):
            # buffered here, not inside `mcap` (which would wrap it out of our reach): closing the
            # stream must flush what finish() wrote
            stream = io.BufferedWriter(stream)
        # LZ4: a tenth of zstd's CPU; most bytes are JPEG, which neither compresses.  Raw frames
        # go uncompressed: sensor noise leaves LZ4 nothing to gain, at a third of the frame's cost.
        raw_frames = _raw_frames(mission)
        compression = CompressionType.NONE if raw_frames else CompressionType.LZ4
        writer = Writer(stream, compression=compression, chunk_size=1024 * 1024)
        writer.start(profile="", library=f"lander {__version__}")
        rec = cls(p, writer, stream, mission, drop_frames)
        for topic, schema in TOPICS.items():
            schema_id = writer.register_schema(schema, "jsonschema", schema_bytes(schema))
            rec._channels[topic] = writer.register_channel(topic, "json", schema_id)
            if live is not None:
                live.add_channel(topic, "json", schema, "jsonschema", schema_bytes(schema))
        image = image_schema(raw_frames)
        schema_id = writer.register_schema(image, "protobuf", protobuf.schema_data(image))
        rec._channels[IMAGE_TOPIC] = writer.register_channel(IMAGE_TOPIC, "protobuf", schema_id)
        if live is not None:
            live.add_channel(IMAGE_TOPIC, "protobuf", image, "protobuf", protobuf.schema_data(image))
        rec._live = live
        intr = mission.camera.intrinsics
        writer.add_metadata(
            "lander",
            {
                "version": __version__,
                "format_version": FORMAT_VERSION,
                "git_revision": git_revision(),
                "mission_name": mission.name,
                "mission_file": source_file or "",
                "created_unix_s": repr(time.time()),
            },
        )
        writer.add_metadata("mission", {"json": mission.model_dump_json()})
        # the flight's clock against the wall (a lockstep run re-bases it in its `run` record)
        writer.add_metadata("clock", {"offset_ns": str(rec._clock_offset_ns)})
        writer.add_metadata(
            "calibration",
            {
                "width_px": str(intr.width_px),
                "height_px": str(intr.height_px),
                "fx_px": repr(intr.fx_px),
                "fy_px": repr(intr.fy_px),
                "cx_px": repr(intr.cx_px),
                "cy_px": repr(intr.cy_px),
                "distortion": json.dumps(list(intr.distortion)),
                "mount": mission.camera.mount.model_dump_json(),
            },
        )
        writer.flush()  # type: ignore[no-untyped-call]
        return rec

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        if not self._inline:
            self._thread = threading.Thread(target=self._run, name="mcap-recorder", daemon=True)
            self._thread.start()

    def close_sync(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._closing.set()
        if self._thread is not None:
            self._thread.join()
        if self._failed is None:
            try:
                self._writer.finish()  # type: ignore[no-untyped-call]
            except OSError as exc:
                self._fail(f"could not finish the file: {exc}")
        with contextlib.suppress(OSError):
            self._stream.close()

    async def close(self) -> None:
        import asyncio

        await asyncio.to_thread(self.close_sync)

    def report_lines(self) -> list[str]:
        per_tick_ms = 1e3 * self.writer_cpu_s / max(self.ticks_written, 1)
        lines = [
            f"recorded {self.ticks_written} ticks, {self.frames_written} frames "
            f"({self.frames_dropped} frames dropped) to {self.path}; over the whole recording the "
            f"writer used {per_tick_ms:.2f} ms of CPU per tick"
        ]
        if self._failed:
            lines.append(f"recording stopped early: {self._failed}")
        return lines

    def cpu_time_s(self) -> float:
        thread = self._thread
        clock = getattr(time, "pthread_getcpuclockid", None)  # not on every platform
        if thread is not None and thread.is_alive() and thread.ident is not None and clock is not None:
            with contextlib.suppress(OSError):  # the thread just ended: its total is below
                return time.clock_gettime(clock(thread.ident))
        return self.writer_cpu_s

    @property
    def failed(self) -> str | None:
        return self._failed

    def _fail(self, why: str) -> None:
        if self._failed is None:
            self._failed = why
            log.error("recording stopped; the flight goes on", reason=why, path=str(self.path))

    # ------------------------------------------------------------------ the Recorder port
    def run_started(self, start_time_s: float, kind: str, seed: int | None = None) -> None:
        self._put(("run", start_time_s, kind, seed))

    def telemetry(self, telemetry: Telemetry) -> None:
        if not self._failed:
            self._put(("telemetry", telemetry))

    def frame(self, frame: Frame, result: FrameResult, attitude: Attitude | None = None) -> None:
        if self._failed:
            return
        self._frame_count += 1
        with_image = (self._frame_count - 1) % self._frame_every_n == 0
        # the frame's bookkeeping is replay-critical: it goes with the records, never dropped
        self._put(("frame", frame.sequence, frame.capture_time_s, frame.received_s, attitude, result))
        if not with_image:
            return
        if self._inline:
            self._put(("image", frame, result))
        elif len(self._frames) >= _FRAME_QUEUE:
            self.frames_dropped += 1
            if self.frames_dropped in (1, 10, 100) or self.frames_dropped % 1000 == 0:
                log.warning("recorder behind: frames dropped", dropped=self.frames_dropped)
        else:
            self._frames.append(("image", frame, result))

    def tick(
        self,
        inputs: TickInputs,
        output: TickOutput,
        sent: Setpoint | None,
        timings: TickTimings,
        frame_sequence: int | None = None,
    ) -> None:
        if not self._failed:
            self._put(("tick", inputs, output, sent, timings, frame_sequence))

    def truth(self, time_s: float, view: CameraView) -> None:
        if not self._failed:
            self._put(("truth", time_s, view))

    def note(self, time_s: float, level: str, text: str) -> None:
        if not self._failed:
            self._put(("note", time_s, level, text))

    def _put(self, item: tuple[Any, ...]) -> None:
        if not self._inline:
            self._records.append(item)
            return
        cpu_s = time.thread_time()
        self._write_safely(item)
        self._flush_if_due()
        self.writer_cpu_s += time.thread_time() - cpu_s

    # ------------------------------------------------------------------ the writer thread
    def _run(self) -> None:
        done = False
        while not done:
            done = self._closing.wait(_DRAIN_EVERY_S if self._live is None else _LIVE_DRAIN_EVERY_S)
            records, frames = self._records, self._frames
            while records:
                self._write_safely(records.popleft())
            # frames after the records they belong with: those queued now, not any arriving meanwhile
            for _ in range(len(frames)):
                self._write_safely(frames.popleft())
            self._flush_if_due()
        self.writer_cpu_s = time.thread_time()  # this thread's CPU since it started

    def _flush_if_due(self) -> None:
        if time.monotonic() - self._last_flush_s >= _FLUSH_EVERY_S:
            self._flush()
            self._last_flush_s = time.monotonic()

    def _flush(self) -> None:
        """Close the open chunk and hand it to the OS: what a SIGKILL cannot take back."""
        if self._failed is not None:
            return
        try:
            self._writer.flush()  # type: ignore[no-untyped-call]
        except OSError as exc:
            self._fail(f"disk write failed: {exc.strerror or exc}")

    def _write_safely(self, item: tuple[Any, ...]) -> None:
        if self._failed is not None:
            return
        try:
            self._write(item)
        except OSError as exc:
            self._fail(f"disk write failed: {exc.strerror or exc}")
        except Exception as exc:  # a bug here must stop the recording, never the flight
            self._fail(f"recorder error: {exc!r}")

    def _add(self, topic: str, log_s: float, publish_s: float, body: dict[str, Any]) -> None:
        self._add_encoded(topic, log_s, publish_s, encode_json(body))

    def _add_encoded(
        self, topic: str, log_s: float, publish_s: float, data: bytes, sequence: int = 0
    ) -> None:
        log_ns = self._wall_ns(log_s)
        self._writer.add_message(self._channels[topic], log_ns, data, self._wall_ns(publish_s), sequence)
        self.messages += 1
        if self._live is not None:
            if topic == IMAGE_TOPIC:
                self._live_images += 1
                if (self._live_images - 1) % self._live_image_every_n:
                    return
            self._live.publish(topic, log_ns, data)

    def _wall_ns(self, t_s: float) -> int:
        return max(0, _ns(t_s) + self._clock_offset_ns) if math.isfinite(t_s) else 0

    def _stamp(self, t_s: float) -> dict[str, int]:
        return _stamp_of_ns(self._wall_ns(t_s))

    def _write(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        if kind == "tick":
            self._write_tick(*item[1:])
        elif kind == "telemetry":
            tel: Telemetry = item[1]
            self._add("/telemetry", tel.time_s, tel.time_s, telemetry_to_json(tel))
        elif kind == "frame":
            _, seq, capture_s, received_s, attitude, result = item
            att = None if attitude is None else [attitude.roll_rad, attitude.pitch_rad, attitude.yaw_rad]
            self._add(
                "/camera/frame",
                received_s,
                capture_s,
                {
                    "sequence": seq,
                    "capture_time_s": capture_s,
                    "received_s": received_s,
                    "attitude_rpy_rad": att,
                },
            )
            body = frame_result_to_json(result)
            body["sequence"] = seq
            self._add("/perception/detection", received_s, capture_s, body)
        elif kind == "image":
            self._write_image(item[1], item[2])
        elif kind == "truth":
            self._write_truth(item[1], item[2])
        elif kind == "note":
            _, t, level, text = item
            self._add(
                "/log",
                t,
                t,
                {
                    "timestamp": self._stamp(t),
                    "level": _LOG_LEVELS.get(level, 2),
                    "message": text,
                    "name": "lander",
                    "file": "",
                    "line": 0,
                },
            )
        elif kind == "run":
            _, start_s, run_kind, seed = item
            if run_kind != "live":  # simulated time, from 0: dated from now
                self._clock_offset_ns = time.time_ns() - _ns(start_s)
            self._writer.add_metadata(
                "run",
                {
                    "start_time_s": repr(start_s),
                    "kind": run_kind,
                    "seed": "" if seed is None else str(seed),
                    "clock_offset_ns": str(self._clock_offset_ns),
                },
            )

    def _write_image(self, frame: Frame, result: FrameResult) -> None:
        stamp_ns = self._wall_ns(frame.capture_time_s)
        image = np.ascontiguousarray(frame.image)
        if frame.jpeg is not None:
            # the camera's own JPEG, which perception's image was decoded from: stored as it came
            data = protobuf.compressed_image(stamp_ns, "camera", frame.jpeg, "jpeg")
        elif self._raw_frames:
            height, width = image.shape[:2]
            encoding = "mono8" if image.ndim == 2 else "bgr8"
            data = protobuf.raw_image(
                stamp_ns, "camera", width, height, encoding, image.strides[0], image.data.cast("B")
            )
        else:
            ok, buf = cv2.imencode(".jpg", image, self._jpeg_params)
            if not ok:
                return
            data = protobuf.compressed_image(stamp_ns, "camera", buf.data.cast("B"), "jpeg")
        # the frame's sequence rides in the MCAP message's own sequence field: Foxglove's schema has none
        self._add_encoded(IMAGE_TOPIC, frame.received_s, frame.capture_time_s, data, frame.sequence)
        stamp = self._stamp(frame.capture_time_s)
        self._calibration(frame.capture_time_s, stamp)
        green = {"r": 0.1, "g": 0.9, "b": 0.2, "a": 1.0}
        polys, texts = [], []
        for m in result.markers:
            pts = [{"x": float(u), "y": float(v)} for u, v in m.corners_px]
            polys.append(
                {
                    "timestamp": stamp,
                    "type": 2,
                    "points": pts,
                    "outline_color": green,
                    "thickness": 2.0,
                    "outline_colors": [],
                    "fill_color": {"r": 0, "g": 0, "b": 0, "a": 0},
                }
            )
            texts.append(
                {
                    "timestamp": stamp,
                    "position": pts[0],
                    "text": str(m.id),
                    "font_size": 14.0,
                    "text_color": green,
                    "background_color": {"r": 0, "g": 0, "b": 0, "a": 0.6},
                }
            )
        self._add(
            "/camera/markers",
            frame.received_s,
            frame.capture_time_s,
            {"timestamp": stamp, "circles": [], "points": polys, "texts": texts, "metadata": []},
        )
        self.frames_written += 1

    def _calibration(self, t_s: float, stamp: dict[str, int]) -> None:
        """The camera's intrinsics as foxglove.CameraCalibration, once a second beside the images:
        Foxglove then projects the image into the 3D scene and draws the camera's frustum."""
        if t_s - self._last_calibration_s < 1.0:
            return
        self._last_calibration_s = t_s
        intr = self._mission.camera.intrinsics
        k = [intr.fx_px, 0.0, intr.cx_px, 0.0, intr.fy_px, intr.cy_px, 0.0, 0.0, 1.0]
        d = list(intr.distortion)
        model = "rational_polynomial" if len(d) >= 8 else "plumb_bob"
        self._add(
            "/camera/calibration",
            t_s,
            t_s,
            {
                "timestamp": stamp,
                "frame_id": "camera",
                "width": intr.width_px,
                "height": intr.height_px,
                "distortion_model": model,
                "D": d if d else [0.0] * 5,
                "K": k,
                "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                "P": [k[0], 0.0, k[2], 0.0, 0.0, k[4], k[5], 0.0, 0.0, 0.0, 1.0, 0.0],
            },
        )

    def _write_tick(
        self,
        inputs: TickInputs,
        output: TickOutput,
        sent: Setpoint | None,
        timings: TickTimings,
        frame_sequence: int | None,
    ) -> None:
        t = inputs.time_s
        rec = output.record
        self._tick_seq += 1
        self._add(
            "/tick",
            t,
            t,
            {
                "seq": self._tick_seq,
                "time_s": t,
                "telemetry": telemetry_to_json(inputs.telemetry),
                "frame_sequence": frame_sequence,
                # the perception result itself is on /perception/detection under this sequence;
                # embedded only when a tick's frame has no sequence (never, from lander's loops)
                "frame": None
                if inputs.frame is None or frame_sequence is not None
                else frame_result_to_json(inputs.frame),
                "setpoint": setpoint_to_json(output.setpoint),
                "command": output.command.value,
                "phase": output.phase.value,
                "transition": transition_to_json(output.transition),
                "sent": setpoint_to_json(sent),
                "landing_target": landing_target_to_json(output.landing_target),
                "pad_reference": output.pad_reference,
            },
        )
        self.ticks_written += 1
        self._add(
            "/fsm/state", t, t, {"time_s": t, "phase": output.phase.value, "command": output.command.value}
        )
        if output.transition is not None:
            self._add("/fsm/transition", t, t, transition_to_json(output.transition) or {})
        if sent is not None:
            self._add("/control/setpoint", t, t, {"time_s": t, **(setpoint_to_json(sent) or {})})
        c = rec.control
        internals: dict[str, Any] = {
            "time_s": t,
            "height_over_pad_m": rec.height_over_pad_m,
            "horizontal_error_m": rec.horizontal_error_m,
            "predicted_miss_m": rec.predicted_miss_m,
            "search_target_ne_m": None if rec.search_target_ne_m is None else list(rec.search_target_ne_m),
            # the estimate lives in this frame, not the autopilot's: plots place it from here
            "dead_reckoned_ned_m": None if rec.dead_reckoned_ned_m is None else list(rec.dead_reckoned_ned_m),
            "velocity_error_ne_mps": None
            if rec.velocity_error_ne_mps is None
            else list(rec.velocity_error_ne_mps),
            "delegate_trim_ne_m": None if rec.delegate_trim_ne_m is None else list(rec.delegate_trim_ne_m),
        }
        if c is not None:
            internals["velocity_ned_mps"] = list(c.velocity_ned_mps)
            # whatever the controller reports, as it reports it (control/base.py)
            internals["controller"] = {
                "type": self._controller_type,
                **{k: list(v) if isinstance(v, tuple) else v for k, v in c.diagnostics.items()},
            }
        if rec.descent_gate is not None:
            g = rec.descent_gate
            internals["descent_gate"] = {
                "height_m": g.height_m,
                "horizontal_error_m": g.horizontal_error_m,
                "cone_radius_m": g.cone_radius_m,
                "fresh_fix": g.fresh_fix,
                "aligned": g.aligned,
                "descend_speed_mps": g.descend_speed_mps,
                "pad_standing": g.pad_standing,
            }
        self._add("/control/internals", t, t, internals)
        est = rec.estimate
        tel = inputs.telemetry
        stamp = self._stamp(t)
        translation, rotation = self._camera_to_body
        transforms = [
            {
                "timestamp": stamp,
                "parent_frame_id": "map",
                "child_frame_id": "world",
                "translation": {"x": 0.0, "y": 0.0, "z": 0.0},
                "rotation": _MAP_TO_WORLD,
            },
            {
                "timestamp": stamp,
                "parent_frame_id": "uav",
                "child_frame_id": "camera",
                "translation": translation,
                "rotation": rotation,
            },
        ]
        if all(math.isfinite(x) for x in tel.position_ned_m):
            a = tel.attitude
            transforms.append(
                {
                    "timestamp": stamp,
                    "parent_frame_id": "world",
                    "child_frame_id": "uav",
                    "translation": _vec(tel.position_ned_m),
                    "rotation": _quat(a.yaw_rad, a.roll_rad, a.pitch_rad),
                }
            )
        if est is not None:
            self._add(
                "/estimator/state",
                t,
                t,
                {
                    "time_s": t,
                    "position_ned_m": _as_list(est.position_ned_m),
                    "velocity_ned_mps": _as_list(est.velocity_ned_mps),
                    "position_std_m": est.position_std_m,
                    "velocity_std_mps": est.velocity_std_mps,
                    "age_s": est.age_s,
                    "yaw_ned_deg": est.yaw_ned_deg,
                    "model_probabilities": None
                    if est.model_probabilities is None
                    else {str(k): v for k, v in est.model_probabilities.items()},
                    "covariance": None if est.covariance is None else np.asarray(est.covariance).tolist(),
                    "update": None
                    if rec.update is None
                    else {
                        "accepted": rec.update.accepted,
                        "reset": rec.update.reset,
                        "mahalanobis2": rec.update.mahalanobis2,
                    },
                },
            )
            yaw = math.radians(est.yaw_ned_deg) if est.yaw_ned_deg is not None else 0.0
            pose = {"position": _vec(est.position_ned_m), "orientation": _quat(yaw)}
            self._add("/pad/pose", t, t, {"timestamp": stamp, "frame_id": "world", "pose": pose})
            transforms.append(
                {
                    "timestamp": stamp,
                    "parent_frame_id": "world",
                    "child_frame_id": "pad_estimate",
                    "translation": pose["position"],
                    "rotation": pose["orientation"],
                }
            )
        self._add("/tf", t, t, {"transforms": transforms})
        self._add(
            "/timing",
            t,
            t,
            {
                "capture_s": timings.capture_s,
                "received_s": timings.received_s,
                "detect_start_s": timings.detect_start_s,
                "detect_end_s": timings.detect_end_s,
                "tick_start_s": timings.tick_start_s,
                "tick_end_s": timings.tick_end_s,
                "sent_s": timings.sent_s,
            },
        )

    def _write_truth(self, t: float, view: CameraView) -> None:
        from lander.frames import rpy_from_rot

        roll, pitch, yaw = rpy_from_rot(view.rot_ned_frd)
        self._add(
            "/truth/uav",
            t,
            t,
            {
                "timestamp": self._stamp(t),
                "frame_id": "world",
                "pose": {"position": _vec(view.position_ned_m), "orientation": _quat(yaw, roll, pitch)},
            },
        )
        self._add(
            "/truth/ugv",
            t,
            t,
            {
                "timestamp": self._stamp(t),
                "frame_id": "world",
                "pose": {"position": _vec(view.pad_ned_m), "orientation": _quat(view.pad_heading_rad)},
            },
        )


def _camera_transform(mission: MissionConfig) -> tuple[dict[str, float], dict[str, float]]:
    """The camera's optical frame in the body (FRD) frame, from the mount: Foxglove's `uav` →
    `camera` transform."""
    from lander.frames import CameraMount

    m = mission.camera.mount
    mount = CameraMount.from_config(m.position_frd_m, m.tilt_rpy_deg)
    return _vec(mount.position_frd_m), _quat_of(mount.rot_frd_cam)


def _raw_frames(mission: MissionConfig) -> bool:
    """Raw pixels on the image channel: lossless asked for, and the camera sends no JPEG of its own
    (an MJPEG camera's bytes are already exactly what perception saw)."""
    return mission.recording.lossless_frames and mission.camera.pixel_format != "mjpeg"


def _as_list(v: Any) -> list[float]:
    return [float(x) for x in np.asarray(v).ravel()]
