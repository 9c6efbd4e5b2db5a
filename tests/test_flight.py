"""Whole flights, end to end, through the real MAVSDK library against the built-in fake PX4.

These run in real time (a landing takes 15-25 s).  They assert outcomes and transitions — what
the vehicle did and what lander commanded — never how long anything took.
"""

from __future__ import annotations

import asyncio
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import pytest
from mcap.reader import make_reader

import lander.app
from lander.app import ExitCode, Flight
from lander.config import MissionConfig, load_mission
from lander.fsm import Phase
from lander.record.mcap_recorder import McapRecorder
from lander.record.reader import read_log
from lander.record.replay import replay
from lander.sim.harness import BuiltInAutopilot, VirtualRobot
from lander.sim.sitl import free_port as free_udp_port
from lander.summary import FlightSummary
from lander.wiring import build_flight

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
_FLIGHT_TIMEOUT_S = 150.0

Hook = Callable[[Flight], None]


def _mission(name: str, **fsm: Any) -> MissionConfig:
    m = load_mission(MISSIONS / name)
    if fsm:
        m = m.model_copy(update={"fsm": m.fsm.model_copy(update=fsm)})
    return m


async def _fly(flight: Flight, when: Phase | None = None, hook: Hook | None = None) -> FlightSummary:
    async def watch() -> None:
        while True:
            p = flight.pipeline
            if p is not None and p.fsm.phase is when and hook is not None:
                with _fake(flight).lock:
                    hook(flight)
                return
            await asyncio.sleep(0.01)

    watcher = asyncio.create_task(watch()) if when is not None else None
    try:
        return await asyncio.wait_for(flight.run(), _FLIGHT_TIMEOUT_S)
    finally:
        if watcher is not None:
            watcher.cancel()


def _external(name: str) -> tuple[MissionConfig, MissionConfig, int]:
    """A mission for our fake run standalone on a port of its own (as PX4 SITL is flown): the
    fake's mission, lander's (``sim.vehicle: external`` at that port), and the port."""
    base = _mission(name)
    assert base.sim is not None
    port = free_udp_port()
    mission = base.model_copy(
        update={
            "sim": base.sim.model_copy(update={"vehicle": "external"}),
            "connection": base.connection.model_copy(update={"url": f"udpin://127.0.0.1:{port}"}),
        }
    )
    return base, mission, port


def _fake(flight: Flight) -> Any:
    """The built-in fake autopilot the flight flies against."""
    assert isinstance(flight.sim, BuiltInAutopilot)
    return flight.sim.fake


def _phases(summary: FlightSummary) -> list[str]:
    return [t["to"] for t in summary.transitions]


def _offboard_requests(flight: Flight) -> list[float]:
    return [t for t, mode, _ in _fake(flight).stats.mode_requests if mode == "OFFBOARD"]


def test_lands_on_a_stationary_pad_and_records_every_tick(tmp_path: Path) -> None:
    base = _mission("sim-stationary.yaml")
    mission = base.model_copy(
        update={"recording": base.recording.model_copy(update={"lossless_frames": True})}
    )
    path = tmp_path / "flight.mcap"
    recorder = McapRecorder.open(path, mission)
    recorder.start()
    flight = build_flight(mission, recorder=recorder, record_path=str(path))

    async def go() -> FlightSummary:
        try:
            return await _fly(flight)
        finally:
            await recorder.close()

    summary = asyncio.run(go())
    assert summary.outcome == "landed", summary.lines()
    assert summary.exit_code == ExitCode.LANDED
    assert summary.touchdown_error_m is not None and summary.touchdown_error_m <= 0.20
    assert ": LANDED on the pad, " in summary.lines()[0]
    assert summary.final_armed is False  # and says so
    phases = _phases(summary)
    for phase in ("goto_search", "track", "descend", "commit", "touchdown", "disarm", "done"):
        assert phase in phases
    assert not _fake(flight).px4.armed  # disarmed on the pad
    # the vehicle never fell out of offboard for lack of setpoints
    assert not any("setpoints lost" in e.text for e in _fake(flight).px4.events)
    # every tick of the pipeline is in the file, in order
    with path.open("rb") as f:
        reader = make_reader(f)
        ticks = [m for _, ch, m in reader.iter_messages(topics=["/tick"])]
    assert len(ticks) == summary.ticks == flight._ticks
    # the receiver's own velocity came down the link too (GPS_RAW_INT), a new fix at its 8 Hz
    fixes = {json.loads(m.data)["telemetry"]["gnss_time_s"] for m in ticks} - {None}
    flown_s = json.loads(ticks[-1].data)["time_s"] - json.loads(ticks[0].data)["time_s"]
    assert len(fixes) == pytest.approx(8.0 * flown_s, rel=0.2)
    # what recording cost the flight is measured over the same ticks as the flight's own CPU
    assert summary.cpu_per_tick_s is not None and summary.recorder_cpu_per_tick_s is not None
    assert 0.0 < summary.recorder_cpu_per_tick_s < summary.cpu_per_tick_s
    # and the live run replays exactly: from its detections, and from its (lossless) frames
    log = read_log(path)
    assert log.truncated is None
    for source in ("detections", "frames"):
        report = replay(log, source=source)
        assert report.ticks == summary.ticks
        assert report.diverged_ticks == 0, (source, report)
        assert report.max_setpoint_diff_mps == 0.0


def test_lands_on_a_pad_moving_at_one_metre_per_second(monkeypatch: pytest.MonkeyPatch) -> None:
    flight = build_flight(_mission("sim-moving-1ms.yaml"))
    vehicles_when_perception_built: list[Any] = []

    class WatchedPerception(lander.app.Perception):
        def __init__(self, mission: MissionConfig) -> None:
            # a first run compiles perception's kernels for ~12 s: that must happen on the ground
            # ...before the fake autopilot has a port and before the vehicle has been heard from
            vehicles_when_perception_built.append((_fake(flight).local_port, flight.vehicle.telemetry()))
            opencv_threads.append(cv2.getNumThreads())
            super().__init__(mission)

    monkeypatch.setattr(lander.app, "Perception", WatchedPerception)
    opencv_threads: list[int] = []
    before = cv2.getNumThreads()
    cv2.setNumThreads(2)
    try:
        summary = asyncio.run(_fly(flight))
        threads_after = cv2.getNumThreads()
    finally:
        cv2.setNumThreads(before)
    assert vehicles_when_perception_built == [(None, None)]
    # OpenCV's pool is the mission's while flying (one thread by default), and given back after
    assert opencv_threads == [flight.mission.perception.opencv_threads] == [1]
    assert threads_after == 2
    assert summary.outcome == "landed", summary.lines()
    assert summary.exit_code == 0
    assert "commit" in _phases(summary)
    assert summary.touchdown_error_m is not None and summary.touchdown_error_m <= 0.20
    # the flight's own CPU, first tick to last, is measured and reported (it sizes a companion computer)
    assert summary.cpu_per_tick_s is not None and math.isfinite(summary.cpu_per_tick_s)
    assert summary.cpu_per_tick_s > 0.0
    assert any("CPU" in line and "per control tick" in line for line in summary.lines())


def test_pilot_takeover_mid_descent_stops_commanding_for_good() -> None:
    mission = _mission("sim-stationary.yaml")
    flight = build_flight(mission)
    summary = asyncio.run(_fly(flight, Phase.DESCEND, lambda f: _fake(f).px4.inject_pilot_takeover()))
    assert summary.outcome == "released", summary.lines()
    assert summary.exit_code == ExitCode.PILOT
    assert "lander stopped commanding at once; the pilot has the vehicle" in "\n".join(summary.lines())
    assert _phases(summary)[-1] == "released"
    stats = _fake(flight).stats
    announced = next(t for t, mode in stats.mode_announced if mode == "POSCTL")
    period = 1.0 / mission.connection.setpoint_rate_hz
    # After the heartbeat that showed the pilot's mode reached lander, at most one control period
    # (plus loopback delivery) of setpoints still arrives, then none.
    late = [t for t in stats.setpoint_times_s if t > announced + period + 0.05]
    assert late == []
    # and lander never asked for offboard again
    assert all(t < announced for t in _offboard_requests(flight))
    assert _fake(flight).px4.mode.name == "POSCTL"


def test_link_loss_is_a_safe_stop_with_a_non_zero_exit() -> None:
    mission = _mission("sim-stationary.yaml")
    flight = build_flight(mission)
    summary = asyncio.run(_fly(flight, Phase.DESCEND, lambda f: _fake(f).px4.inject_link_drop(3.0)))
    assert summary.outcome == "link_lost", summary.lines()
    assert summary.exit_code == ExitCode.LINK_LOST
    assert "the autopilot's own failsafe has the vehicle" in "\n".join(summary.lines())
    px4 = _fake(flight).px4
    # the autopilot's own failsafe held the vehicle, and it ends landing (ours or its own)
    assert any("setpoints lost" in e.text for e in px4.events)
    assert px4.mode.name in ("LAND", "READY", "HOLD")
    lost_at = next(e.time_s for e in px4.events if "setpoints lost" in e.text)
    assert all(t < lost_at for t in _offboard_requests(flight))  # never took offboard back


def test_camera_freeze_holds_then_searches_again() -> None:
    mission = _mission("sim-stationary.yaml", lost_timeout_s=1.0)
    flight = build_flight(mission)

    def freeze(f: Flight) -> None:
        f.capture._source.inject_freeze(4.0)  # type: ignore[union-attr]

    summary = asyncio.run(_fly(flight, Phase.DESCEND, freeze))
    phases = _phases(summary)
    assert flight.capture is not None and flight.capture.frames_rejected.get("frozen", 0) > 0
    first_descend = phases.index("descend")
    after = phases[first_descend:]
    assert "lost" in after  # stopped descending on stale detections
    assert "reacquire" in after or "abort" in after  # then climbed to search again, or gave up
    assert summary.outcome in ("landed", "aborted"), summary.lines()


@pytest.mark.parametrize("url", ["udpin://127.0.0.1:9"])
def test_no_autopilot_is_a_clear_vehicle_error(url: str) -> None:
    mission = MissionConfig()
    mission = mission.model_copy(
        update={
            "connection": mission.connection.model_copy(update={"url": url, "ready_timeout_s": 2.0}),
            "camera": mission.camera.model_copy(update={"source": "0"}),
        }
    )
    summary = asyncio.run(build_flight(mission).run())
    assert summary.outcome == "vehicle_error"
    assert summary.exit_code == ExitCode.VEHICLE
    assert "no autopilot" in summary.message


def test_virtual_camera_against_an_external_autopilot_uses_its_truth() -> None:
    """`sim.vehicle: external` (how PX4 SITL is flown): our fake runs standalone, as PX4 would."""
    from lander.sim.mavlink_vehicle import FakeVehicle

    base, mission, port = _external("sim-stationary.yaml")

    async def go() -> tuple[FlightSummary, Flight]:
        autopilot = FakeVehicle(base, ("127.0.0.1", port))
        await autopilot.start()
        runner = asyncio.create_task(autopilot.run())
        flight = build_flight(mission)
        try:
            return await asyncio.wait_for(flight.run(), _FLIGHT_TIMEOUT_S), flight
        finally:
            autopilot.close()
            await runner

    summary, flight = asyncio.run(go())
    assert isinstance(flight.sim, VirtualRobot) and flight.sim.world is not None
    assert flight.sim.world.use.truth_frames > 0  # rendered from HIL_STATE_QUATERNION, not the estimate
    assert summary.camera_fallbacks == 0 and summary.camera_estimate_frames == 0
    assert summary.outcome == "landed", summary.lines()
    assert summary.exit_code == 0
    # judged by the truth at first contact, as in the lockstep simulator: not by the pipeline
    assert summary.touchdown_error_m is not None and summary.touchdown_error_m <= 0.10
    assert summary.touchdown_rel_speed_mps is not None


def test_a_camera_that_cannot_open_is_a_clear_camera_error() -> None:
    base = _mission("sim-stationary.yaml")
    mission = base.model_copy(
        update={"camera": base.camera.model_copy(update={"source": "/nonexistent/video.mp4"})}
    )
    flight = build_flight(mission)
    summary = asyncio.run(asyncio.wait_for(flight.run(), _FLIGHT_TIMEOUT_S))
    assert summary.outcome == "camera_error"
    assert summary.exit_code == ExitCode.CAMERA
    assert "neither a device, a pipeline nor a file" in summary.message
    assert not _fake(flight).px4.armed  # never armed without a camera


@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
def test_a_signal_is_a_safe_stop_that_finishes_the_log(tmp_path: Path, signal_name: str) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    root = Path(__file__).resolve().parents[1]
    path = tmp_path / "interrupted.mcap"
    cmd = [sys.executable, "-m", "lander.cli", "fly", "--config", str(MISSIONS / "sim-stationary.yaml"),
           "--record", str(path), "--json-logs"]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            time.sleep(0.5)
            try:
                if len(read_log(path, topics={"/tick"}).ticks) >= 60:
                    break
            except Exception:
                pass
        os.kill(proc.pid, getattr(signal, signal_name))
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == ExitCode.INTERRUPTED, err[-2000:]
    events = [json.loads(line) for line in err.splitlines() if line.startswith("{")]
    safe = [e for e in events if e.get("event") == "safe stop"]
    assert safe and safe[0]["action"] == "land"
    assert not any(e.get("event") == "hand-over refused" for e in events)  # the land was acknowledged
    log = read_log(path)
    assert log.truncated is None  # finished properly, summary and all
    assert "interrupted" in out


def test_a_simulated_camera_without_a_simulation_is_refused_before_connecting() -> None:
    summary = asyncio.run(build_flight(MissionConfig()).run())
    assert summary.outcome == "camera_error"
    assert summary.exit_code == ExitCode.CAMERA
    assert "no `sim:` section" in summary.message


def test_a_second_source_with_the_same_system_id_is_ignored_and_the_flight_lands(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """Another autopilot on the vehicle's port, as system 1 too, in another mode and another place:
    the link guard binds to the first autopilot heard and drops the other with a warning."""
    import socket
    import threading

    from pymavlink.dialects.v20 import common as mavlink

    from lander.sim.mavlink_vehicle import FakeVehicle

    base, mission, port = _external("sim-stationary.yaml")
    stop = threading.Event()

    def intruder() -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        posctl = (3 << 16) | 1  # PX4 POSCTL: what a takeover looks like
        while not stop.wait(0.1):
            for msg in (
                mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 129, posctl, 4),
                mav.local_position_ned_encode(0, 30.0, -30.0, -1.0, 0.0, 0.0, 0.0),
            ):
                sock.sendto(msg.pack(mav), ("127.0.0.1", port))
        sock.close()

    async def go() -> tuple[FlightSummary, Flight]:
        autopilot = FakeVehicle(base, ("127.0.0.1", port))
        await autopilot.start()
        runner = asyncio.create_task(autopilot.run())
        flight = build_flight(mission)

        async def join_once_bound() -> None:
            while True:  # the guard binds to the first autopilot heard: the intruder joins once it has
                vehicle = flight.vehicle
                if vehicle is not None and vehicle.link_guard is not None and vehicle.link_guard.peer:
                    break
                await asyncio.sleep(0.05)
            threading.Thread(target=intruder, daemon=True).start()

        joiner = asyncio.create_task(join_once_bound())
        try:
            return await asyncio.wait_for(flight.run(), _FLIGHT_TIMEOUT_S), flight
        finally:
            joiner.cancel()
            stop.set()
            autopilot.close()
            await runner

    summary, flight = asyncio.run(go())
    assert summary.outcome == "landed", summary.lines()
    assert "released" not in _phases(summary)
    assert flight.vehicle is not None
    guard = flight.vehicle.link_guard
    assert guard is not None and guard.stats.dropped > 0 and len(guard.stats.foreign) == 1
    assert summary.touchdown_error_m is not None and summary.touchdown_error_m <= 0.10


def test_a_vehicle_that_never_disarms_fails_the_run_and_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    """The autopilot's land detector never agrees (as ArduPilot's, tilted on the ground): lander
    keeps asking, hands over to the autopilot's land after fsm.disarm_timeout_s, and a vehicle
    still armed after that is a failed run, never a landing."""
    monkeypatch.setattr(lander.app, "_LANDING_WAIT_S", 4.0)
    base = _mission("sim-stationary.yaml", disarm_timeout_s=2.0, force_disarm_after_s=None)
    assert base.sim is not None
    autopilot = base.sim.autopilot.model_copy(update={"land_detect_delay_s": 1e4})
    mission = base.model_copy(update={"sim": base.sim.model_copy(update={"autopilot": autopilot})})
    summary = asyncio.run(_fly(build_flight(mission)))
    assert summary.outcome == "left_armed", summary.lines()
    assert summary.exit_code == ExitCode.NOT_LANDED
    assert any(t["event"] == "disarm_timeout" for t in summary.transitions)
    assert summary.touchdown_error_m is not None  # it did touch down: only the disarm failed


def test_a_disarm_refused_on_the_pad_is_forced_and_the_flight_lands() -> None:
    """ArduPilot SITL kept refusing to disarm, level and still on the ground after a landing on a
    moving pad: after fsm.force_disarm_after_s of refusals, pressing down yet not moving
    vertically, lander forces the disarm (MAVLink's force flag) and the landing counts."""
    base = _mission("sim-stationary.yaml", force_disarm_after_s=1.0)
    assert base.sim is not None
    autopilot = base.sim.autopilot.model_copy(update={"land_detect_delay_s": 1e4})
    mission = base.model_copy(update={"sim": base.sim.model_copy(update={"autopilot": autopilot})})
    flight = build_flight(mission)
    summary = asyncio.run(_fly(flight))
    assert summary.outcome == "landed", summary.lines()
    assert summary.exit_code == ExitCode.LANDED
    assert _phases(summary)[-2:] == ["disarm", "done"]
    events = [e.text for e in _fake(flight).px4.events]
    assert "disarm denied: not landed" in events and "disarmed" in events


def test_an_estimate_that_reads_a_descent_on_the_pad_does_not_block_the_forced_disarm() -> None:
    """PX4 SIH's EKF2, on the ground after a landing, read a descent growing to 0.35 m/s while its
    position sank 0.06 m/s and its land detector refused the disarm (CI, stop 23).  The forced
    disarm judges the position's sink rate, so the flight still ends in lander's own disarm."""
    base = _mission("sim-stationary.yaml", disarm_timeout_s=8.0)
    assert base.sim is not None and base.fsm.force_disarm_after_s == 3.0
    autopilot = base.sim.autopilot.model_copy(update={"land_detect_delay_s": 1e4})
    telemetry = base.sim.telemetry.model_copy(
        update={"contact_velocity_error_growth_mps2": 0.1, "contact_velocity_error_max_mps": 0.35}
    )
    sim = base.sim.model_copy(update={"autopilot": autopilot, "telemetry": telemetry})
    flight = build_flight(base.model_copy(update={"sim": sim}))
    summary = asyncio.run(_fly(flight))
    assert summary.outcome == "landed", summary.lines()
    assert _phases(summary)[-2:] == ["disarm", "done"]
    assert not any(t["event"] == "disarm_timeout" for t in summary.transitions)
    # the estimate did read a descent on the pad, to the end
    assert _fake(flight).px4.telemetry_state.velocity_ned_mps[2] > 0.25


def test_the_receivers_velocity_is_read_from_speed_and_course() -> None:
    from lander.vehicle.mavsdk_vehicle import gnss_velocity_ne_mps

    north_east = gnss_velocity_ne_mps({"fix_type": 3, "vel": 100, "cog": 4500})
    assert north_east == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))
    assert gnss_velocity_ne_mps({"fix_type": 3, "vel": 50, "cog": 27000}) == pytest.approx((0.0, -0.5))
    assert gnss_velocity_ne_mps({"fix_type": 3, "vel": 0, "cog": 65535}) == (0.0, 0.0)  # at rest
    assert gnss_velocity_ne_mps({"fix_type": 2, "vel": 50, "cog": 0}) is None  # no 3D fix
    assert gnss_velocity_ne_mps({"fix_type": 3, "vel": 65535, "cog": 0}) is None  # speed unknown
    assert gnss_velocity_ne_mps({"fix_type": 3, "vel": 50, "cog": 65535}) is None  # course unknown
    assert gnss_velocity_ne_mps({"fix_type": 3}) is None
