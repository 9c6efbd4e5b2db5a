"""A virtual robot and camera around a real autopilot (PX4 SITL, ArduPilot SITL, or our fake alone).

The robot drives its configured path on the app's clock; the camera is rendered from where the
vehicle truly is: the simulator's truth (PX4 SIH's HIL_STATE_QUATERNION, ArduPilot SITL's
SIM_STATE), about the origin the vehicle adapter latched from its first sample on the ground, with
the body centre a leg height above that ground.  When truth is older than ``_TRUTH_MAX_AGE_S`` the
camera falls back to the autopilot's estimate (which can be half a metre off, as no real camera
would see): each fall-back is logged with its length and counted in the summary.

Each contact of the feet with the roof or the ground, and each climb away from one, is judged here
from the truth, by the same rule as in the lockstep simulator (:mod:`lander.sim.judge`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import structlog

from lander.clock import Clock
from lander.config import MissionConfig
from lander.frames import rot_from_rpy
from lander.sim.camera import CameraView
from lander.sim.judge import Contacts, Touchdown, contact
from lander.sim.robot import GroundRobot
from lander.telemetry import Telemetry
from lander.vehicle.base import VehicleTruth

log = structlog.get_logger("lander.sim")

_TRUTH_MAX_AGE_S = 0.5
_CONTACT_TOLERANCE_M = 0.03  # feet this close to the surface count as touching (truth is 50-60 Hz)
_AIRBORNE_M = 0.5  # contact counts only after the vehicle has been this high


@dataclass
class TruthUse:
    """How the camera was rendered: frames from truth, from the estimate, and the fall-backs."""

    truth_frames: int = 0
    estimate_frames: int = 0
    fallbacks: int = 0
    fallback_s: float = 0.0


class ExternalWorld:
    def __init__(
        self,
        mission: MissionConfig,
        clock: Clock,
        telemetry: Callable[[], Telemetry | None],
        truth: Callable[[], VehicleTruth | None],
    ) -> None:
        assert mission.sim is not None
        self._sim = mission.sim
        self._robot = GroundRobot(mission.sim.ugv)
        self._clock = clock
        self._telemetry = telemetry
        self._truth = truth
        self._t0_s = clock.now_s()
        self._lock = threading.Lock()
        self._leg_m = mission.sim.uav.leg_height_m
        self.use = TruthUse()
        self._fallback_since_s: float | None = None
        self._airborne = False
        self.contacts = Contacts()
        self.touchdown_clock_s: float | None = None  # when, on the app's clock
        self.last_view: CameraView | None = None  # the latest view rendered from truth (recorded)
        self._ground_shift_d_m: float | None = None
        self._previous_velocity: np.ndarray | None = None  # of the last truth sample judged

    @property
    def touchdown(self) -> Touchdown | None:
        """The contact the vehicle is on (None: never touched, or flying again since)."""
        return self.contacts.touchdown

    def time_s(self) -> float:
        return self._clock.now_s() - self._t0_s

    def _advance(self) -> None:
        now = self.time_s()
        dt = now - self._robot.time_s
        while dt > 1e-6:
            step = min(dt, 0.02)
            self._robot.step(step)
            dt -= step

    def _ground_shift(self, first_d_m: float) -> float:
        """Where the ground is: a vehicle that sits disarmed at the first truth sample rests on
        it, its body centre a leg above (PX4 SIH's local frame puts the resting body at 0); one
        already flying leaves the estimate's frame as it is."""
        tel = self._telemetry()
        if tel is not None and not tel.armed:
            return first_d_m + self._leg_m
        return 0.0

    def _judge_contact(self, position_ned_m: np.ndarray, velocity_ned_mps: np.ndarray) -> None:
        surface_d = -self._sim.ugv.roof_height_m if self._robot.roof_contains(position_ned_m[:2]) else 0.0
        feet_d = float(position_ned_m[2]) + self._leg_m
        if feet_d < surface_d - _AIRBORNE_M:
            self._airborne = True
        previous, self._previous_velocity = self._previous_velocity, velocity_ned_mps.copy()
        if not self._airborne:
            return
        if feet_d < surface_d - _CONTACT_TOLERANCE_M:
            if self.contacts.clearance(surface_d - feet_d):
                self.touchdown_clock_s = None
                log.warning("lifted off again after contact (truth): that contact was no landing")
            return
        if self.contacts.touchdown is None:
            # Truth is sampled (30-60 Hz): at 1.2 m/s the last sample above the surface can be 4 cm
            # up and the first one below it already stopped by the simulator's ground, which knows
            # no robot under it.  Then the velocity it met the surface with is the one before.
            if previous is not None and velocity_ned_mps[2] < 0.5 * previous[2]:
                velocity_ned_mps = previous
            td = contact(self._robot.time_s, self._robot, position_ned_m, velocity_ned_mps)
            self.contacts.touched(td)
            self.touchdown_clock_s = self._clock.now_s()
            log.info(
                "contact (truth)",
                error_m=round(td.error_m, 3),
                on_roof=td.on_roof,
                vertical_speed_mps=round(td.vertical_speed_mps, 2),
                horizontal_speed_mps=round(td.horizontal_speed_mps, 2),
            )

    def _fell_back(self, now_s: float, falling_back: bool) -> None:
        if falling_back and self._fallback_since_s is None:
            self._fallback_since_s = now_s
            self.use.fallbacks += 1
            log.warning("camera renders from the autopilot's estimate: no fresh simulator truth")
        elif not falling_back and self._fallback_since_s is not None:
            took_s = now_s - self._fallback_since_s
            self.use.fallback_s += took_s
            self._fallback_since_s = None
            log.info("camera renders from the simulator's truth again", fallback_s=round(took_s, 2))

    def close(self) -> None:
        """End an open fall-back, so its length counts."""
        self._fell_back(self._clock.now_s(), False)

    def camera_view(self) -> CameraView:
        with self._lock:
            self._advance()
            pad = self._robot.pad_center_ned_m().copy()
            heading = self._robot.heading_rad
            robot_v = self._robot.velocity_ne_mps().copy()
            truth = self._truth()
            now = self._clock.now_s()
            fresh = truth is not None and now - truth.received_s < _TRUTH_MAX_AGE_S
            self._fell_back(now, not fresh)
            if truth is not None and fresh:
                self.use.truth_frames += 1
                position = np.asarray(truth.position_ned_m, np.float64)
                if self._ground_shift_d_m is None:
                    self._ground_shift_d_m = self._ground_shift(float(position[2]))
                position[2] -= self._ground_shift_d_m
                velocity = np.asarray(truth.velocity_ned_mps, np.float64)
                self._judge_contact(position, velocity)
                view = CameraView(
                    position, np.asarray(truth.rot_ned_frd, np.float64), velocity, pad, heading, robot_v
                )
                self.last_view = view
                return view
        tel = self._telemetry()
        if tel is None:
            raise RuntimeError("no vehicle state to render the camera from yet")
        self.use.estimate_frames += 1
        a = tel.attitude
        return CameraView(
            np.asarray(tel.position_ned_m, np.float64),
            rot_from_rpy(a.roll_rad, a.pitch_rad, a.yaw_rad),
            np.asarray(tel.velocity_ned_mps, np.float64),
            pad,
            heading,
            robot_v,
        )
