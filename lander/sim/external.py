"""A virtual robot and camera around a real autopilot (PX4 SITL, or our fake run standalone).

The robot drives its configured path on the app's clock; the camera is rendered from where the
vehicle truly is: the simulator's truth when the autopilot offers it (PX4 SIH's
HIL_STATE_QUATERNION), else its estimate, which can be half a metre off — then the camera sees an
offset pad, as a real camera on a drifting EKF would not.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from lander.clock import Clock
from lander.config import MissionConfig
from lander.frames import rot_from_rpy
from lander.sim.camera import CameraView
from lander.sim.robot import GroundRobot
from lander.telemetry import Telemetry
from lander.vehicle.base import VehicleTruth


class ExternalWorld:
    def __init__(
        self,
        mission: MissionConfig,
        clock: Clock,
        telemetry: Callable[[], Telemetry | None],
        truth: Callable[[], VehicleTruth | None],
    ) -> None:
        assert mission.sim is not None
        self._robot = GroundRobot(mission.sim.ugv)
        self._clock = clock
        self._telemetry = telemetry
        self._truth = truth
        self._t0_s = clock.now_s()
        self._lock = threading.Lock()
        self.used_truth = 0
        self.used_estimate = 0

    def time_s(self) -> float:
        return self._clock.now_s() - self._t0_s

    def _advance(self) -> None:
        now = self.time_s()
        dt = now - self._robot.time_s
        while dt > 1e-6:
            step = min(dt, 0.02)
            self._robot.step(step)
            dt -= step

    def camera_view(self) -> CameraView:
        with self._lock:
            self._advance()
            pad = self._robot.pad_center_ned_m().copy()
            heading = self._robot.heading_rad
            robot_v = self._robot.velocity_ne_mps().copy()
        truth = self._truth()
        if truth is not None and self._clock.now_s() - truth.received_s < 0.5:
            self.used_truth += 1
            return CameraView(
                np.asarray(truth.position_ned_m, np.float64),
                np.asarray(truth.rot_ned_frd, np.float64),
                np.asarray(truth.velocity_ned_mps, np.float64),
                pad,
                heading,
                robot_v,
            )
        tel = self._telemetry()
        if tel is None:
            raise RuntimeError("no vehicle state to render the camera from yet")
        self.used_estimate += 1
        a = tel.attitude
        return CameraView(
            np.asarray(tel.position_ned_m, np.float64),
            rot_from_rpy(a.roll_rad, a.pitch_rad, a.yaw_rad),
            np.asarray(tel.velocity_ned_mps, np.float64),
            pad,
            heading,
            robot_v,
        )
