"""The lockstep simulator: world, camera, telemetry and the pipeline stepped on simulated time.

Physics runs at ``sim.physics_rate_hz``; the camera captures at its frame rate and its detections
arrive after the configured latency; the pipeline ticks on each arrival (and at least at 20 Hz
when frames stop).  Touchdown is judged physically, from the true states, never from the pipeline.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lander.camera.base import Frame
from lander.config import MissionConfig, SimConfig
from lander.frames import Attitude
from lander.fsm import TERMINAL, Phase, Transition
from lander.perception.frame import FrameResult, Perception, TrackingPerception
from lander.pipeline import LandingPipeline, TickInputs, TickOutput
from lander.record.base import Recorder, TickTimings
from lander.sim.camera import CameraView, PadRenderer, as_delivered
from lander.sim.judge import Touchdown, contact, touchdown_outcome
from lander.sim.quadrotor import Quadrotor, QuadState
from lander.sim.robot import GroundRobot
from lander.telemetry import Command, FlightMode, LandedState, Telemetry

Vec = NDArray[np.float64]

_MIN_TICK_RATE_HZ = 20.0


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


class World:
    """True states of both vehicles, the wind, and the sensors' noise processes."""

    def __init__(self, mission: MissionConfig, sim: SimConfig, seed: int) -> None:
        self.mission = mission
        self.sim = sim
        self.rng = np.random.default_rng(seed)
        start = np.array(sim.uav.start_ned_m, np.float64)
        on_ground = start[2] >= -sim.uav.leg_height_m - 1e-6
        if on_ground:
            start[2] = -sim.uav.leg_height_m
        self.quad = Quadrotor(
            sim.uav, QuadState(start, np.zeros(3), math.radians(sim.uav.start_yaw_deg), on_ground=on_ground)
        )
        self.robot = GroundRobot(sim.ugv)
        self.renderer = PadRenderer.for_mission(mission, seed)
        self.gust = np.zeros(3)
        self.drift = np.zeros(3)
        self.velocity_bias = np.zeros(3)  # the estimator's velocity error (horizontal)
        self.position_error = np.zeros(3)  # what that error left in the position estimate
        self.position_reset = np.zeros(3)  # a jump of the estimate (sim.faults.position_reset_*)
        self.battery = 1.0
        self.flight_mode = FlightMode.OFFBOARD
        self.touchdown: Touchdown | None = None
        self.time_s = 0.0
        self.on_ground_since_s: float | None = 0.0 if on_ground else None

    def wind(self, dt_s: float) -> Vec:
        w = self.sim.wind
        if w.gust_mps > 0.0:
            a = dt_s / w.gust_time_constant_s
            self.gust = self.gust * (1.0 - a) + w.gust_mps * math.sqrt(2.0 * a) * self.rng.standard_normal(3)
            self.gust[2] *= 0.3
        return np.asarray(w.mean_ned_mps) + self.gust

    def _surface_d_m(self, pos: Vec) -> tuple[float, bool]:
        if self.robot.roof_contains(pos[:2]):
            return -self.sim.ugv.roof_height_m, True
        return 0.0, False

    def _estimator_error(self, dt_s: float) -> None:
        t = self.sim.telemetry
        if t.velocity_bias_std_mps > 0.0:
            a = min(dt_s / t.velocity_bias_time_constant_s, 1.0)
            kick = t.velocity_bias_std_mps * math.sqrt(2.0 * a) * self.rng.standard_normal(2)
            self.velocity_bias[:2] = self.velocity_bias[:2] * (1.0 - a) + kick
        leak = min(dt_s / t.position_correction_time_constant_s, 1.0)
        self.position_error = self.position_error + (self.velocity_bias * dt_s - self.position_error * leak)
        faults = self.sim.faults
        reset_at = faults.position_reset_at_s
        if reset_at is not None and self.time_s < reset_at <= self.time_s + dt_s:
            self.position_reset = np.asarray(faults.position_reset_ned_m, np.float64)

    def estimator_velocity_error(self) -> Vec:
        """What the estimate adds to the true velocity (the vehicle flies setpoint minus this)."""
        bias = self.sim.faults.velocity_bias_ned_mps
        out: Vec = self.velocity_bias + np.array([bias[0], bias[1], 0.0])
        return out

    def step(self, dt_s: float, velocity_sp: Vec, yaw_sp_rad: float) -> None:
        q = self.quad.state
        self.robot.step(dt_s)
        self._estimator_error(dt_s)
        # the autopilot's velocity loop closes on its estimate: truly it flies setpoint - bias
        velocity_sp = velocity_sp - self.estimator_velocity_error()
        wind = self.wind(dt_s)
        self.battery = max(0.0, self.battery - self.sim.faults.battery_drain_per_s * dt_s)
        if q.on_ground:
            surface_d, on_roof = self._surface_d_m(q.position_ned_m)
            if q.armed and velocity_sp[2] < -0.2 and self.touchdown is None:
                q.on_ground = False  # lift-off (takeoff from the ground)
                self.quad.reset_integrators()
            else:
                if on_roof:
                    v = self.robot.velocity_ne_mps()
                    q.velocity_ned_mps = np.array([v[0], v[1], 0.0])
                    q.position_ned_m = q.position_ned_m + q.velocity_ned_mps * dt_s
                else:
                    q.velocity_ned_mps = np.zeros(3)
                self.time_s += dt_s
                return
        self.on_ground_since_s = None
        self.quad.step(dt_s, velocity_sp, yaw_sp_rad, wind)
        surface_d, on_roof = self._surface_d_m(q.position_ned_m)
        feet_d = q.position_ned_m[2] + self.sim.uav.leg_height_m
        if feet_d >= surface_d and q.velocity_ned_mps[2] >= 0.0:
            self._contact(surface_d, on_roof)
        self.time_s += dt_s

    def _contact(self, surface_d: float, on_roof: bool) -> None:
        q = self.quad.state
        if self.touchdown is None:
            self.touchdown = contact(self.time_s, self.robot, q.position_ned_m, q.velocity_ned_mps)
        q.position_ned_m[2] = surface_d - self.sim.uav.leg_height_m
        q.on_ground = True
        q.accel_ned_mps2 = np.zeros(3)
        if self.on_ground_since_s is None:
            self.on_ground_since_s = self.time_s

    def land_detected(self) -> bool:
        """The autopilot's land detector: on the ground, for its delay (the one model of it, for
        the lockstep runner and the fake autopilot alike)."""
        since = self.on_ground_since_s
        return since is not None and self.time_s - since >= self.sim.autopilot.land_detect_delay_s

    def telemetry(self, dt_since_last_s: float) -> Telemetry:
        t = self.sim.telemetry
        q = self.quad.state
        self.drift = self.drift + t.drift_mps * math.sqrt(
            max(dt_since_last_s, 0.0)
        ) * self.rng.standard_normal(3)
        self.drift[2] *= 0.5
        pos = (
            q.position_ned_m
            + self.drift
            + self.position_error
            + self.position_reset
            + t.position_noise_m * self.rng.standard_normal(3)
        )
        vel = q.velocity_ned_mps + self.estimator_velocity_error()
        vel = vel + t.velocity_noise_mps * self.rng.standard_normal(3)
        roll, pitch = q.tilt()
        noise = np.radians(t.attitude_noise_deg) * self.rng.standard_normal(3)
        return Telemetry(
            time_s=self.time_s,
            position_ned_m=(float(pos[0]), float(pos[1]), float(pos[2])),
            velocity_ned_mps=(float(vel[0]), float(vel[1]), float(vel[2])),
            attitude=Attitude(roll + noise[0], pitch + noise[1], q.yaw_rad + noise[2]),
            armed=q.armed,
            landed_state=LandedState.ON_GROUND if self.land_detected() else LandedState.IN_AIR,
            flight_mode=self.flight_mode,
            battery_fraction=self.battery,
        )

    def camera_view(self) -> CameraView:
        """What the camera needs of the true world at this instant (a copy: safe to use elsewhere)."""
        q = self.quad.state
        return CameraView(
            position_ned_m=q.position_ned_m.copy(),
            rot_ned_frd=q.rot_ned_frd(),
            velocity_ned_mps=q.velocity_ned_mps.copy(),
            pad_ned_m=self.robot.pad_center_ned_m().copy(),
            pad_heading_rad=self.robot.heading_rad,
            robot_velocity_ne_mps=self.robot.velocity_ne_mps().copy(),
        )

    def render(self) -> NDArray[np.uint8]:
        return render_view(self.renderer, self.sim, self.camera_view(), self.rng)


def render_view(
    renderer: PadRenderer, sim: SimConfig, view: CameraView, rng: np.random.Generator
) -> NDArray[np.uint8]:
    """One camera frame of ``view``, with motion blur from the relative motion during exposure."""
    blur = (0.0, 0.0)
    if sim.camera.motion_blur:
        cam = renderer.camera_pose(view.position_ned_m, view.rot_ned_frd)
        depth = max(float(cam.rot_ned_cam[:, 2] @ (view.pad_ned_m - cam.position_ned_m)), 0.3)
        rv = np.array([*view.robot_velocity_ne_mps, 0.0]) - view.velocity_ned_mps
        rv_cam = cam.rot_ned_cam.T @ rv
        f = float(renderer.k[0, 0])
        blur = (
            f * rv_cam[0] / depth * sim.camera.exposure_s,
            f * rv_cam[1] / depth * sim.camera.exposure_s,
        )
    return renderer.render(
        view.position_ned_m, view.rot_ned_frd, view.pad_ned_m, view.pad_heading_rad, rng, blur
    )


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
    world = World(mission, sim, seed)
    pipeline = LandingPipeline(mission, start_time_s=0.0)

    dt = 1.0 / sim.physics_rate_hz
    frame_period = 1.0 / mission.camera.frame_rate_hz
    telemetry_period = 1.0 / sim.telemetry.rate_hz
    latency = sim.camera.latency_s + sim.faults.extra_latency_s
    faults = sim.faults
    pending: deque[tuple[float, FrameResult, int]] = deque()
    next_frame_s = 0.0
    next_telemetry_s = 0.0
    last_tick_s = -1.0
    telemetry = world.telemetry(0.0)
    last_telemetry_s = 0.0
    velocity_sp = np.zeros(3)
    yaw_sp = world.quad.state.yaw_rad
    command = Command.NONE
    frames = detections = ticks = 0
    aborted_before_touchdown = False
    released = False
    steps = int(math.ceil(sim.timeout_s / dt))
    if recorder is not None:
        recorder.run_started(0.0, "lockstep", seed)

    for _ in range(steps):
        t = world.time_s
        if faults.pilot_takeover_at_s is not None and t >= faults.pilot_takeover_at_s > t - dt:
            world.flight_mode = FlightMode.POSCTL  # a pilot flips the mode switch: lander must let go
        if t >= next_telemetry_s - 1e-9:
            telemetry = world.telemetry(t - last_telemetry_s)
            last_telemetry_s = t
            next_telemetry_s += telemetry_period
            if recorder is not None:
                recorder.telemetry(telemetry)
        if t >= next_frame_s - 1e-9:
            next_frame_s += frame_period
            frozen = faults.camera_freeze_at_s is not None and (
                faults.camera_freeze_at_s <= t < faults.camera_freeze_at_s + faults.camera_freeze_for_s
            )
            if not frozen and world.rng.random() >= faults.frame_drop_prob:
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
            if out.setpoint is not None:
                velocity_sp = np.asarray(out.setpoint.velocity_ned_mps, np.float64)
                yaw_sp = math.radians(out.setpoint.yaw_deg)
            if out.phase is Phase.ABORT and world.touchdown is None:
                aborted_before_touchdown = True
            if out.phase is Phase.RELEASED:
                released = True
        # the autopilot's side of discrete commands
        if (command is Command.DISARM and world.land_detected()) or command is Command.FORCE_DISARM:
            world.quad.state.armed = False
        elif command is Command.LAND:
            world.flight_mode = FlightMode.LAND
            velocity_sp = np.array([0.0, 0.0, world.sim.autopilot.land_speed_mps])
            if world.land_detected():
                world.quad.state.armed = False
        elif command in (Command.HOLD, Command.RELEASE):
            velocity_sp = np.zeros(3)
        world.step(dt, velocity_sp, yaw_sp)
        if pipeline.fsm.phase in TERMINAL and (
            pipeline.fsm.phase is not Phase.ABORT or not world.quad.state.armed or command is Command.HOLD
        ):
            break

    return _judge(seed, world, pipeline, aborted_before_touchdown, released, frames, detections, ticks)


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
    sim = world.sim
    td = world.touchdown
    first = pipeline.first_detection_s
    outcome = "timeout"
    time_to_land = err = speeds = None
    if aborted or released:
        outcome = "aborted"
    elif td is not None:
        speeds = (td.horizontal_speed_mps, td.vertical_speed_mps)
        err = td.error_m
        outcome = touchdown_outcome(sim, td)
        if first is not None:
            time_to_land = td.time_s - first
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
