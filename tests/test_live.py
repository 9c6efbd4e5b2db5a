"""Foxglove live: a simulated `lander fly` serves its channels over the Foxglove WebSocket protocol
while it flies, and a client (speaking that protocol, as Foxglove does) subscribes to every
channel and decodes what it receives."""

from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path

import jsonschema
import pytest

from lander.cli import main
from lander.config import load_mission
from lander.record.live import LiveServer
from lander.record.mcap_recorder import McapRecorder
from lander.record.reader import read_log
from lander.record.schemas import TOPICS
from lander.summary import FlightSummary
from lander.wiring import build_flight
from tests.foxglove_client import BackgroundClient

MISSIONS = Path(__file__).resolve().parents[1] / "missions"


def test_a_live_flight_is_served_to_a_foxglove_client(tmp_path: Path) -> None:
    from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

    mission = load_mission(MISSIONS / "sim-stationary.yaml")
    live = LiveServer(port=0, host="127.0.0.1")  # a port of its own
    path = tmp_path / "flight.mcap"
    recorder = McapRecorder.open(path, mission, live=live)
    client = BackgroundClient(live.url)

    async def go() -> FlightSummary:
        recorder.start()
        try:
            return await asyncio.wait_for(build_flight(mission, recorder=recorder).run(), 150.0)
        finally:
            await recorder.close()

    try:
        summary = asyncio.run(go())
        time.sleep(1.0)  # the last messages still on their way to the viewer
    finally:
        received = client.finish()
        live.stop()
    assert summary.outcome == "landed", summary.lines()
    assert received.subprotocol is not None and received.server_info is not None
    advertised = {ch["topic"]: ch for ch in received.channels.values()}
    assert set(advertised) == set(TOPICS) | {"/camera/image"}
    # JSON channels decode and validate against the schema the server advertised with them
    for topic in ("/telemetry", "/fsm/state", "/control/internals", "/tf", "/camera/calibration"):
        bodies = received.json_bodies(topic)
        assert bodies, topic
        schema = json.loads(advertised[topic]["schema"])
        for body in bodies[:: max(len(bodies) // 20, 1)]:
            jsonschema.validate(body, schema)
    phases = {b["phase"] for b in received.json_bodies("/fsm/state")}
    assert {"track", "descend", "commit", "touchdown"} <= phases
    # the image channel: protobuf, decoded by Foxglove's own class
    images = received.messages["/camera/image"]
    assert advertised["/camera/image"]["encoding"] == "protobuf"
    decoded = CompressedImage.FromString(images[len(images) // 2][1])
    assert decoded.format == "jpeg" and decoded.data[:2] == b"\xff\xd8" and decoded.frame_id == "camera"
    # the viewer saw the flight as recorded: every tick of the file was served
    log = read_log(path)
    assert len(received.messages["/tick"]) == len(log.ticks) == summary.ticks
    assert [json.loads(d)["seq"] for _, d in received.messages["/tick"]] == [t["seq"] for t in log.ticks]


def test_live_without_recording_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["fly", "--config", str(MISSIONS / "sim-stationary.yaml"), "--live", "0", "--no-record"])
    assert code == 2
    assert "--live serves what is recorded" in capsys.readouterr().err
