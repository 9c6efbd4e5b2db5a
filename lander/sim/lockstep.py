"""The lockstep simulator: the fake autopilot, its world, the camera and the pipeline on simulated time.

Physics runs at ``sim.physics_rate_hz``; the camera captures at its frame rate and its detections
arrive after the configured latency; the pipeline ticks on each arrival (and at least at 20 Hz
when frames stop).  The pipeline's setpoints and commands go to the same fake autopilot
(:class:`lander.sim.autopilot.FakePx4`) that `lander fly` talks MAVLink to, here without the wire,
and it reads the same fault schedule.  Touchdown is judged physically, from the true states,
never from the pipeline.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from lander.camera.base import Frame
from lander.config import MissionConfig
from lander.fsm import TERMINAL, Phase, Transition
from lander.perception.frame import FrameResult, Perception, TrackingPerception
from lander.pipeline import LandingPipeline, TickInputs, TickOutput
from lander.record.base import Recorder, TickTimings
from lander.sim.autopilot import FakePx4, Px4Mode
from lander.sim.camera import as_delivered
from lander.sim.world import World
from lander.telemetry import Command

_MIN_TICK_RATE_HZ = 20.0
_DISARM_RETRY_S = 1.0  # as `lander fly` repeats a refused disarm


@dataclass
class RunResult:
    seed: int
    outcome: str  # landed | missed | crashed | aborted | timeout
    time_to_land_s: float | None
    touchdown_error_m: float | None
    touchdown_rel_speed_mps: tuple[float, float] | None
    retries: int
    sim_time_s: float
    ticks: int
    frames: int
    detections: int
    first_detection_s: float | None
    transitions: list[Transition] = field(default_factory=list)
    final_phase: Phase = Phase.TAKEOFF
    # the fake autopilot's mode changes: (sim time, mode, why), e.g. its land after an abort
    autopilot_modes: list[tuple[float, str, str]] = field(default_factory=list)
    disarmed: bool = False

    def as_json(self) -> dict[str, object]:
        return {
            "seed": self.seed,
            "outcome": self.outcome,
            "time_to_land_s": self.time_to_land_s,
            "touchdown_error_m": self.touchdown_error_m,
            "touchdown_rel_speed_mps": list(self.touchdown_rel_speed_mps)
            if self.touchdown_rel_speed_mps
            else None,
            "retries": self.retries,
        }


TickHook = Callable[[TickInputs, TickOutput, World], None]


def run_landing(
    mission: MissionConfig,
    seed: int | None = None,
    on_tick: TickHook | None = None,
    recorder: Recorder | None = None,
) -> RunResult:
    """Fly one landing in lockstep and judge it.  Deterministic for a given mission and seed.

    With a ``recorder``, every frame, tick, telemetry sample and the truth go to it, stamped
    with simulated time (the recorder is told the run started at 0 s).
    """
    if mission.sim is None:
        raise ValueError("the mission has no `sim:` section")
    sim = mission.sim
    if sim.faults.link_drop_at_s is not None:
        # no wire here to go silent: say so rather than fly as if it had
        raise ValueError(
            "sim.faults.link_drop_at_s needs a MAVLink link: fly it with `lander fly` (the fake "
            "autopilot), not in the lockstep simulator"
        )
    seed = sim.seed if seed is None else seed
    perception = Perception(mission)
    tracker = TrackingPerception(perception)
    autopilot = FakePx4(mission, seed)
    if mission.controller.mode == "delegate":
        # what `lander fly` sets over MAVLink before take-off, set on the same model directly
        for name, value in mission.controller.delegate.autopilot_params.items():
            if not autopilot.set_param(name, value):
                raise ValueError(
                    f"controller.delegate.autopilot_params: the fake PX4 does not take {name} = {value:g}"
                )
    world = autopilot.world
    faults = autopilot.faults
    pipeline = LandingPipeline(mission, start_time_s=0.0)
    # lander's flight begins in offboard, armed (an airborne start) or about to climb
    yaw_rad = world.quad.state.yaw_rad
    autopilot.velocity_setpoint((0.0, 0.0, 0.0), yaw_rad)
    autopilot.arm(True, force=True)
    autopilot.request_mode(Px4Mode.OFFBOARD, "lockstep start")

    dt = 1.0 / sim.physics_rate_hz
    frame_period = 1.0 / mission.camera.frame_rate_hz
    telemetry_period = 1.0 / sim.telemetry.rate_hz
    latency = sim.camera.latency_s + faults.extra_latency_s
    pending: deque[tuple[float, FrameResult, int]] = deque()
    next_frame_s = 0.0
    next_telemetry_s = 0.0
    last_tick_s = -1.0
    telemetry = autopilot.sample_telemetry()
    command = Command.NONE
    landing_commanded = False
    next_disarm_s = 0.0
    frames = detections = ticks = 0
    aborted_before_touchdown = False
    released = False
    steps = int(math.ceil(sim.timeout_s / dt))
    if recorder is not None:
        recorder.run_started(0.0, "lockstep", seed)

    for _ in range(steps):
        t = autopilot.time_s
        if t >= next_telemetry_s - 1e-9:
            telemetry = autopilot.sample_telemetry()
            next_telemetry_s += telemetry_period
            if recorder is not None:
                recorder.telemetry(telemetry)
        if t >= next_frame_s - 1e-9:
            next_frame_s += frame_period
            if not faults.camera_frozen(t) and not faults.frame_dropped(world.rng):
                image, jpeg = as_delivered(world.render(), mission)
                result = tracker.process(image, t, telemetry.attitude)
                frames += 1
                detections += result.fix is not None
                pending.append((t + latency, result, frames))
                if recorder is not None:
                    recorder.frame(Frame(image, t, t + latency, frames, jpeg), result, telemetry.attitude)
        frame = None
        frame_sequence = None
        if pending and pending[0][0] <= t + 1e-9:
            _, frame, frame_sequence = pending.popleft()
        if frame is not None or t - last_tick_s >= 1.0 / _MIN_TICK_RATE_HZ - 1e-9:
            inputs = TickInputs(t, telemetry, frame)
            out = pipeline.step(inputs)
            ticks += 1
            last_tick_s = t
            if recorder is not None:
                timings = TickTimings(
                    frame.capture_time_s if frame else None, t if frame else None, None, None, t, t, t
                )
                recorder.tick(inputs, out, out.setpoint, timings, frame_sequence)
                recorder.truth(t, world.camera_view())
            if on_tick is not None:
                on_tick(inputs, out, world)
            command = out.command
            if out.landing_target is not None and not released:
                autopilot.landing_target(out.landing_target.position_ned_m)  # PX4's frame: local NED
            if out.setpoint is not None and command is not Command.RELEASE:
                yaw_rad = math.radians(out.setpoint.yaw_deg)
                autopilot.velocity_setpoint(out.setpoint.velocity_ned_mps, yaw_rad)
            if out.phase is Phase.ABORT and world.touchdown is None:
                aborted_before_touchdown = True
            if out.phase is Phase.RELEASED:
                released = True
        # what `lander fly` asks of the autopilot over MAVLink, asked of the same model directly
        if command in (Command.DISARM, Command.FORCE_DISARM):
            if autopilot.armed and t >= next_disarm_s:
                next_disarm_s = t + _DISARM_RETRY_S  # refused until its land detector says landed
                autopilot.arm(False, force=command is Command.FORCE_DISARM)
        elif command is Command.LAND and not landing_commanded:
            landing_commanded = True
            autopilot.land()
        elif command is Command.DELEGATE and autopilot.mode is Px4Mode.OFFBOARD:
            autopilot.request_mode(Px4Mode.PRECLAND, "precision land command")
        elif command is Command.HOLD and autopilot.mode is not Px4Mode.HOLD:
            autopilot.request_mode(Px4Mode.HOLD, "hold command")
        autopilot.step(dt)
        if pipeline.fsm.phase in TERMINAL and (
            pipeline.fsm.phase is not Phase.ABORT or not autopilot.armed or command is Command.HOLD
        ):
            break

    run = _judge(seed, world, pipeline, aborted_before_touchdown, released, frames, detections, ticks)
    run.autopilot_modes = [(t, mode.name, why) for t, mode, why in autopilot.mode_changes]
    run.disarmed = not autopilot.armed
    return run


def _judge(
    seed: int,
    world: World,
    pipeline: LandingPipeline,
    aborted: bool,
    released: bool,
    frames: int,
    detections: int,
    ticks: int,
) -> RunResult:
    contacts = world.contacts
    td = contacts.judged
    first = pipeline.first_detection_s
    outcome = "timeout"
    time_to_land = err = speeds = None
    judged = contacts.outcome(world.sim)
    # a contact decides, unless lander aborted (or was released) before the one it stays on; a
    # flight that flew off its contact and never came down again is judged by that contact
    if judged is not None and (contacts.left is not None or not (aborted or released)):
        assert td is not None
        speeds = (td.horizontal_speed_mps, td.vertical_speed_mps)
        err = td.error_m
        outcome = judged
        if first is not None and contacts.touchdown is not None:
            time_to_land = td.time_s - first
    elif aborted or released:
        outcome = "aborted"
    return RunResult(
        seed=seed,
        outcome=outcome,
        time_to_land_s=time_to_land,
        touchdown_error_m=err,
        touchdown_rel_speed_mps=speeds,
        retries=pipeline.fsm.retries,
        sim_time_s=world.time_s,
        ticks=ticks,
        frames=frames,
        detections=detections,
        first_detection_s=first,
        transitions=list(pipeline.fsm.history),
        final_phase=pipeline.fsm.phase,
    )
