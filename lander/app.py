"""`lander fly`: the one asyncio process that flies a landing.

Cooperating tasks under one ``TaskGroup``: camera capture (a thread, newest frame wins) feeding
perception (a worker thread), telemetry (MAVSDK subscriptions), the control loop (one pipeline
tick per new detection, and on a deadline so setpoints never stop flowing), the recorder (behind
its own queue) and an event-loop lag monitor.

A flight is given its parts (:class:`FlightParts`: a vehicle, a camera to open once the vehicle is
ready, and optionally a simulated world around it) and wires none itself: :mod:`lander.wiring`
builds them from a mission.

Whatever ends the flight — landing, abort, a pilot's takeover, a lost link, a signal, a task that
died — ends in :meth:`Flight._safe_stop`: land or hold as configured unless the pilot has control.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import math
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, NoReturn

import cv2
import numpy as np
import structlog

from lander.camera.base import CameraError, FrameSource
from lander.camera.capture import CameraCapture, CameraHealth
from lander.clock import Clock, MonotonicClock
from lander.config import AbortAction, MissionConfig
from lander.control.delegate import lead_advice
from lander.fsm import TERMINAL, Event, Phase
from lander.perception.frame import FrameResult, Perception, TrackingPerception
from lander.pipeline import LandingPipeline, TickInputs
from lander.record.base import NullRecorder, Recorder, TickTimings
from lander.sim.harness import SimHarness
from lander.summary import FlightSummary
from lander.telemetry import Command, LandedState, LandingTarget, Setpoint
from lander.vehicle.base import ParamsNotSet, Vehicle, VehicleError, VehicleFailure
from lander.vehicle.pad_reference import PadReferenceSwitch

log = structlog.get_logger("lander.fly")

_LAG_PROBE_S = 0.01
_TAKEOFF_TIMEOUT_S = 40.0
_LANDING_WAIT_S = 60.0


class ExitCode(IntEnum):
    LANDED = 0
    NOT_LANDED = 1  # aborted, missed, timed out
    BAD_INPUT = 2  # a bad config (the CLI's)
    VEHICLE = 3  # no connection, not ready, arming or offboard refused
    LINK_LOST = 4
    PILOT = 5  # a pilot took over
    CAMERA = 6
    INTERRUPTED = 130


class _LinkLost(Exception):
    pass


class _Interrupted(Exception):
    pass


@dataclass
class _Detection:
    sequence: int
    frame_capture_s: float
    frame_received_s: float
    detect_start_s: float
    detect_end_s: float
    result: FrameResult


def _p(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


@dataclass
class FlightParts:
    """What a flight flies with.  ``camera`` is called once the vehicle is ready (a virtual
    camera needs the vehicle's truth); ``sim`` is the simulated world, when there is one."""

    vehicle: Vehicle
    camera: Callable[[], FrameSource]
    sim: SimHarness | None = None


class Flight:
    """One `lander fly` run.  Build it, then ``await run()``; the summary says how it went."""

    def __init__(
        self,
        mission: MissionConfig,
        parts: FlightParts,
        recorder: Recorder | None = None,
        clock: Clock | None = None,
        record_path: str | None = None,
    ) -> None:
        self.mission = mission
        self.clock = clock or MonotonicClock()
        self.recorder: Recorder = recorder or NullRecorder()
        self.record_path = record_path
        self.vehicle: Vehicle = parts.vehicle
        self.sim: SimHarness | None = parts.sim
        self._open_camera = parts.camera
        self.capture: CameraCapture | None = None
        self.pipeline: LandingPipeline | None = None
        self.stop_requested = asyncio.Event()
        self._detection: _Detection | None = None
        self._detection_ready = asyncio.Event()
        self._lags_s: list[float] = []
        self._latency_s: list[float] = []
        self._processing_s: list[float] = []
        self._send_times_s: list[float] = []
        self._frames = 0
        self._detections = 0
        self._ticks = 0
        # process CPU time, and the recorder's, at the first and the last tick
        self._cpu_first_tick_s: tuple[float, float] | None = None
        self._cpu_last_tick_s = (0.0, 0.0)
        self._disarm_requested_s: float | None = None
        self._in_control = False  # armed by us, or in offboard: a stop must hand over
        self._handed_over_to: str | None = None  # the autopilot mode a stop handed over to
        self._delegated = False  # delegate mode: the precision landing was handed over
        self._params_to_restore: dict[str, float] = {}  # the autopilot's own, while lander's are set
        self.pad_reference = PadReferenceSwitch(self.vehicle)  # delegate mode: GNSS position off on the pad
        self._perception: Perception | None = None

    # ------------------------------------------------------------------ run
    async def run(self) -> FlightSummary:
        loop = asyncio.get_running_loop()
        # Capture, perception and the recorder are threads: a short GIL switch interval keeps the
        # event loop's wake-ups (setpoints, telemetry) prompt while they hold it.
        sys.setswitchinterval(0.001)
        opencv_threads = cv2.getNumThreads()  # OpenCV's own pool: perception.opencv_threads says why
        cv2.setNumThreads(self.mission.perception.opencv_threads)
        for sig in (signal.SIGINT, signal.SIGTERM):
            # not the main thread (tests): no signal handling
            with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                loop.add_signal_handler(sig, self._on_signal, sig)
        try:
            return await self._run()
        finally:
            gc.unfreeze()
            cv2.setNumThreads(opencv_threads)
            for sig in (signal.SIGINT, signal.SIGTERM):
                with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                    loop.remove_signal_handler(sig)

    def _on_signal(self, sig: int) -> None:
        log.warning("signal received: safe stop", signal=signal.Signals(sig).name)
        self.stop_requested.set()

    async def _run(self) -> FlightSummary:
        m = self.mission
        if m.camera.source == "sim" and m.sim is None:
            # a mission that cannot see must not take off: say so before touching the vehicle
            message = "camera.source is 'sim' but the mission has no `sim:` section: set a camera source"
            log.error("camera", message=message)
            return self._summary("camera_error", int(ExitCode.CAMERA), message)
        # Perception first, before any vehicle: on a machine's first run it compiles its kernels
        # (~12 s, holding the GIL much of the time), which must never happen in the air.
        started_s = time.perf_counter()
        self._perception = await asyncio.to_thread(Perception, m)
        took_s = time.perf_counter() - started_s
        if took_s > 1.0:
            log.info("perception ready: its kernels were compiled for this machine", took_s=round(took_s, 1))
        if m.sim is not None and m.camera.source == "sim":
            # The simulated camera's scenery (ground texture, noise bank, roof pyramid) takes ~0.2 s
            # to build, once per process, mostly in numpy's random generator, which holds the GIL:
            # even from a thread it stalled the event loop by 35-110 ms. Build it on the ground.
            from lander.sim.camera import PadRenderer

            await asyncio.to_thread(PadRenderer.for_mission, m, m.sim.seed)
        # A full collection over everything loaded so far (numba, OpenCV, MAVSDK, pydantic) holds
        # the GIL for 35-50 ms here: do it now, on the ground, then freeze those objects out of the
        # collector, so that a full collection in the air (a long flight's allocations would
        # trigger one) scans only what the flight itself made.
        gc.collect()
        gc.freeze()
        if self.stop_requested.is_set():
            return self._summary(
                "interrupted", int(ExitCode.INTERRUPTED), "stopped by a signal before take-off"
            )
        helpers: list[asyncio.Task[None]] = []
        outcome, code, message = "aborted", ExitCode.NOT_LANDED, ""
        try:
            async with asyncio.TaskGroup() as group:
                if self.sim is not None:
                    await self.sim.start()
                    helpers.append(group.create_task(self._guard("simulator", self.sim.run())))
                helpers.append(group.create_task(self._guard("lag monitor", self._monitor_lag())))
                try:
                    outcome, code, message = await self._fly(group, helpers)
                finally:
                    for task in helpers:
                        task.cancel()
        except* VehicleError as eg:
            exc = eg.exceptions[0]
            assert isinstance(exc, VehicleError)
            outcome, message = "vehicle_error", exc.message
            code = ExitCode.LINK_LOST if exc.failure is VehicleFailure.LINK_LOST else ExitCode.VEHICLE
            log.error("vehicle", failure=exc.failure.value, message=exc.message)
            await self._safe_stop("vehicle error")
        except* CameraError as eg:
            outcome, code, message = "camera_error", ExitCode.CAMERA, str(eg.exceptions[0])
            log.error("camera", message=message)
            await self._safe_stop("camera error")
        except* _TaskDied as eg:
            outcome, code, message = "task_died", ExitCode.NOT_LANDED, str(eg.exceptions[0])
            log.error("a task died: safe stop", message=message)
            await self._safe_stop("task died")
        finally:
            await self._teardown()
        return self._summary(outcome, int(code), message)

    async def _guard(self, name: str, coro: Any) -> None:
        """A helper task that ends on its own (or fails) takes the flight to a safe stop."""
        try:
            await coro
        except asyncio.CancelledError:
            raise
        except Exception as exc:
            raise _TaskDied(f"{name} failed: {exc!r}") from exc
        raise _TaskDied(f"{name} stopped unexpectedly")

    async def _fly(
        self, group: asyncio.TaskGroup, helpers: list[asyncio.Task[None]]
    ) -> tuple[str, ExitCode, str]:
        m = self.mission
        vehicle = self.vehicle
        await vehicle.connect(m.connection.ready_timeout_s)
        if self.sim is not None:
            await self.sim.attach(vehicle)
        helpers.append(group.create_task(self._guard("telemetry", vehicle.run_telemetry())))
        # waiting for the autopilot can take a minute (ArduPilot's estimator): a signal ends it
        ready = asyncio.create_task(vehicle.wait_ready(m.connection.ready_timeout_s))
        stop = asyncio.create_task(self.stop_requested.wait())
        done, _ = await asyncio.wait({ready, stop}, return_when=asyncio.FIRST_COMPLETED)
        for task in (ready, stop):
            if task not in done:
                task.cancel()
        if ready not in done:
            return "interrupted", ExitCode.INTERRUPTED, "stopped by a signal before take-off"
        ready.result()  # raises the vehicle's not-ready error
        if m.controller.mode == "delegate":
            # before take-off: a precision landing that cannot work must not be flown to
            await self._set_autopilot_params(m.controller.delegate.autopilot_params)
            params = await vehicle.check_precision_landing()
            advice = lead_advice(
                m.controller.delegate.lead_s, params.target_gain_param, params.target_gain_per_s
            )
            if advice is not None:
                log.warning("delegate lead", advice=advice)
        source = await asyncio.to_thread(self._open_camera)  # off the loop: building one is not free
        self.capture = CameraCapture(
            source,
            (m.camera.intrinsics.height_px, m.camera.intrinsics.width_px),
            self.clock,
            asyncio.get_running_loop(),
        )
        await asyncio.to_thread(self.capture.start)
        helpers.append(group.create_task(self._guard("perception", self._perceive())))
        try:
            await self._take_off()
        except _LinkLost:
            return await self._link_lost()
        except _Interrupted:
            await self._safe_stop("interrupted")
            return "interrupted", ExitCode.INTERRUPTED, "stopped by a signal"
        return await self._control()

    async def _take_off(self) -> None:
        vehicle = self.vehicle
        if self.stop_requested.is_set():
            raise _Interrupted  # before arming: nothing to undo
        tel = vehicle.telemetry()
        in_air = tel is not None and tel.landed_state is LandedState.IN_AIR and tel.armed
        if not in_air:
            await vehicle.arm()
            self._in_control = True
            log.info("armed")
            target_m = self.mission.connection.autopilot_takeoff_altitude_m
            await vehicle.takeoff(target_m)
            log.info("autopilot takeoff", altitude_m=target_m)
            deadline = self.clock.now_s() + _TAKEOFF_TIMEOUT_S
            start_d = tel.position_ned_m[2] if tel is not None else 0.0
            while True:
                if self.stop_requested.is_set():
                    raise _Interrupted
                self._check_link()
                tel = vehicle.telemetry()
                if tel is not None and start_d - tel.position_ned_m[2] >= 0.9 * target_m:
                    break
                if self.clock.now_s() > deadline:
                    raise VehicleError(VehicleFailure.TAKEOFF_FAILED, "takeoff did not reach its altitude")
                await asyncio.sleep(0.05)
        tel = vehicle.telemetry()
        yaw_deg = math.degrees(tel.attitude.yaw_rad) if tel and math.isfinite(tel.attitude.yaw_rad) else 0.0
        await vehicle.start_offboard(Setpoint((0.0, 0.0, 0.0), yaw_deg))
        self._in_control = True
        log.info("offboard started")

    async def _refused_unless_silent(self, exc: VehicleError) -> NoReturn:
        """A command left unanswered because the vehicle fell silent is a lost link, not a refusal:
        wait for the next message; none within the link timeout raises :class:`_LinkLost`."""
        failed_s = self.clock.now_s()
        while True:
            last = self.vehicle.last_message_s()
            if last is not None and last >= failed_s:
                raise exc  # still talking: it did refuse
            self._check_link()
            if last is None and self.clock.now_s() - failed_s > self.mission.connection.link_timeout_s:
                raise _LinkLost
            await asyncio.sleep(0.05)

    def _check_link(self) -> None:
        last = self.vehicle.last_message_s()
        if last is not None and self.clock.now_s() - last > self.mission.connection.link_timeout_s:
            raise _LinkLost

    async def _perceive(self) -> None:
        capture = self.capture
        vehicle = self.vehicle
        assert capture is not None
        assert self._perception is not None  # built before the flight began
        tracker = TrackingPerception(self._perception)
        loop = asyncio.get_running_loop()
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="perception") as pool:
            while True:
                await capture.new_frame.wait()
                capture.new_frame.clear()
                frame = capture.take()
                if frame is None:
                    if capture.health() is CameraHealth.ENDED:
                        log.error("camera ended: no more frames; the state machine will lose the pad")
                        await asyncio.Event().wait()  # nothing more to do; keep the flight going
                    continue
                attitude = vehicle.attitude_at(frame.capture_time_s)
                if attitude is not None and not math.isfinite(attitude.roll_rad):
                    attitude = None
                start = self.clock.now_s()
                result = await loop.run_in_executor(
                    pool, tracker.process, frame.image, frame.capture_time_s, attitude
                )
                end = self.clock.now_s()
                self._frames += 1
                self._detections += result.fix is not None
                self.recorder.frame(frame, result, attitude)
                self._detection = _Detection(
                    frame.sequence, frame.capture_time_s, frame.received_s, start, end, result
                )
                self._detection_ready.set()

    async def _control(self) -> tuple[str, ExitCode, str]:
        m = self.mission
        vehicle = self.vehicle
        assert self.capture is not None
        period = 1.0 / m.connection.setpoint_rate_hz
        self.pipeline = pipeline = LandingPipeline(m, start_time_s=self.clock.now_s())
        self.recorder.run_started(pipeline.start_time_s, "live", m.sim.seed if m.sim else None)
        last_sent_s = self.clock.now_s()
        camera_state = CameraHealth.STARTING
        try:
            while True:
                timeout = max(0.0, last_sent_s + period - self.clock.now_s())
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._detection_ready.wait(), timeout)
                self._detection_ready.clear()
                detection, self._detection = self._detection, None
                if self.stop_requested.is_set():
                    raise _Interrupted
                self._check_link()
                health = self.capture.health()
                if health is not camera_state:
                    level = "info" if health is CameraHealth.OK else "warning"
                    getattr(log, level)("camera", health=health.value)
                    self.recorder.note(self.clock.now_s(), level, f"camera {health.value}")
                    camera_state = health
                tel = vehicle.telemetry()
                if tel is None:
                    continue
                start = self.clock.now_s()
                inputs = TickInputs(start, tel, detection.result if detection else None)
                out = pipeline.step(inputs)
                end = self.clock.now_s()
                self._ticks += 1
                self._cpu_last_tick_s = (time.process_time(), self.recorder.cpu_time_s())
                if self._cpu_first_tick_s is None:
                    self._cpu_first_tick_s = self._cpu_last_tick_s
                sent = await self._act(out.command, out.setpoint, out.landing_target)
                self.pad_reference.follow(out.pad_reference)
                sent_s = self.clock.now_s()
                last_sent_s = sent_s  # the deadline runs from the last tick, sent or not
                if sent is not None:
                    self._send_times_s.append(sent_s)
                if detection is not None and sent is not None:
                    self._latency_s.append(sent_s - detection.frame_received_s)
                    self._processing_s.append(
                        (detection.detect_end_s - detection.detect_start_s) + (end - start)
                    )
                self.recorder.telemetry(tel)
                self.recorder.tick(
                    inputs,
                    out,
                    sent,
                    TickTimings(
                        detection.frame_capture_s if detection else None,
                        detection.frame_received_s if detection else None,
                        detection.detect_start_s if detection else None,
                        detection.detect_end_s if detection else None,
                        start,
                        end,
                        sent_s if sent is not None else None,
                    ),
                    detection.sequence if detection else None,
                )
                view = self.sim.truth_view() if self.sim is not None else None
                if view is not None:
                    self.recorder.truth(start, view)
                if out.transition is not None:
                    tr = out.transition
                    log.info("transition", source=tr.source.value, target=tr.target.value, reason=tr.reason)
                    self.recorder.note(start, "info", f"{tr.source.value} -> {tr.target.value}: {tr.reason}")
                if out.phase in TERMINAL:
                    return await self._finish(out.phase)
        except _LinkLost:
            return await self._link_lost()
        except _Interrupted:
            await self._safe_stop("interrupted")
            return "interrupted", ExitCode.INTERRUPTED, "stopped by a signal"

    async def _act(
        self, command: Command, setpoint: Setpoint | None, target: LandingTarget | None = None
    ) -> Setpoint | None:
        vehicle = self.vehicle
        if vehicle.released or command is Command.RELEASE:
            return None
        if command is Command.DELEGATE:
            if not self._delegated:
                self._delegated = True
                try:
                    await vehicle.start_precision_landing()
                except VehicleError as exc:
                    await self._refused_unless_silent(exc)
            if target is not None:
                await vehicle.send_landing_target(target)
            return None
        if command in (Command.DISARM, Command.FORCE_DISARM):
            now = self.clock.now_s()
            if self._disarm_requested_s is None or now - self._disarm_requested_s > 1.0:
                self._disarm_requested_s = now
                try:
                    if command is Command.FORCE_DISARM:
                        await vehicle.force_disarm()
                    else:
                        await vehicle.disarm()
                    self._in_control = False
                except VehicleError as exc:
                    log.warning("disarm refused; retrying", error=exc.message)
            # until the motors stop, keep pressing gently onto the pad
        if command in (Command.LAND, Command.HOLD):
            return None  # handled when the phase ends (ABORT)
        if setpoint is None:
            return None
        sent = setpoint if await vehicle.send_setpoint(setpoint) else None
        if target is not None:  # delegate mode, before the hand-over: the autopilot's filter settles
            await vehicle.send_landing_target(target)
        return sent

    async def _finish(self, phase: Phase) -> tuple[str, ExitCode, str]:
        assert self.pipeline is not None
        if phase is Phase.RELEASED:
            log.warning("the pilot has control: lander commands nothing more")
            return "released", ExitCode.PILOT, "a pilot took over"
        if phase is Phase.ABORT:
            last = self.pipeline.fsm.history[-1] if self.pipeline.fsm.history else None
            reason = last.reason if last else "aborted"
            await self._safe_stop(reason)
            if not await self._wait_landed():
                return "left_armed", ExitCode.NOT_LANDED, f"{reason}; the vehicle is still armed"
            if last is not None and last.event is Event.DISARM_TIMEOUT:
                # it had touched down; only the disarm took the autopilot's own land
                outcome = self._judged("landed")
                code = ExitCode.LANDED if outcome == "landed" else ExitCode.NOT_LANDED
                return outcome, code, reason
            return self._judged("aborted"), ExitCode.NOT_LANDED, reason
        outcome = self._judged("landed")
        return outcome, ExitCode.LANDED if outcome == "landed" else ExitCode.NOT_LANDED, ""

    def _judged(self, default: str) -> str:
        """With a simulated world, the truth judges the touchdown (never the pipeline)."""
        return default if self.sim is None else self.sim.judged(default)

    async def _wait_landed(self) -> bool:
        """After a hand-over: True once the vehicle is disarmed (or a pilot has it).  Still armed
        on the ground at the end, it is sent a disarm, and the run says so loudly."""
        vehicle = self.vehicle
        if vehicle.released:
            return True
        deadline = self.clock.now_s() + _LANDING_WAIT_S
        while self.clock.now_s() < deadline:
            tel = vehicle.telemetry()
            if tel is not None and not tel.armed:
                log.info("vehicle landed and disarmed")
                return True
            if self.stop_requested.is_set():
                return True  # a signal: the autopilot's land has the vehicle, as asked
            await asyncio.sleep(0.2)
        tel = vehicle.telemetry()
        if tel is not None and tel.landed_state is LandedState.ON_GROUND:
            try:
                await vehicle.disarm()
                log.error("vehicle was left armed on the ground after the hand-over: disarm commanded")
                return False
            except VehicleError as exc:
                log.error("VEHICLE LEFT ARMED ON THE GROUND: disarm refused", error=exc.message)
                return False
        log.error("VEHICLE STILL ARMED after the hand-over; the autopilot has it")
        return False

    async def _link_lost(self) -> tuple[str, ExitCode, str]:
        m = self.mission
        vehicle = self.vehicle
        log.error(
            "link lost: no telemetry; the autopilot's own failsafe has the vehicle",
            timeout_s=m.connection.link_timeout_s,
        )
        # setpoints are not getting through; the autopilot leaves offboard itself
        self._in_control = False
        deadline = self.clock.now_s() + m.connection.link_grace_s
        while self.clock.now_s() < deadline:
            last = vehicle.last_message_s()
            if last is not None and self.clock.now_s() - last < 0.5:
                log.warning("link back: handing over to the autopilot's landing")
                await self._command_abort_action(force=True)
                break
            await asyncio.sleep(0.1)
        return "link_lost", ExitCode.LINK_LOST, "MAVLink link lost"

    async def _command_abort_action(self, force: bool = False) -> None:
        vehicle = self.vehicle
        if vehicle.released:
            return
        try:
            if self.mission.fsm.abort_action is AbortAction.LAND:
                await vehicle.land()
            else:
                await vehicle.hold()
            self._handed_over_to = self.mission.fsm.abort_action.value
        except VehicleError as exc:
            log.error("hand-over refused", error=exc.message)

    async def _safe_stop(self, why: str) -> None:
        """Out of offboard into the autopilot's land or hold, unless the pilot has control."""
        vehicle = self.vehicle
        if vehicle.released or not self._in_control:
            return
        self._in_control = False  # once: the hand-over is not repeated
        log.warning("safe stop", reason=why, action=self.mission.fsm.abort_action.value)
        await self._command_abort_action()

    async def _monitor_lag(self) -> None:
        loop = asyncio.get_running_loop()
        period_s = 1.0 / self.mission.connection.setpoint_rate_hz
        while True:
            start = loop.time()
            await asyncio.sleep(_LAG_PROBE_S)
            lag = max(0.0, loop.time() - start - _LAG_PROBE_S)
            self._lags_s.append(lag)
            if lag > period_s:
                log.warning(
                    "event loop blocked for longer than a control period",
                    lag_ms=round(lag * 1e3, 1),
                    phase=self._phase_name(),
                )

    def _phase_name(self) -> str:
        return "setup" if self.pipeline is None else self.pipeline.fsm.phase.value

    async def _set_autopilot_params(self, wanted: dict[str, float]) -> None:
        if not wanted:
            return
        try:
            self._params_to_restore = await self.vehicle.set_params(wanted)
        except ParamsNotSet as exc:
            self._params_to_restore = exc.previous
            raise
        log.info("autopilot parameters set for the flight", set=wanted, were=self._params_to_restore)

    async def _restore_autopilot_params(self) -> None:
        """What lander set goes back as it was; if the autopilot cannot be told, say what to set."""
        restore, self._params_to_restore = self._params_to_restore, {}
        if not restore:
            return
        try:
            await asyncio.wait_for(self.vehicle.set_params(restore), 5.0 + 5.0 * len(restore))
            log.info("autopilot parameters set back", restored=restore)
        except (VehicleError, TimeoutError) as exc:
            message = exc.message if isinstance(exc, VehicleError) else "no answer"
            log.error("AUTOPILOT PARAMETERS NOT SET BACK: set them by hand", restore=restore, error=message)

    async def _teardown(self) -> None:
        if self.capture is not None:
            await asyncio.to_thread(self.capture.stop)
        # the GNSS position the pad reference took goes back first, with lander's parameters
        self._params_to_restore = {**(await self.pad_reference.close()), **self._params_to_restore}
        await self._restore_autopilot_params()
        await self.vehicle.close()
        if self.sim is not None:
            self.sim.close()

    def _summary(self, outcome: str, code: int, message: str) -> FlightSummary:
        pipeline = self.pipeline
        td_error = ttl = None
        transitions: list[dict[str, Any]] = []
        retries = 0
        if pipeline is not None:
            retries = pipeline.fsm.retries
            transitions = [
                {
                    "time_s": t.time_s - pipeline.start_time_s,
                    "from": t.source.value,
                    "to": t.target.value,
                    "event": t.event.value,
                    "reason": t.reason,
                }
                for t in pipeline.fsm.history
            ]
            touchdown = next((t for t in pipeline.fsm.history if t.target is Phase.TOUCHDOWN), None)
            contact_s = touchdown.time_s if touchdown is not None else None
            truth_contact_s = self.sim.touchdown_clock_s() if self.sim is not None else None
            if truth_contact_s is not None:
                contact_s = truth_contact_s
            if contact_s is not None and pipeline.first_detection_s is not None:
                ttl = contact_s - pipeline.first_detection_s
        td = self.sim.touchdown() if self.sim is not None else None
        rel_speed = None
        if td is not None:
            td_error = td.error_m
            rel_speed = (td.horizontal_speed_mps, td.vertical_speed_mps)
        use = self.sim.camera_use() if self.sim is not None else None
        aids_sent, aid_age_s = self.vehicle.velocity_aid_age_s
        positions_sent, position_age_s = self.vehicle.position_aid_age_s
        tel = self.vehicle.telemetry()
        gaps = np.diff(self._send_times_s) if len(self._send_times_s) > 1 else np.array([])
        rate = None
        if len(self._send_times_s) > 1:
            rate = (len(self._send_times_s) - 1) / (self._send_times_s[-1] - self._send_times_s[0])
        lat95 = _p(self._latency_s, 95)
        proc95 = _p(self._processing_s, 95)
        cpu_per_tick = recorder_per_tick = None
        if self._cpu_first_tick_s is not None and self._ticks > 1:
            (cpu0, rec0), (cpu1, rec1) = self._cpu_first_tick_s, self._cpu_last_tick_s
            cpu_per_tick = (cpu1 - cpu0) / (self._ticks - 1)
            recorder_per_tick = (rec1 - rec0) / (self._ticks - 1)
        return FlightSummary(
            mission=self.mission.name,
            outcome=outcome,
            exit_code=code,
            message=message,
            time_to_land_s=ttl,
            touchdown_error_m=td_error,
            retries=retries,
            ticks=self._ticks,
            frames=self._frames,
            detections=self._detections,
            setpoints_sent=self.vehicle.setpoints_sent,
            setpoint_rate_hz=rate,
            max_setpoint_gap_s=float(gaps.max()) if gaps.size else None,
            loop_lag_max_s=max(self._lags_s, default=0.0),
            loop_lag_p99_s=_p(self._lags_s, 99) or 0.0,
            frame_to_setpoint_p95_s=lat95,
            processing_p95_s=proc95,
            latency_ratio_p95=lat95 / proc95 if lat95 and proc95 else None,
            cpu_per_tick_s=cpu_per_tick,
            recorder_cpu_per_tick_s=recorder_per_tick,
            record_path=self.record_path,
            touchdown_rel_speed_mps=rel_speed,
            camera_estimate_frames=use.estimate_frames if use else None,
            camera_fallbacks=use.fallbacks if use else None,
            camera_fallback_s=use.fallback_s if use else None,
            transitions=transitions,
            handed_over_to=self._handed_over_to,
            final_position_ned_m=tel.position_ned_m if tel is not None else None,
            final_armed=tel.armed if tel is not None else None,
            judged_by_truth=td is not None,
            landing_targets_sent=self.vehicle.landing_targets_sent,
            velocity_aids_sent=aids_sent,
            velocity_aid_age_s=aid_age_s,
            position_aids_sent=positions_sent,
            position_aid_age_s=position_age_s,
            pad_reference_switches=list(self.pad_reference.switches),
        )


class _TaskDied(Exception):
    pass
