"""A PX4-like autopilot around the simulated world: flight modes, commands, failsafes.

This is the behaviour the fake vehicle emulates for everything `lander` uses: arming refused until
the estimator is ready, takeoff to ``MIS_TAKEOFF_ALT`` in the takeoff mode, offboard refused unless
setpoints are streaming, offboard loss (0.5 s without a setpoint) → hold, then land, land mode at
``MPC_LAND_SPEED``, auto-disarm ``COM_DISARM_LAND`` after touchdown, and a pilot taking over in
position mode.  No I/O and no clock: time comes in as an argument; the MAVLink wire is in
:mod:`lander.sim.mavlink_vehicle`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from lander.config import MissionConfig, SimConfig
from lander.sim.faults import FaultSchedule
from lander.sim.world import World
from lander.telemetry import FlightMode, LandedState, Telemetry

Vec = NDArray[np.float64]


class Px4Mode(Enum):
    """PX4's (main mode, sub mode) pairs as they travel in HEARTBEAT.custom_mode."""

    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    READY = (4, 1)
    TAKEOFF = (4, 2)
    HOLD = (4, 3)  # AUTO_LOITER
    RTL = (4, 5)
    LAND = (4, 6)
    PRECLAND = (4, 9)  # AUTO_PRECLAND
    OFFBOARD = (6, 0)

    @property
    def custom_mode(self) -> int:
        main, sub = self.value
        return (main << 16) | (sub << 24)

    @classmethod
    def from_main_sub(cls, main: int, sub: int) -> Px4Mode | None:
        wanted = (main, sub if main == 4 else 0)  # only AUTO uses sub modes
        return next((mode for mode in cls if mode.value == wanted), None)

    @property
    def flight_mode(self) -> FlightMode:
        return _FLIGHT_MODE[self]


_FLIGHT_MODE = {
    Px4Mode.MANUAL: FlightMode.MANUAL,
    Px4Mode.ALTCTL: FlightMode.ALTCTL,
    Px4Mode.POSCTL: FlightMode.POSCTL,
    Px4Mode.READY: FlightMode.OTHER,
    Px4Mode.TAKEOFF: FlightMode.TAKEOFF,
    Px4Mode.HOLD: FlightMode.HOLD,
    Px4Mode.RTL: FlightMode.RETURN,
    Px4Mode.LAND: FlightMode.LAND,
    Px4Mode.PRECLAND: FlightMode.OTHER,  # MAVSDK has no name for it
    Px4Mode.OFFBOARD: FlightMode.OFFBOARD,
}


class PreclandStage(Enum):
    """Where the stand-in's precision landing is (PX4's navigator states, reduced)."""

    APPROACH = "approach"  # over or towards a valid target, descending within PLD_HACC_RAD
    SEARCH = "search"  # the target lost: climbed to PLD_SRCH_ALT, waiting for one
    FALLBACK = "fallback"  # searches spent or timed out: a plain landing where it is


class Result(Enum):
    """MAV_RESULT values the fake answers with."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


@dataclass
class AutopilotEvent:
    time_s: float
    text: str


# The PX4 parameters the fake answers to, and the SimAutopilotConfig field each one is.
PX4_PARAMS = {
    "MIS_TAKEOFF_ALT": "takeoff_altitude_m",
    "MPC_LAND_SPEED": "land_speed_mps",
    "MPC_TKO_SPEED": "takeoff_speed_mps",
    "COM_DISARM_LAND": "disarm_after_land_s",
    "COM_OF_LOSS_T": "offboard_loss_timeout_s",
    "MPC_XY_VEL_MAX": "max_speed_mps",
    "MPC_XY_P": "hold_kp_per_s",
    "MPC_XY_TRAJ_P": "precland_kp_per_s",
    "PLD_BTOUT": "precland_target_timeout_s",
    "PLD_HACC_RAD": "precland_acceptance_radius_m",
    "PLD_SRCH_ALT": "precland_search_altitude_m",
    "PLD_SRCH_TOUT": "precland_search_timeout_s",
    "PLD_MAX_SRCH": "precland_max_searches",
}
# PX4 parameters it reports and takes but does not model, at PX4's defaults
# (EKF2_EV_CTRL, EKF2_EV_DELAY, EKF2_EVP_NOISE: which external vision EKF2 fuses, how old it is
# (ms) and its least position noise (m); EKF2_GPS_CTRL: which GNSS parts it fuses, bit 0 the
# position; EKF2_TAU_*: how tightly its output follows its delayed state, s)
UNMODELLED_PX4_PARAMS = {
    "PLD_FAPPR_ALT": 0.1,
    "MPC_JERK_AUTO": 4.0,
    "MPC_LAND_CRWL": 0.3,
    "EKF2_EV_CTRL": 0.0,
    "EKF2_EV_DELAY": 0.0,
    "EKF2_EVP_NOISE": 0.1,
    "EKF2_GPS_CTRL": 7.0,
    "EKF2_TAU_VEL": 0.25,
    "EKF2_TAU_POS": 0.25,
}


class FakePx4:
    """The simulated vehicle as PX4 would fly it.  Step it with :meth:`step` on sim time."""

    def __init__(self, mission: MissionConfig, seed: int | None = None) -> None:
        if mission.sim is None:
            raise ValueError("the fake autopilot needs the mission's `sim:` section")
        self.sim: SimConfig = mission.sim
        self.cfg = mission.sim.autopilot
        self.faults = FaultSchedule(mission.sim.faults)
        self.world = World(mission, mission.sim, self.sim.seed if seed is None else seed, self.faults)
        self.world.flight_mode = FlightMode.HOLD
        q = self.world.quad.state
        q.armed = False
        self.mode = Px4Mode.HOLD if not q.on_ground else Px4Mode.READY
        self.time_s = 0.0
        self.setpoint_ned_mps: Vec = np.zeros(3)
        self.setpoint_yaw_rad = q.yaw_rad
        self.last_setpoint_s: float | None = None
        self.hold_target_ned_m: Vec = q.position_ned_m.copy()
        self.takeoff_target_d_m = 0.0
        self.failsafe_since_s: float | None = None
        self.landed_since_s: float | None = None
        self.events: list[AutopilotEvent] = []
        self.mode_changes: list[tuple[float, Px4Mode, str]] = []
        if not q.on_ground:
            q.armed = True  # a scenario that starts airborne starts armed, holding
        self.telemetry_state: Telemetry = self.world.telemetry(0.0)
        self._last_telemetry_s = 0.0
        # precision landing (a stand-in for PX4's, docs/delegate.md): the last target, in the
        # estimate's frame, and when it came
        self.target_ned_m: Vec | None = None
        self.target_s: float | None = None
        self.landing_targets = 0
        self.precland_stage = PreclandStage.APPROACH
        self.precland_searches = 0
        self.precland_search_since_s = 0.0
        self.precland_descending = False
        self._unmodelled_params = dict(UNMODELLED_PX4_PARAMS)

    # ------------------------------------------------------------------ parameters
    def params(self) -> dict[str, float]:
        """Every parameter it answers to, as PX4 names them."""
        own = {name: float(getattr(self.cfg, field)) for name, field in PX4_PARAMS.items()}
        return {**own, **self._unmodelled_params}

    def set_param(self, name: str, value: float) -> bool:
        """Set one (as a PARAM_SET would); False for a name it does not have or a value it refuses
        (what it models must be positive and finite), which leaves the parameter as it was."""
        if not math.isfinite(value):
            return False
        if name in self._unmodelled_params:
            self._unmodelled_params[name] = float(value)
            return True
        field = PX4_PARAMS.get(name)
        if field is None or value <= 0.0:
            return False
        current = getattr(self.cfg, field)
        self.cfg = self.cfg.model_copy(
            update={field: int(round(value)) if isinstance(current, int) else float(value)}
        )
        return True

    # ------------------------------------------------------------------ queries
    @property
    def armed(self) -> bool:
        return self.world.quad.state.armed

    @property
    def on_ground(self) -> bool:
        """What the land detector says (seconds after contact), not the contact itself."""
        return self.world.land_detected()

    @property
    def estimator_ready(self) -> bool:
        return self.time_s >= self.cfg.estimator_ready_after_s

    @property
    def landed_state(self) -> LandedState:
        """EXTENDED_SYS_STATE's landed state as PX4 reports it: landing in LAND and in PRECLAND's descent."""
        if self.on_ground:
            return LandedState.ON_GROUND
        if self.mode is Px4Mode.TAKEOFF:
            return LandedState.TAKING_OFF
        # PX4 says landing while its setpoint is a landing one: not in precision landing's
        # horizontal approach or search (the real one reported in_air then, measured)
        if self.mode is Px4Mode.LAND or (self.mode is Px4Mode.PRECLAND and self.precland_descending):
            return LandedState.LANDING
        return LandedState.IN_AIR

    def sample_telemetry(self) -> Telemetry:
        """The EKF-like (noisy, drifting) estimate, as the autopilot would publish it."""
        telemetry = self.world.telemetry(self.time_s - self._last_telemetry_s)
        self.telemetry_state = replace(telemetry, landed_state=self.landed_state)
        self._last_telemetry_s = self.time_s
        return self.telemetry_state

    # ------------------------------------------------------------------ commands
    def _log(self, text: str) -> None:
        self.events.append(AutopilotEvent(self.time_s, text))

    def _set_mode(self, mode: Px4Mode, why: str) -> None:
        if mode is not self.mode:
            self.mode = mode
            if mode is Px4Mode.PRECLAND:
                self.precland_stage, self.precland_searches = PreclandStage.APPROACH, 0
            self.world.flight_mode = mode.flight_mode
            self.mode_changes.append((self.time_s, mode, why))
            self._log(f"mode {mode.name}: {why}")
        if mode in (Px4Mode.HOLD, Px4Mode.POSCTL, Px4Mode.LAND):
            self.hold_target_ned_m = self.world.quad.state.position_ned_m.copy()

    def arm(self, arm: bool, force: bool = False) -> Result:
        q = self.world.quad.state
        if arm:
            if q.armed:
                return Result.ACCEPTED
            if not self.estimator_ready and not force:
                self._log("arming denied: estimator not ready")
                return Result.TEMPORARILY_REJECTED
            if self.world.battery < 0.1:
                return Result.DENIED
            q.armed = True
            self.landed_since_s = self.time_s if q.on_ground else None
            self._log("armed")
            return Result.ACCEPTED
        if not self.on_ground and not force:
            self._log("disarm denied: not landed")
            return Result.DENIED
        q.armed = False
        self._log("disarmed")
        return Result.ACCEPTED

    def takeoff(self, altitude_amsl_m: float | None = None) -> Result:
        q = self.world.quad.state
        if not q.armed:
            return Result.DENIED
        height = self.cfg.takeoff_altitude_m
        if altitude_amsl_m is not None and math.isfinite(altitude_amsl_m):
            height = max(altitude_amsl_m - self.cfg.origin_lat_lon_alt[2], 0.5)
        self.takeoff_target_d_m = float(q.position_ned_m[2]) - height
        self._set_mode(Px4Mode.TAKEOFF, f"takeoff to {height:.1f} m")
        return Result.ACCEPTED

    def land(self) -> Result:
        self._set_mode(Px4Mode.LAND, "land command")
        return Result.ACCEPTED

    def request_mode(self, mode: Px4Mode, why: str = "mode command") -> Result:
        if mode is Px4Mode.OFFBOARD:
            if not self._setpoints_streaming():
                self._log("offboard refused: no setpoints streaming")
                return Result.DENIED
            self.failsafe_since_s = None
        if mode is Px4Mode.TAKEOFF:
            return self.takeoff()
        if mode is Px4Mode.LAND:
            return self.land()
        self._set_mode(mode, why)
        return Result.ACCEPTED

    def landing_target(self, position_ned_m: tuple[float, float, float]) -> None:
        """A LANDING_TARGET in the local NED frame (the estimate's): where precision landing aims."""
        target = np.asarray(position_ned_m, np.float64)
        if not np.all(np.isfinite(target)):
            self._log("non-finite landing target ignored")
            return
        self.target_ned_m = target
        self.target_s = self.time_s
        self.landing_targets += 1

    def _target_valid(self) -> bool:
        return self.target_s is not None and self.time_s - self.target_s <= self.cfg.precland_target_timeout_s

    def velocity_setpoint(self, velocity_ned_mps: tuple[float, float, float], yaw_rad: float | None) -> None:
        v = np.asarray(velocity_ned_mps, np.float64)
        if not np.all(np.isfinite(v)):
            self._log("non-finite velocity setpoint ignored")
            return
        self.setpoint_ned_mps = v
        if yaw_rad is not None and math.isfinite(yaw_rad):
            self.setpoint_yaw_rad = yaw_rad
        self.last_setpoint_s = self.time_s

    def _setpoints_streaming(self) -> bool:
        return (
            self.last_setpoint_s is not None
            and self.time_s - self.last_setpoint_s <= self.cfg.offboard_loss_timeout_s
        )

    # ------------------------------------------------------------------ physics
    def step(self, dt_s: float) -> None:
        """Advance the world by one physics step, flying it the way the current mode does."""
        self._faults()
        q = self.world.quad.state
        if self.mode is Px4Mode.OFFBOARD and not self._setpoints_streaming():
            self._set_mode(Px4Mode.HOLD, "offboard setpoints lost (failsafe)")
            self.failsafe_since_s = self.time_s
        if (
            self.failsafe_since_s is not None
            and self.mode is Px4Mode.HOLD
            and self.time_s - self.failsafe_since_s >= self.cfg.failsafe_hold_s
        ):
            self._set_mode(Px4Mode.LAND, "offboard loss failsafe: land")
            self.failsafe_since_s = None
        velocity = self._velocity_command()
        yaw = self.setpoint_yaw_rad if self.mode is Px4Mode.OFFBOARD else q.yaw_rad
        if not q.armed:
            velocity = np.zeros(3)
        self.world.step(dt_s, velocity, yaw)
        self.time_s += dt_s
        self._land_detector()

    def _velocity_command(self) -> Vec:
        q = self.world.quad.state
        pos = q.position_ned_m
        kp = self.cfg.hold_kp_per_s
        if self.mode is Px4Mode.OFFBOARD:
            v = self.setpoint_ned_mps.copy()
        elif self.mode is Px4Mode.TAKEOFF:
            err_d = self.takeoff_target_d_m - float(pos[2])
            v = kp * (self.hold_target_ned_m - pos)
            v[2] = float(np.clip(1.5 * err_d, -self.cfg.takeoff_speed_mps, self.cfg.takeoff_speed_mps))
            if abs(err_d) < 0.1:
                self.hold_target_ned_m = np.array([pos[0], pos[1], self.takeoff_target_d_m])
                self._set_mode(Px4Mode.HOLD, "takeoff complete")
        elif self.mode is Px4Mode.LAND:
            v = kp * (self.hold_target_ned_m - pos)
            v[2] = self.cfg.land_speed_mps
        elif self.mode is Px4Mode.PRECLAND:
            v = self._precland_velocity(pos)
        elif self.mode in (Px4Mode.HOLD, Px4Mode.POSCTL, Px4Mode.ALTCTL, Px4Mode.MANUAL, Px4Mode.RTL):
            v = kp * (self.hold_target_ned_m - pos)
            if q.on_ground:
                v[2] = 0.0
        else:
            v = np.zeros(3)
        speed = float(np.hypot(v[0], v[1]))
        if speed > self.cfg.max_speed_mps:
            v[:2] *= self.cfg.max_speed_mps / speed
        return v

    def _precland_velocity(self, pos: Vec) -> Vec:
        """PX4's precision landing, reduced: over a valid target it descends at the land speed,
        off it (beyond PLD_HACC_RAD) it holds height and moves over.  A target older than PLD_BTOUT
        is lost: it climbs to PLD_SRCH_ALT and waits there PLD_SRCH_TOUT for one (at most
        PLD_MAX_SRCH times), then lands where it is (PX4's fallback)."""
        descend = True
        valid = self._target_valid()
        if valid and self.precland_stage is PreclandStage.SEARCH:
            self.precland_stage = PreclandStage.APPROACH
            self._log("precland: target found again")
        if not valid and self.precland_stage is PreclandStage.APPROACH and self.target_s is not None:
            if self.precland_searches < self.cfg.precland_max_searches:
                self.precland_stage = PreclandStage.SEARCH
                self.precland_searches += 1
                self.precland_search_since_s = self.time_s
                self.hold_target_ned_m = np.array([pos[0], pos[1], -self.cfg.precland_search_altitude_m])
                self._log("precland: target lost, climbing to search")
            else:
                self.precland_stage = PreclandStage.FALLBACK
        if self.precland_stage is PreclandStage.SEARCH:
            if self.time_s - self.precland_search_since_s > self.cfg.precland_search_timeout_s:
                self.precland_stage = PreclandStage.FALLBACK
                self.hold_target_ned_m = pos.copy()
                self._log("precland: search timed out, landing where it is")
            else:
                self.precland_descending = False
                v = self.cfg.precland_kp_per_s * (self.hold_target_ned_m - pos)
                v[2] = float(np.clip(v[2], -self.cfg.takeoff_speed_mps, self.cfg.land_speed_mps))
                return v
        if valid and self.precland_stage is PreclandStage.APPROACH:
            assert self.target_ned_m is not None
            # the target is in the estimate's frame: the vehicle's estimate error carries over
            estimate_error = np.asarray(self.telemetry_state.position_ned_m) - pos
            target_truth = self.target_ned_m - estimate_error
            self.hold_target_ned_m = np.array([target_truth[0], target_truth[1], pos[2]])
            off = float(np.hypot(*(target_truth[:2] - pos[:2])))
            descend = off <= self.cfg.precland_acceptance_radius_m
        self.precland_descending = descend
        v = self.cfg.precland_kp_per_s * (self.hold_target_ned_m - pos)
        v[2] = self.cfg.land_speed_mps if descend else 0.0
        return v

    def _land_detector(self) -> None:
        q = self.world.quad.state
        if self.on_ground and q.armed:
            if self.landed_since_s is None:
                self.landed_since_s = self.time_s
                self._log("landed")
            takeoff_pending = self.mode is Px4Mode.TAKEOFF or (
                self.mode is Px4Mode.OFFBOARD and self.setpoint_ned_mps[2] < -0.2
            )
            if not takeoff_pending and self.time_s - self.landed_since_s >= self.cfg.disarm_after_land_s:
                q.armed = False
                self._log("auto-disarmed after landing")
                if self.mode in (Px4Mode.LAND, Px4Mode.PRECLAND):
                    self._set_mode(Px4Mode.READY, "landed")
        elif not self.on_ground:
            self.landed_since_s = None

    def _faults(self) -> None:
        if self.faults.pilot_takes_over(self.time_s):
            self._set_mode(Px4Mode.POSCTL, "pilot took over (fault)")

    def link_down(self) -> bool:
        return self.faults.link_down(self.time_s)

    # ------------------------------------------------------------------ fault hooks (tests, demos)
    def inject_pilot_takeover(self) -> None:
        """A pilot flips the mode switch to position mode now."""
        self.faults.inject_pilot_takeover()
        self._set_mode(Px4Mode.POSCTL, "pilot took over")

    def inject_link_drop(self, for_s: float) -> None:
        """The radio goes silent both ways for ``for_s`` seconds from now."""
        self.faults.inject_link_drop(self.time_s, for_s)
        self._log(f"link down for {for_s:.1f} s")
