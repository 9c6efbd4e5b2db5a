"""The flight recorder, replay and plots: every tick in the file, Foxglove-readable channels,
exact replay, and logs that are cut short, corrupt or from another version."""

from __future__ import annotations

import errno
import io
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from structlog.testing import capture_logs

from lander.config import MissionConfig, SimConfig, SimUgvConfig, UgvPath, load_mission
from lander.record.mcap_recorder import McapRecorder
from lander.record.plots import write_plots
from lander.record.reader import LogError, read_log
from lander.record.replay import replay
from lander.record.schemas import FOXGLOVE, TOPICS
from lander.sim.lockstep import RunResult, run_landing

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
ROOT = Path(__file__).resolve().parents[1]


def _mission(lossless: bool = False) -> MissionConfig:
    m = load_mission(MISSIONS / "thesis_moving_1mps.yaml")
    return m.model_copy(update={"recording": m.recording.model_copy(update={"lossless_frames": lossless})})


def _record(path: Path, mission: MissionConfig) -> tuple[RunResult, McapRecorder]:
    rec = McapRecorder.open(path, mission, drop_frames=False)
    rec.start()
    try:
        result = run_landing(mission, 0, recorder=rec)
    finally:
        rec.close_sync()
    return result, rec


@pytest.fixture(scope="module")
def lossless_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, RunResult]:
    path = tmp_path_factory.mktemp("rec") / "lossless.mcap"
    result, _ = _record(path, _mission(lossless=True))
    return path, result


@pytest.fixture(scope="module")
def jpeg_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "jpeg.mcap"
    _record(path, _mission(lossless=False))
    return path


def test_every_lockstep_tick_is_in_the_file(lossless_log: tuple[Path, RunResult]) -> None:
    path, result = lossless_log
    assert result.outcome == "landed"
    log = read_log(path)
    assert log.truncated is None
    assert len(log.ticks) == result.ticks
    assert [t["seq"] for t in log.ticks] == list(range(1, result.ticks + 1))
    assert len(log.topic("/camera/frame")) == result.frames
    assert len(log.topic("/camera/image")) == result.frames


def _protobuf_class(schema_name: str, schema_data: bytes) -> Any:
    """Google's own protobuf runtime reads our hand-written descriptor, as Foxglove would."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


# Foxglove's field numbers and types (foxglove-sdk schemas/proto/foxglove/*.proto)
_FOXGLOVE_PROTO_FIELDS = {
    "foxglove.CompressedImage": {"timestamp": (1, 11), "frame_id": (4, 9), "data": (2, 12), "format": (3, 9)},
    "foxglove.RawImage": {
        "timestamp": (1, 11),
        "frame_id": (7, 9),
        "width": (2, 7),
        "height": (3, 7),
        "encoding": (4, 9),
        "step": (5, 7),
        "data": (6, 12),
    },
}


@pytest.mark.parametrize("lossless", [True, False], ids=["raw", "jpeg"])
def test_channels_carry_the_schemas_foxglove_expects(
    lossless: bool, lossless_log: tuple[Path, RunResult], jpeg_log: Path
) -> None:
    path = lossless_log[0] if lossless else jpeg_log
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        by_topic = {c.topic: c for c in summary.channels.values()}
        assert set(by_topic) == set(TOPICS) | {"/camera/image"}
        for topic, channel in by_topic.items():
            schema = summary.schemas[channel.schema_id]
            if topic == "/camera/image":
                continue
            assert schema.name == TOPICS[topic]
            assert channel.message_encoding == "json"
            assert schema.encoding == "jsonschema"
            body = json.loads(schema.data)
            assert body["title"] == schema.name
            if schema.name in FOXGLOVE:
                assert body["properties"].keys() == FOXGLOVE[schema.name]["properties"].keys()
        image = by_topic["/camera/image"]
        image_schema = summary.schemas[image.schema_id]
        assert image.message_encoding == "protobuf" and image_schema.encoding == "protobuf"
        assert image_schema.name == ("foxglove.RawImage" if lossless else "foxglove.CompressedImage")
        image_class = _protobuf_class(image_schema.name, image_schema.data)
        fields = {f.name: (f.number, f.type) for f in image_class.DESCRIPTOR.fields}
        assert fields == _FOXGLOVE_PROTO_FIELDS[image_schema.name]
        # the well-known messages have the fields Foxglove reads
        images = 0
        for _, channel, message in reader.iter_messages(topics=["/camera/image", "/camera/markers", "/tf"]):
            if channel.topic == "/camera/image":
                decoded = image_class.FromString(message.data)
                assert decoded.frame_id == "camera"
                assert decoded.timestamp.seconds * 10**9 + decoded.timestamp.nanos == message.publish_time
                assert message.sequence > 0  # the frame's sequence, which /camera/frame also carries
                if lossless:
                    assert (decoded.encoding, decoded.width, decoded.height) == ("mono8", 848, 480)
                    assert len(decoded.data) == decoded.step * decoded.height
                else:
                    assert decoded.format == "jpeg" and decoded.data[:2] == b"\xff\xd8"
                images += 1
                continue
            body = json.loads(message.data)
            if channel.topic == "/camera/markers":
                assert all(len(p["points"]) == 4 for p in body["points"])
            else:
                parents = {tr["parent_frame_id"] for tr in body["transforms"]}
                assert {"map", "world", "uav"} <= parents
        assert images > 0
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert {"lander", "mission", "calibration", "run"} <= metadata.keys()
    assert metadata["lander"]["git_revision"]
    assert MissionConfig.model_validate_json(metadata["mission"]["json"]).name == "thesis_moving_1mps"


def _official(name: str) -> Any:
    """Foxglove's own message class (foxglove-schemas-protobuf)."""
    import importlib

    short = name.split(".", 1)[1]
    return getattr(importlib.import_module(f"foxglove_schemas_protobuf.{short}_pb2"), short)


def _protobuf_json(value: Any) -> Any:
    """Foxglove's JSON encoding of a message as protobuf's JSON mapping reads it: a time is
    {sec, nsec} there and an RFC 3339 string here."""
    from google.protobuf.timestamp_pb2 import Timestamp

    if isinstance(value, dict):
        if set(value) == {"sec", "nsec"}:
            return Timestamp(seconds=value["sec"], nanos=value["nsec"]).ToJsonString()
        return {k: _protobuf_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_protobuf_json(v) for v in value]
    return value


def test_every_channel_decodes_against_the_official_schemas(lossless_log: tuple[Path, RunResult]) -> None:
    import jsonschema
    from google.protobuf.json_format import ParseDict

    from lander.frames import rot_from_quaternion

    decoded: dict[str, int] = {}
    log_times: list[int] = []
    with lossless_log[0].open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        for schema, channel, message in reader.iter_messages():
            if decoded.get(channel.topic, 0) >= 40:  # every channel, 40 messages of each
                continue
            name = schema.name
            if channel.message_encoding == "protobuf":
                _official(name).FromString(message.data)  # the image, by Foxglove's own class
            elif name.startswith("foxglove."):
                body = json.loads(message.data)
                official = _official(name)
                # every field we write is one of Foxglove's, with its type: unknown fields fail
                ParseDict(_protobuf_json(body), official(), ignore_unknown_fields=False)
                ours = set(json.loads(schema.data)["properties"])
                assert ours <= {fd.name for fd in official.DESCRIPTOR.fields}, name
            else:
                jsonschema.validate(json.loads(message.data), json.loads(schema.data))
            decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
            log_times.append(message.log_time)
    assert (set(TOPICS) | {"/camera/image"}) - set(decoded) <= {"/log"}, set(decoded)  # /log: on warnings
    # the lander.* schemas list their fields, with a description for each
    for topic, name in TOPICS.items():
        body = json.loads(
            summary.schemas[
                summary.channels[next(i for i, c in summary.channels.items() if c.topic == topic)].schema_id
            ].data
        )
        assert body.get("properties"), topic
        if name.startswith("lander."):
            assert all("description" in p for p in body["properties"].values()), topic
    log = read_log(lossless_log[0])
    # log times are wall-clock, dated from when the file was created (the sim's clock starts at 0
    # s): lander's clock plus the recorded offset, which is the file's creation date
    created_ns = int(float(log.metadata["lander"]["created_unix_s"]) * 1e9)
    assert abs(log.clock_offset_ns - created_ns) < 60 * 10**9
    assert min(log_times) >= log.clock_offset_ns
    for log_ns, _, body in log.messages["/fsm/state"][:50]:
        assert log_ns == log.clock_offset_ns + round(body["time_s"] * 1e9)
    calibration = log.topic("/camera/calibration")
    intr = _mission().camera.intrinsics
    assert calibration and calibration[0]["K"][0] == intr.fx_px and calibration[0]["frame_id"] == "camera"
    tf = {(t["parent_frame_id"], t["child_frame_id"]): t for t in log.topic("/tf")[0]["transforms"]}
    q = tf[("map", "world")]["rotation"]
    rot = rot_from_quaternion(q["w"], q["x"], q["y"], q["z"])
    assert np.allclose(rot @ [0.0, 0.0, 1.0], [0.0, 0.0, -1.0])  # NED down is the z-up view's down
    assert np.allclose(rot @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])  # north is ENU's y
    assert ("uav", "camera") in tf


def test_replay_of_an_unchanged_run_diverges_by_exactly_zero(lossless_log: tuple[Path, RunResult]) -> None:
    log = read_log(lossless_log[0])
    for source in ("detections", "frames"):
        report = replay(log, source=source)
        assert report.ticks == len(log.ticks)
        assert report.diverged_ticks == 0, (source, report)
        assert report.max_setpoint_diff_mps == 0.0
        assert report.first_divergence_s is None
    assert replay(log, source="frames").frames_reprocessed == len(log.topic("/camera/frame"))


def test_replay_with_a_changed_config_reports_where_it_diverges(lossless_log: tuple[Path, RunResult]) -> None:
    log = read_log(lossless_log[0])
    m = _mission(lossless=True)
    changed = m.model_copy(update={"controller": m.controller.model_copy(update={"lead_time_s": 0.6})})
    report = replay(log, changed)
    assert report.diverged_ticks > 0
    assert report.first_divergence_s is not None and report.first_divergence_s > 0.0
    assert report.max_setpoint_diff_mps > 0.0


def test_jpeg_frames_replay_reports_the_divergence(jpeg_log: Path) -> None:
    log = read_log(jpeg_log)
    assert replay(log, source="detections").diverged_ticks == 0
    frames = replay(log, source="frames")
    assert frames.frames_reprocessed > 0  # ran; JPEG changes what the detector sees
    assert frames.ticks == len(log.ticks)
    # reported against a tolerance, not as a failure: the same decisions, setpoints a hair apart
    assert replay(log, source="detections").verdict() == "exact"
    if frames.diverged_ticks:
        assert frames.verdict() in ("within tolerance", "diverged")
        assert frames.verdict(tolerance_mps=math.inf) == (
            "within tolerance" if frames.decision_ticks == 0 else "diverged"
        )


def test_replay_with_another_config_is_reported_as_diverged(lossless_log: tuple[Path, RunResult]) -> None:
    log = read_log(lossless_log[0])
    m = _mission(lossless=True)
    changed = m.model_copy(update={"controller": m.controller.model_copy(update={"contact_speed_mps": 1.2})})
    report = replay(log, changed)
    assert (
        report.verdict() == "diverged" and report.decision_ticks >= 0 and report.max_setpoint_diff_mps > 0.1
    )


def test_truncated_and_corrupt_logs(lossless_log: tuple[Path, RunResult], tmp_path: Path) -> None:
    data = lossless_log[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    log = read_log(cut)
    assert log.truncated is not None
    assert 0 < len(log.ticks) < len(read_log(lossless_log[0]).ticks)
    assert replay(log).diverged_ticks == 0  # the readable part replays exactly
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not a flight log" * 100)
    with pytest.raises(LogError, match="not a readable MCAP"):
        read_log(junk)
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "missing.mcap")


def test_a_log_from_another_format_version_is_refused(tmp_path: Path) -> None:
    import lander.record.mcap_recorder as recorder_module

    path = tmp_path / "old.mcap"
    original = recorder_module.FORMAT_VERSION
    recorder_module.FORMAT_VERSION = "0"
    try:
        rec = McapRecorder.open(path, MissionConfig())
        rec.start()
        rec.close_sync()
    finally:
        recorder_module.FORMAT_VERSION = original
    with pytest.raises(LogError, match="log format 0"):
        read_log(path)


class _FillingDisk(io.RawIOBase):
    """A stream that accepts ``capacity`` bytes and then fails like a full disk."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.written = 0

    def writable(self) -> bool:
        return True

    def write(self, b: bytes) -> int:  # type: ignore[override]
        if self.written + len(b) > self.capacity:
            raise OSError(errno.ENOSPC, "No space left on device")
        self.written += len(b)
        return len(b)

    def tell(self) -> int:
        return self.written


def test_a_full_disk_stops_the_recording_not_the_flight(tmp_path: Path) -> None:
    disk = _FillingDisk(400_000)
    mission = _mission()
    rec = McapRecorder.open_stream(disk, tmp_path / "full.mcap", mission, drop_frames=False)
    rec.start()
    result = run_landing(mission, 0, recorder=rec)
    rec.close_sync()
    assert result.outcome == "landed"
    assert rec.failed is not None and "No space left" in rec.failed
    assert any("recording stopped early" in line for line in rec.report_lines())


class _StalledDisk(io.RawIOBase):
    """A file whose writes block while ``flowing`` is clear (an SD card or network disk that hangs),
    then go through."""

    def __init__(self, path: Path) -> None:
        self.file = path.open("wb")
        self.flowing = threading.Event()
        self.flowing.set()

    def writable(self) -> bool:
        return True

    def write(self, b: bytes) -> int:  # type: ignore[override]
        self.flowing.wait()
        return self.file.write(b)

    def tell(self) -> int:
        return self.file.tell()

    def close(self) -> None:
        self.file.close()
        super().close()


def test_a_disk_that_cannot_keep_up_costs_frames_never_ticks(tmp_path: Path) -> None:
    path = tmp_path / "stalled.mcap"
    disk = _StalledDisk(path)
    mission = _mission(lossless=True)  # raw frames: the writer reaches the disk after a few of them
    rec = McapRecorder.open_stream(disk, path, mission)  # the live recorder: a thread behind queues
    rec.start()
    disk.flowing.clear()
    with capture_logs() as logs:
        result = run_landing(mission, 0, recorder=rec)
        disk.flowing.set()  # the disk comes back; the backlog is written
        rec.close_sync()
    assert result.outcome == "landed"
    assert rec.failed is None
    assert rec.ticks_written == result.ticks  # every tick, however far behind the disk was
    assert rec.frames_dropped > 0 and rec.frames_written + rec.frames_dropped == result.frames
    assert any(e["event"] == "recorder behind: frames dropped" for e in logs)
    assert f"({rec.frames_dropped} frames dropped)" in rec.report_lines()[0]
    log = read_log(path)
    assert log.truncated is None
    # a frame's detection goes with the ticks, never dropped: the flight still replays exactly
    report = replay(log)
    assert report.ticks == result.ticks and report.diverged_ticks == 0


FIGURES = {"top_view", "altitude", "horizontal_error", "state_machine", "velocity_north", "velocity_down"}


def _plotted(log_path: Path, out: Path) -> dict[str, Path]:
    written = {p.name: p for p in write_plots(read_log(log_path), out)}
    assert {f"{n}.png" for n in FIGURES} | {"summary.png", "summary.pdf"} <= set(written)
    assert all(p.stat().st_size > 5000 for p in written.values())
    assert written["summary.pdf"].read_bytes().startswith(b"%PDF")
    return written


def test_plots_of_a_landing_mark_start_and_touchdown(
    lossless_log: tuple[Path, RunResult], tmp_path: Path
) -> None:
    from lander.record.plots import _summary_lines, flight_of

    _plotted(lossless_log[0], tmp_path / "plots")
    flight = flight_of(read_log(lossless_log[0]))
    assert flight.outcome == "landed" and flight.touchdown_s is not None
    summary = "\n".join(_summary_lines(flight))
    assert "from the pad centre (truth)" in summary
    contact = float(summary.split("descending at ")[1].split(" m/s")[0])
    assert 0.4 <= contact <= 0.7  # the final descent's flare, as the log shows it
    # the estimate after touchdown is drawn apart, as the prediction it is
    assert (flight.estimate_t_s > flight.touchdown_s).any()


def test_plots_of_a_failed_and_of_a_truncated_flight(
    lossless_log: tuple[Path, RunResult], tmp_path: Path
) -> None:
    from lander.record.plots import flight_of

    far = MissionConfig(
        sim=SimConfig(timeout_s=30.0, ugv=SimUgvConfig(start_ned_m=(30.0, 30.0), path=UgvPath.STATIONARY))
    )
    far = far.model_copy(update={"fsm": far.fsm.model_copy(update={"search_timeout_s": 4.0})})
    failed = tmp_path / "failed.mcap"
    _record(failed, far)
    _plotted(failed, tmp_path / "failed")
    assert flight_of(read_log(failed)).outcome.startswith("abort: no pad found")
    data = lossless_log[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 3])
    _plotted(cut, tmp_path / "cut")
    assert "log cut short" in " ".join(flight_of(read_log(cut)).notes)


def test_sigkill_mid_flight_leaves_a_log_readable_to_within_a_second(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    cmd = [sys.executable, "-m", "lander.cli", "fly", "--config", str(MISSIONS / "sim-stationary.yaml"),
           "--record", str(path)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:  # wait until the control loop has been ticking a while
            time.sleep(0.5)
            if path.exists():
                try:
                    if len(read_log(path, topics={"/tick"}).ticks) >= 60:
                        break
                except LogError:
                    pass  # not even the header flushed yet
        assert proc.poll() is None, "the flight ended before it could be killed"
        os.kill(proc.pid, signal.SIGKILL)
        killed_at = time.monotonic()  # the same CLOCK_MONOTONIC the child stamps ticks with
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    log = read_log(path)
    assert len(log.ticks) > 0
    last_tick_s = log.end_time_s
    assert last_tick_s is not None
    assert killed_at - last_tick_s <= 1.0
    out = subprocess.run(
        [sys.executable, "-m", "lander.cli", "replay", str(path), "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["ticks"] == len(log.ticks) and report["diverged_ticks"] == 0
    assert "truncated" in out.stderr
    # and it plots (it died with a LogError traceback: the run record is written at the end)
    from lander.cli import main

    assert main(["plot", str(path), "--out", str(tmp_path / "plots")]) == 0
    assert (tmp_path / "plots" / "summary.png").is_file()


def test_replay_and_plot_commands_report_bad_files_without_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from lander.cli import main

    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x00" * 1000)
    assert main(["replay", str(junk)]) == 2
    assert "not a readable MCAP flight log" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "missing.mcap"), "--out", str(tmp_path / "p")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_json_records_are_strict_json_and_carry_nan_back() -> None:
    """NaN (an attitude not yet received) is written as null, which strict readers accept and
    replay reads back as NaN; every other float comes back bit for bit."""
    import math
    from dataclasses import replace

    import numpy as np

    from lander.frames import Attitude
    from lander.record.codec import decode_json, encode_json, telemetry_from_json, telemetry_to_json
    from lander.telemetry import FlightMode, LandedState, Telemetry

    tel = Telemetry(
        0.1 + 0.2,
        (1e-17, -2.5e300, 1.0 / 3.0),
        (float(np.float64(0.7)), 0.0, -0.0),
        Attitude(math.nan, math.nan, math.nan),
        True,
        LandedState.IN_AIR,
        FlightMode.OFFBOARD,
    )
    data = encode_json(telemetry_to_json(tel))

    def no_constants(name: str) -> None:
        raise AssertionError(f"non-JSON constant {name}")

    json.loads(data, parse_constant=no_constants)
    back = telemetry_from_json(decode_json(data))
    assert all(
        math.isnan(x) for x in (back.attitude.roll_rad, back.attitude.pitch_rad, back.attitude.yaw_rad)
    )
    assert (back.time_s, back.position_ned_m, back.velocity_ned_mps) == (
        tel.time_s,
        tel.position_ned_m,
        tel.velocity_ned_mps,
    )
    assert math.copysign(1.0, back.velocity_ned_mps[2]) == -1.0
    assert back.gnss_velocity_ne_mps is None and back.gnss_time_s is None
    # the receiver's velocity and its time come back too; a log written before them reads as none
    with_gnss = replace(tel, gnss_velocity_ne_mps=(0.1 + 0.2, -1.0 / 3.0), gnss_time_s=12.5)
    back = telemetry_from_json(decode_json(encode_json(telemetry_to_json(with_gnss))))
    assert (back.gnss_velocity_ne_mps, back.gnss_time_s) == ((0.1 + 0.2, -1.0 / 3.0), 12.5)
    old_log = {k: v for k, v in telemetry_to_json(with_gnss).items() if not k.startswith("gnss")}
    assert telemetry_from_json(old_log).gnss_velocity_ne_mps is None


def test_an_mjpeg_cameras_own_jpegs_are_recorded_and_replay_exactly(tmp_path: Path) -> None:
    """The camera's bytes are stored as they came (even with lossless frames asked for: they are
    what perception's images were decoded from), so replay from frames of a JPEG log is exact."""
    base = _mission(lossless=True)
    mission = base.model_copy(update={"camera": base.camera.model_copy(update={"pixel_format": "mjpeg"})})
    path = tmp_path / "mjpeg.mcap"
    result, _ = _record(path, mission)
    assert result.outcome == "landed"
    log = read_log(path)
    images = log.topic("/camera/image")
    assert len(images) == result.frames
    assert {b["image"].image_format for b in images} == {"jpeg"}
    assert {log.schemas[c.schema_id].name for c in log.channels.values() if c.topic == "/camera/image"} == {
        "foxglove.CompressedImage"
    }
    report = replay(log, source="frames")
    assert report.frames_reprocessed == result.frames
    assert report.diverged_ticks == 0 and report.max_setpoint_diff_mps == 0.0


def test_the_shipped_foxglove_layout_names_only_channels_and_fields_that_exist() -> None:
    import re

    from lander.record.jsonschemas import FOXGLOVE, LANDER

    layout = json.loads((ROOT / "docs/foxglove/lander-layout.json").read_text())
    schemas = {**FOXGLOVE, **LANDER}
    topics = {**TOPICS, "/camera/image": "foxglove.CompressedImage"}

    def field_exists(schema: dict[str, Any], parts: list[str]) -> bool:
        for part in parts:
            name = re.sub(r"\[\d+\]$", "", part)
            props = schema.get("properties") or {}
            if name not in props:
                return False
            schema = props[name]
            if part != name:  # an index into an array
                if "array" not in schema.get("type", []):
                    return False
                schema = schema.get("items", {})
        return True

    checked = 0
    for panel, config in layout["configById"].items():
        for path in config.get("paths", []):
            topic, *fields = path["value"].split(".")
            assert topic in topics, (panel, topic)
            assert field_exists(schemas[topics[topic]], fields), (panel, path["value"])
            checked += 1
        for topic in config.get("topics", {}):
            assert topic in topics, (panel, topic)
        image = config.get("imageMode", {})
        for topic in [image.get("imageTopic"), image.get("calibrationTopic"), *image.get("annotations", {})]:
            assert topic is None or topic in topics, (panel, topic)
    assert checked >= 8
    # every panel placed in the layout tree is configured, and the other way round
    placed = set(re.findall(r'"([A-Za-z0-9]+![a-z0-9]+)"', json.dumps(layout["layout"])))
    assert placed == set(layout["configById"])
