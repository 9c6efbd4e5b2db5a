"""The simulated world: true states of both vehicles, the wind, the estimator's errors, the camera.

One world for both runners: the lockstep simulator steps it through the fake autopilot
(:mod:`lander.sim.autopilot`) on simulated time, and so does the fake PX4 on the wire
(:mod:`lander.sim.mavlink_vehicle`) on real time.  First contact is judged here, from truth
(:mod:`lander.sim.judge`); the land detector's delay is modelled here, once.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lander.config import MissionConfig, SimConfig
from lander.frames import Attitude
from lander.sim.camera import CameraView, PadRenderer
from lander.sim.faults import FaultSchedule
from lander.sim.judge import Contacts, Touchdown, contact
from lander.sim.quadrotor import Quadrotor, QuadState
from lander.sim.robot import GroundRobot
from lander.telemetry import FlightMode, LandedState, Telemetry

Vec = NDArray[np.float64]


class World:
    """True states of both vehicles, the wind, and the sensors' noise processes."""

    def __init__(
        self, mission: MissionConfig, sim: SimConfig, seed: int, faults: FaultSchedule | None = None
    ) -> None:
        self.mission = mission
        self.sim = sim
        self.faults = faults or FaultSchedule(sim.faults)
        self.rng = np.random.default_rng(seed)
        # the receiver's noise draws from its own stream, so it leaves every other draw as it was
        self.gnss_rng = np.random.default_rng((seed, 24))
        self.gnss: tuple[float, tuple[float, float]] | None = None  # the latest fix: time, north/east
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
        self.position_reset = np.zeros(3)  # a jump of the estimate (a scheduled fault)
        self.battery = 1.0
        self.flight_mode = FlightMode.OFFBOARD
        self.contacts = Contacts()
        self.time_s = 0.0
        self.on_ground_since_s: float | None = 0.0 if on_ground else None

    def wind(self, dt_s: float) -> Vec:
        w = self.sim.wind
        if w.gust_mps > 0.0:
            a = dt_s / w.gust_time_constant_s
            self.gust = self.gust * (1.0 - a) + w.gust_mps * math.sqrt(2.0 * a) * self.rng.standard_normal(3)
            self.gust[2] *= 0.3
        mean: Vec = np.asarray(w.mean_ned_mps, dtype=float)
        return mean + self.gust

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
        taken_up = t.velocity_bias_in_position * self.velocity_bias * dt_s
        self.position_error = self.position_error + (taken_up - self.position_error * leak)
        reset = self.faults.position_reset_between(self.time_s, self.time_s + dt_s)
        if reset is not None:
            self.position_reset = reset

    def estimator_velocity_error(self) -> Vec:
        """What the estimate adds to the true velocity (the vehicle flies setpoint minus this)."""
        out: Vec = self.velocity_bias + self.faults.velocity_bias_ned_mps()
        return out

    def step(self, dt_s: float, velocity_sp: Vec, yaw_sp_rad: float) -> None:
        q = self.quad.state
        self.robot.step(dt_s)
        self._estimator_error(dt_s)
        # the autopilot's velocity loop closes on its estimate: truly it flies setpoint - bias
        velocity_sp = velocity_sp - self.estimator_velocity_error()
        wind = self.wind(dt_s)
        self.battery = max(0.0, self.battery - self.faults.battery_drain(dt_s))
        if q.on_ground:
            surface_d, on_roof = self._surface_d_m(q.position_ned_m)
            if q.armed and velocity_sp[2] < -0.2:
                # lift-off: a takeoff, or a climb away after touching down (PX4's precision landing
                # searching for a lost target, lander lost low): the judge's Contacts see it leave
                q.on_ground = False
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
        else:
            self.contacts.clearance(float(surface_d - feet_d))
        self.time_s += dt_s

    def _contact(self, surface_d: float, on_roof: bool) -> None:
        q = self.quad.state
        if self.contacts.touchdown is None:
            self.contacts.touched(contact(self.time_s, self.robot, q.position_ned_m, q.velocity_ned_mps))
        q.position_ned_m[2] = surface_d - self.sim.uav.leg_height_m
        q.on_ground = True
        q.accel_ned_mps2 = np.zeros(3)
        if self.on_ground_since_s is None:
            self.on_ground_since_s = self.time_s

    @property
    def touchdown(self) -> Touchdown | None:
        """The contact the vehicle is on (None: never touched, or flying again since)."""
        return self.contacts.touchdown

    def _resting_after_landing_s(self) -> float | None:
        """How long the vehicle has rested since it landed (None: flying, or not yet taken off)."""
        since = self.on_ground_since_s
        if self.contacts.touchdown is None or not self.quad.state.on_ground or since is None:
            return None
        return self.time_s - since

    def land_detected(self) -> bool:
        """The autopilot's land detector: on the ground, for its delay (the one model of it, for
        the lockstep runner and the fake autopilot alike)."""
        since = self.on_ground_since_s
        return since is not None and self.time_s - since >= self.sim.autopilot.land_detect_delay_s

    def gnss_velocity(self) -> tuple[float, tuple[float, float]]:
        """The receiver's latest velocity fix (when, north/east m/s): the truth plus its noise, a new
        one each 1 / sim.telemetry.gnss_rate_hz."""
        t = self.sim.telemetry
        if self.gnss is None or self.time_s - self.gnss[0] >= 1.0 / t.gnss_rate_hz - 1e-9:
            truth = self.quad.state.velocity_ned_mps[:2]
            v = truth + t.gnss_velocity_noise_mps * self.gnss_rng.standard_normal(2)
            self.gnss = (self.time_s, (float(v[0]), float(v[1])))
        return self.gnss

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
        resting_s = self._resting_after_landing_s()
        if resting_s is not None:
            # the estimator recovering from the impact (config: SimTelemetryConfig)
            vel[2] += min(t.contact_velocity_error_growth_mps2 * resting_s, t.contact_velocity_error_max_mps)
            pos[2] += t.contact_position_sink_mps * resting_s
        roll, pitch = q.tilt()
        noise = np.radians(t.attitude_noise_deg) * self.rng.standard_normal(3)
        gnss = self.gnss_velocity()
        return Telemetry(
            time_s=self.time_s,
            position_ned_m=(float(pos[0]), float(pos[1]), float(pos[2])),
            velocity_ned_mps=(float(vel[0]), float(vel[1]), float(vel[2])),
            attitude=Attitude(roll + noise[0], pitch + noise[1], q.yaw_rad + noise[2]),
            armed=q.armed,
            landed_state=LandedState.ON_GROUND if self.land_detected() else LandedState.IN_AIR,
            flight_mode=self.flight_mode,
            battery_fraction=self.battery,
            gnss_velocity_ne_mps=gnss[1],
            gnss_time_s=gnss[0],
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
