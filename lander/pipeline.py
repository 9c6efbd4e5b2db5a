"""The pure landing pipeline: one tick from (perception result, telemetry, time) to a setpoint.

No I/O and no clock: the same inputs give the same outputs, bit for bit.  The live app, the
lockstep simulator and replay all drive this one class.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lander.config import AbortAction, MissionConfig, MotionModel
from lander.control import make_controller
from lander.control.base import Controller, ControlOutput, PhaseTargets, TargetKind, VehicleState
from lander.control.contact import ContactDetector, OnTheRoof
from lander.control.delegate import (
    OffsetTrim,
    PadReference,
    UnbrokenRun,
    landing_target,
    position_aid,
    velocity_aid,
)
from lander.control.landing import (
    DescentGate,
    along_track_accel_mps2,
    descent_speed_mps,
    final_descent_speed_mps,
    final_descent_time_s,
    predicted_miss_m,
    predicted_touchdown_speed_mps,
    relative_lead_m,
)
from lander.control.pid import clamp
from lander.control.search import SearchFollower, footprint_m, pattern_points, pursuit_sweep_offset_m
from lander.control.view import LeanModel, ViewLimit, lean_of, wide_axis_heading_deg, wide_axis_yaw_deg
from lander.estimation.dead_reckoning import DeadReckoning
from lander.estimation.ground_velocity import GroundVelocityWindow
from lander.estimation.target import PositionHistory, TargetEstimate, TargetFilter, UpdateResult
from lander.estimation.velocity_error import make_velocity_error_observer
from lander.frames import rot_from_rpy, wrap_angle_deg
from lander.fsm import AIRBORNE, Event, Guards, Observations, Phase, StateMachine, Transition
from lander.perception.frame import FrameResult
from lander.telemetry import Command, FlightMode, LandedState, LandingTarget, Setpoint, TargetFrame, Telemetry

Vec = NDArray[np.float64]

# Delegate mode, fed before the hand-over: a gap in the targets longer than ArduPilot's
# EKF_INIT_SENSOR_MIN_UPDATE_MS (500 ms) starts its filter's 2 s settling again, so it starts ours.
FEED_BREAK_S = 0.5


@dataclass(frozen=True, slots=True)
class TickInputs:
    time_s: float
    telemetry: Telemetry
    frame: FrameResult | None = None  # a new perception result since the last tick, if any


@dataclass(frozen=True, slots=True)
class TickRecord:
    """Everything the tick computed, for the recorder and for replay."""

    time_s: float
    phase: Phase
    observations: Observations | None
    estimate: TargetEstimate | None
    update: UpdateResult | None
    control: ControlOutput | None
    height_over_pad_m: float | None
    horizontal_error_m: float | None
    predicted_miss_m: float | None
    search_target_ne_m: tuple[float, float] | None = None  # the search pattern's current point
    descent_gate: DescentGate | None = None  # why the descent law chose its vertical speed
    dead_reckoned_ned_m: tuple[float, float, float] | None = None  # the position the pad is placed from
    # the autopilot's observed velocity error: out of the pad's frame, into every setpoint
    velocity_error_ne_mps: tuple[float, float] | None = None
    # delegate mode: what the offset trim adds to the target (controller.delegate.trim_rate_per_s)
    delegate_trim_ne_m: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class TickOutput:
    time_s: float
    setpoint: Setpoint | None
    command: Command
    phase: Phase
    transition: Transition | None
    record: TickRecord
    landing_target: LandingTarget | None = None  # delegate mode: the message to send this tick
    # delegate mode: the autopilot's estimator navigates on the pad, GNSS position off
    # (controller.delegate.pad_reference_after_s)
    pad_reference: bool = False


def _finite(values: tuple[float, ...]) -> bool:
    return all(math.isfinite(v) for v in values)


class LandingPipeline:
    """Estimator, controller and state machine, stepped once per tick."""

    def __init__(self, mission: MissionConfig, start_time_s: float = 0.0) -> None:
        self.mission = mission
        self.filter = TargetFilter(mission.estimator)
        self.history = PositionHistory()  # dead-reckoned positions: the pad's frame
        self.dead_reckoning = DeadReckoning()
        self.velocity_error = make_velocity_error_observer(mission.estimator.autopilot_velocity_error)
        self.controller: Controller = make_controller(mission.controller)
        g = mission.fsm.guards
        self.contact = ContactDetector(g)
        self.roof = OnTheRoof(g.lift_off_m, g.resting_max_sink_mps, g.resting_window_s)
        self.fsm = StateMachine(Guards(mission.fsm, mission.controller), entered_s=start_time_s)
        self.start_time_s = start_time_s
        self.last_time_s: float | None = None
        self.home_ned_m: Vec | None = None
        self.hold_d_m: float | None = None
        self.climb_target_d_m: float | None = None
        self.yaw_sp_deg: float | None = None
        self.last_fix_capture_s: float | None = None
        self.last_fix_ned_m: Vec | None = None  # the last accepted fix, placed in the dead-reckoned frame
        self.first_detection_s: float | None = None
        self.seen_offboard = False
        self.delegated = False  # delegate mode: handed over; the autopilot's modes are ours from then on
        self.search: SearchFollower | None = None  # the pattern, from entering SEARCH
        self.lean = LeanModel()  # this airframe's lean against its speed: where the camera looks
        self._wide_axis_offset_deg = wide_axis_heading_deg(mission.camera)
        self.lean_ne: tuple[float, float] | None = None  # the lean now (view features only)
        self.search_target_ne_m: tuple[float, float] | None = None
        self.descent_gate: DescentGate | None = None
        self.pad_standing = False  # this tick's verdict of the stationary model (fsm.Guards.pad_standing)
        # delegate mode: the pad's size for the target's angular size, the frame asked for
        self.pad_radius_m = max(
            math.hypot(*mk.center_xy_m) + mk.side_m / math.sqrt(2.0) for mk in mission.pad.markers
        )
        frame = mission.controller.delegate.frame
        self.trim = OffsetTrim(
            mission.controller.delegate.trim_rate_per_s, mission.controller.delegate.trim_max_m
        )
        self.target_frame = None if frame == "auto" else TargetFrame(frame)
        self.ground_velocity = GroundVelocityWindow(mission.controller.delegate.velocity_aid_window_s)
        # delegate mode: how long targets have gone out (feed_before_hand_over_s)
        self.fed = UnbrokenRun(FEED_BREAK_S)
        # the position aid: the last accepted fix's offset (capture time, pad minus vehicle, NED),
        # the frame it is sent in (pinned at the first), and whether the pad is the reference
        self.last_fix_offset: tuple[float, Vec] | None = None
        self.aid_anchor_ned_m: Vec | None = None
        d = mission.controller.delegate
        self.pad_reference = PadReference(
            d.pad_reference_after_s, d.pad_reference_release_height_m, FEED_BREAK_S
        )

    def _fix_age_s(self, now_s: float) -> float | None:
        return None if self.last_fix_capture_s is None else now_s - self.last_fix_capture_s

    def step(self, inputs: TickInputs) -> TickOutput:
        t = inputs.time_s
        tel = inputs.telemetry
        dt = (
            1.0 / self.mission.connection.setpoint_rate_hz
            if self.last_time_s is None
            else t - self.last_time_s
        )
        dt = clamp(dt, 0.0, 0.5)
        self.last_time_s = t
        if tel.flight_mode is FlightMode.OFFBOARD:
            self.seen_offboard = True

        pos_ok = _finite(tel.position_ned_m) and _finite(tel.velocity_ned_mps)
        pos = np.asarray(tel.position_ned_m, np.float64)
        vel = np.asarray(tel.velocity_ned_mps, np.float64)
        nav = pos
        error = np.zeros(3)
        if pos_ok:
            # from here on the velocity is the one the vehicle flies (the autopilot's, less its error),
            # and the pad's frame integrates that
            error = self.velocity_error.observe(tel)
            vel = vel - error
            nav = self.dead_reckoning.update(tel.time_s, pos, vel)
            self.history.add(tel.time_s, nav)
            self.controller.observe(t, dt, vel)
        self.lean_ne = self._lean_now(tel)
        if pos_ok and self.lean_ne is not None and self.mission.controller.view_keeping:
            self.lean.observe(dt, self.lean_ne, vel)
            if self.home_ned_m is None:
                self.home_ned_m = pos.copy()
        if self.yaw_sp_deg is None and math.isfinite(tel.attitude.yaw_rad):
            self.yaw_sp_deg = math.degrees(tel.attitude.yaw_rad)

        update = self._ingest(inputs.frame)
        est = self.filter.estimate(t)
        height = err_h = miss = None
        obs = None
        transition = None
        if pos_ok:
            obs, height, err_h, miss = self._observe(t, tel, pos, nav, vel, est)
            transition = self.fsm.step(obs)
            if transition is not None:
                self._enter(transition, pos, height)
        elif tel.flight_mode is not FlightMode.OFFBOARD and self.seen_offboard and self.fsm.phase in AIRBORNE:
            # even without a position, a takeover still releases control
            transition = self.fsm.apply(
                Event.PILOT_TAKEOVER, "flight mode left offboard (no position): the pilot has control", t
            )

        self.search_target_ne_m = None
        self.descent_gate = None
        probabilities = None if est is None else est.model_probabilities
        stationary = None if probabilities is None else probabilities.get(MotionModel.STATIONARY)
        self.pad_standing = self.fsm.guards.pad_standing(stationary)
        setpoint, command, control = self._act(t, dt, tel, pos, nav, vel, est, pos_ok, height, err_h)
        if setpoint is not None and pos_ok:
            # the autopilot flies its setpoint minus its velocity error: ask for that much more
            v = setpoint.velocity_ned_mps
            setpoint = Setpoint((v[0] + float(error[0]), v[1] + float(error[1]), v[2]), setpoint.yaw_deg)
        target = None
        if command is Command.DELEGATE and est is not None:
            target = self._delegate_target(t, update, est, nav, pos, tel, error)
        elif self._feeding(update) and est is not None:
            target = landing_target(
                t, est.position_ned_m, nav, pos, tel.attitude, self.pad_radius_m, self.target_frame
            )
        if target is not None:
            self.fed.mark(t)
        phase = self.fsm.phase
        pad_reference = self.pad_reference.update(
            t,
            target is not None and target.position_aid is not None,
            landing=phase is Phase.DELEGATED,
            settling=self.delegated and phase in (Phase.TOUCHDOWN, Phase.DISARM),
            height_m=height,
        )
        record = TickRecord(
            t,
            self.fsm.phase,
            obs,
            est,
            update,
            control,
            height,
            err_h,
            miss,
            self.search_target_ne_m,
            self.descent_gate,
            (float(nav[0]), float(nav[1]), float(nav[2])),
            (float(error[0]), float(error[1]))
            if self.mission.estimator.autopilot_velocity_error.enabled
            else None,
            (float(self.trim.trim_ne_m[0]), float(self.trim.trim_ne_m[1])) if target is not None else None,
        )
        return TickOutput(t, setpoint, command, self.fsm.phase, transition, record, target, pad_reference)

    def _delegate_target(
        self,
        t: float,
        update: UpdateResult | None,
        est: TargetEstimate,
        nav: Vec,
        pos: Vec,
        tel: Telemetry,
        error: Vec,
    ) -> LandingTarget | None:
        """The LANDING_TARGET of this tick: one per accepted fix (the camera's rate), so the
        autopilot's own timeout sees a lost pad as lost."""
        if update is None or not update.accepted:
            return None
        d = self.mission.controller.delegate
        trim = self.trim.update(t, est.position_ned_m[:2] - nav[:2])
        pad_ned = est.position_ned_m
        if d.source == "fix" and self.last_fix_ned_m is not None:
            pad_ned = self.last_fix_ned_m
        # a proportional position loop settles the velocity it must fly ÷ its gain beside its
        # setpoint; to stay over the pad it must fly the pad's velocity plus its own velocity error
        weight = self.filter.feedforward_weight(est.velocity_std_at_fix_mps)
        must_fly = est.velocity_ned_mps * weight + error
        must_fly[2] = 0.0
        shift = must_fly * d.lead_s
        shift[:2] += trim
        # over a standing pad the camera measures the vehicle's ground velocity; over a moving one
        # it would tell the autopilot the robot's motion as its own
        aid = None
        if d.velocity_aid == "always" or (d.velocity_aid == "standing" and self.pad_standing):
            aid = velocity_aid(
                self.ground_velocity.velocity(),
                tel.attitude,
                d.velocity_aid_min_sd_mps,
                d.velocity_aid_sd_per_height_per_s,
                d.velocity_aid_max_height_m,
            )
        position = None
        if self.last_fix_offset is not None and (
            d.position_aid == "always" or (d.position_aid == "standing" and self.pad_standing)
        ):
            if self.aid_anchor_ned_m is None:  # where the pad lies in the autopilot's frame now
                self.aid_anchor_ned_m = pos + (np.asarray(pad_ned, np.float64) - nav)
            capture_s, offset = self.last_fix_offset
            position = position_aid(
                capture_s,
                offset,
                self.aid_anchor_ned_m,
                d.position_aid_min_sd_m,
                d.position_aid_sd_per_height,
                d.position_aid_max_height_m,
            )
        return landing_target(
            t,
            pad_ned,
            nav,
            pos + shift,
            tel.attitude,
            self.pad_radius_m,
            self.target_frame,
            offset_gain=d.offset_gain,
            aid=aid,
            position=position,
        )

    def _feeding(self, update: UpdateResult | None) -> bool:
        """Delegate mode before the hand-over: the pad as a target on each accepted fix, plain (no
        lead, trim or aid: lander still flies), so the autopilot's own filter has settled on it
        when it takes over (``controller.delegate.feed_before_hand_over_s``)."""
        c = self.mission.controller
        return (
            c.mode == "delegate"
            and c.delegate.feed_before_hand_over_s > 0.0
            and self.fsm.phase in (Phase.TRACK, Phase.DESCEND)
            and update is not None
            and update.accepted
        )

    def _ingest(self, frame: FrameResult | None) -> UpdateResult | None:
        if frame is None or frame.fix is None:
            return None
        fix = frame.fix
        vehicle_at_capture = self.history.at(fix.capture_time_s)
        if vehicle_at_capture is None:
            return None
        pad_ned = vehicle_at_capture + fix.offset_ned_m
        if not np.all(np.isfinite(pad_ned)):
            return None
        result = self.filter.update(
            fix.capture_time_s,
            pad_ned,
            fix.covariance_ned_m2,
            fix.yaw_ned_deg,
            float(np.linalg.norm(fix.offset_ned_m)),
        )
        if result.accepted:
            self.ground_velocity.add(fix.capture_time_s, fix.offset_ned_m)
            self.last_fix_offset = (fix.capture_time_s, np.asarray(fix.offset_ned_m, np.float64))
            self.last_fix_capture_s = fix.capture_time_s
            self.last_fix_ned_m = pad_ned
            if self.first_detection_s is None:
                self.first_detection_s = fix.capture_time_s
        return result

    def _observe(
        self, t: float, tel: Telemetry, pos: Vec, nav: Vec, vel: Vec, est: TargetEstimate | None
    ) -> tuple[Observations, float | None, float | None, float | None]:
        """Measure what the guards judge (no thresholds here: they are all in ``fsm.Guards``).

        ``pos`` is the autopilot's position (absolute tasks), ``nav`` the dead-reckoned one the
        pad estimate lives in (everything relative to the pad)."""
        m = self.mission
        c = m.controller
        phase = self.fsm.phase
        home = self.home_ned_m if self.home_ned_m is not None else pos
        search_d = -m.fsm.search_altitude_m
        height = err_h = miss = err_now = td_speed = None
        if est is not None:
            height = float(est.position_ned_m[2] - nav[2])
            e = relative_lead_m(nav, vel, self._aim(est, height), est.velocity_ned_mps, c.lead_time_s)
            err_h = float(math.hypot(e[0], e[1]))
            rel_v = est.velocity_ned_mps - vel
            # in a turn the vehicle turns with the pad; a brake or a start it must catch up with
            accel = along_track_accel_mps2(
                est.velocity_ned_mps, est.acceleration_ned_mps2, c.horizontal.path_frame_min_speed_mps
            )
            to_contact_s = final_descent_time_s(c, height)
            miss = predicted_miss_m(e, rel_v, to_contact_s, accel)
            td_speed = predicted_touchdown_speed_mps(rel_v, to_contact_s, accel)
            offset = est.position_ned_m - nav
            err_now = float(math.hypot(offset[0], offset[1]))
        descending_phase = phase in (Phase.COMMIT, Phase.DESCEND, Phase.DELEGATED)
        autopilot_landing = self._autopilot_landing(tel)
        # delegated, the autopilot's landing is what pushes down: only while it says it is landing
        # (a precision landing that lost the pad hovers, or climbs to search), where the pad is known
        pushed_mps = self.controller.last_mps[2]
        if phase is Phase.DELEGATED:
            pushing = height is not None and autopilot_landing
            pushed_mps = self.contact.cfg.contact_push_min_mps if pushing else 0.0
        contact = descending_phase and self.contact.step(t, pushed_mps, float(vel[2]), height)
        if not descending_phase:
            self.contact.reset()
        climb_remaining = None
        if phase is Phase.REACQUIRE:
            climb_remaining = float(pos[2] - search_d)
        elif phase is Phase.GO_AROUND and self.climb_target_d_m is not None:
            climb_remaining = float(pos[2] - self.climb_target_d_m)
        wp = m.fsm.search_waypoint_ned_m
        obs = Observations(
            time_s=t,
            offboard_lost=self._pilot_has_it(tel),
            landed=tel.landed_state is LandedState.ON_GROUND,
            contact=contact,
            armed=tel.armed,
            battery_fraction=tel.battery_fraction,
            distance_from_home_m=math.hypot(pos[0] - home[0], pos[1] - home[1]),
            altitude_m=-float(pos[2]),
            mission_elapsed_s=t - self.start_time_s,
            search_altitude_error_m=abs(float(pos[2]) - search_d),
            waypoint_distance_m=math.hypot(pos[0] - wp[0], pos[1] - wp[1]),
            fix_age_s=self._fix_age_s(t),
            prediction_age_s=None if est is None else est.age_s,
            height_m=height,
            lead_error_m=err_h,
            error_now_m=err_now,
            predicted_miss_m=miss,
            touchdown_speed_mps=td_speed,
            sink_speed_mps=float(vel[2]),
            climb_remaining_m=climb_remaining,
            risen_m=self._risen_m(pos),
            fed_s=self.fed.duration_s(t),
        )
        return obs, height, err_h, miss

    def _risen_m(self, pos: Vec) -> float | None:
        """On the roof: how far the vehicle has climbed since it touched down."""
        if self.fsm.phase not in (Phase.TOUCHDOWN, Phase.DISARM):
            return None
        return self.roof.risen_m(float(pos[2]))

    def _pilot_has_it(self, tel: Telemetry) -> bool:
        """The flight mode says someone else has the vehicle: out of offboard after lander had it, or,
        once delegated (and on the roof after it), in a mode that is neither the precision landing
        lander asked for (LAND, or one MAVSDK cannot name: PX4's PRECLAND) nor still offboard."""
        if self.delegated:
            ours = (FlightMode.OFFBOARD, FlightMode.LAND, FlightMode.OTHER)
            return tel.armed and tel.flight_mode not in ours
        return self.seen_offboard and tel.flight_mode is not FlightMode.OFFBOARD

    def _enter(self, tr: Transition, pos: Vec, height_m: float | None) -> None:
        if tr.target is Phase.DELEGATED:
            self.delegated = True
            self.trim.reset()
        if tr.target in (Phase.TRACK, Phase.LOST, Phase.SEARCH):
            self.hold_d_m = float(pos[2])
        floor = self.mission.fsm.lost_min_height_m
        if tr.target is Phase.LOST and height_m is not None and height_m < floor:
            self.hold_d_m = float(pos[2]) - (floor - height_m)  # climb to the floor, then hold
        if tr.target is Phase.TRACK and tr.source not in (Phase.DESCEND, Phase.LOST):
            self.controller.reset()
        if tr.target is Phase.SEARCH:
            self.search = self._search_follower(pos)
        if tr.target is Phase.GO_AROUND:
            self.climb_target_d_m = float(pos[2]) - self.mission.fsm.go_around_climb_m
        if tr.target is Phase.REACQUIRE:
            self.climb_target_d_m = -self.mission.fsm.search_altitude_m
        if tr.target is Phase.TOUCHDOWN:
            self.roof.touched_down(float(pos[2]))

    def _yaw(self, dt: float, tel: Telemetry, est: TargetEstimate | None) -> float:
        c = self.mission.controller
        current = self.yaw_sp_deg if self.yaw_sp_deg is not None else 0.0
        tracking = self.fsm.phase in (Phase.TRACK, Phase.DESCEND, Phase.COMMIT, Phase.LOST, Phase.GO_AROUND)
        target_deg = None
        if c.yaw_align and tracking and est is not None and est.yaw_ned_deg is not None:
            target_deg = est.yaw_ned_deg
        if c.yaw_wide_axis_along_path and tracking and est is not None:
            across_deg = self._wide_axis_yaw_deg(est, current)
            target_deg = across_deg if across_deg is not None else target_deg
        if target_deg is not None and math.isfinite(target_deg):
            err = wrap_angle_deg(target_deg - current)
            rate = clamp(c.yaw_kp_per_s * err, -c.max_yaw_rate_deg_s, c.max_yaw_rate_deg_s)
            current = wrap_angle_deg(current + rate * dt)
        self.yaw_sp_deg = current
        return current

    def _wide_axis_yaw_deg(self, est: TargetEstimate, current_deg: float) -> float | None:
        """The yaw that lays the image's wide axis along the pad's path (of the two, the nearer),
        while the pad's motion is known: the along-path errors a brake, a start or the drag's lean
        make then move the pad along the wide field of view, not the narrow one."""
        vn, ve = float(est.velocity_ned_mps[0]), float(est.velocity_ned_mps[1])
        known = self.filter.feedforward_weight(est.velocity_std_at_fix_mps) >= 0.5
        speed = math.hypot(vn, ve)
        if (
            not (known and math.isfinite(speed))
            or speed < self.mission.controller.horizontal.path_frame_min_speed_mps
        ):
            return None
        return wide_axis_yaw_deg(math.degrees(math.atan2(ve, vn)), self._wide_axis_offset_deg, current_deg)

    def _act(
        self,
        t: float,
        dt: float,
        tel: Telemetry,
        pos: Vec,
        nav: Vec,
        vel: Vec,
        est: TargetEstimate | None,
        pos_ok: bool,
        height: float | None,
        err_h: float | None,
    ) -> tuple[Setpoint | None, Command, ControlOutput | None]:
        m = self.mission
        phase = self.fsm.phase
        if phase is Phase.RELEASED:
            return None, Command.RELEASE, None
        if phase is Phase.ABORT:
            return None, Command.LAND if m.fsm.abort_action is AbortAction.LAND else Command.HOLD, None
        if phase is Phase.DONE:
            return None, Command.NONE, None
        if phase is Phase.DELEGATED:
            return None, Command.DELEGATE, None  # no setpoints: the autopilot flies
        yaw = self._yaw(dt, tel, est)
        vehicle = VehicleState(pos, nav, vel, dt)
        if not pos_ok:
            # no position: hover, never guess
            out = self.controller.command(
                vehicle, None, PhaseTargets(TargetKind.VELOCITY, velocity_ned_mps=(0.0, 0.0, 0.0))
            )
            return Setpoint(out.velocity_ned_mps, yaw), Command.NONE, None
        command = Command.NONE
        if phase in (Phase.TOUCHDOWN, Phase.DISARM):
            command = self._on_the_roof_command(t, phase, tel, pos)
            if m.controller.mode == "delegate":
                return None, command, None  # the autopilot's landing has it: disarm only, no setpoint
        targets = self._targets(t, phase, pos, nav, vel, tel, est, height, err_h)
        out = self.controller.command(vehicle, est, targets)
        return Setpoint(out.velocity_ned_mps, yaw), command, out

    @staticmethod
    def _autopilot_landing(tel: Telemetry) -> bool:
        """The autopilot reports its own landing: landing (PX4: a landing setpoint) or on the ground."""
        return tel.landed_state in (LandedState.LANDING, LandedState.ON_GROUND)

    def _on_the_roof_command(self, t: float, phase: Phase, tel: Telemetry, pos: Vec) -> Command:
        f = self.mission.fsm
        self.roof.step(t, float(pos[2]))
        if phase is not Phase.DISARM:
            return Command.NONE
        # resting on the roof (delegated: with the autopilot landing, not holding a height)
        supported = self.roof.resting() and (
            self.mission.controller.mode != "delegate" or self._autopilot_landing(tel)
        )
        force_after = f.force_disarm_after_s
        waited = force_after is not None and self.fsm.time_in_phase_s(t) >= force_after
        return Command.FORCE_DISARM if supported and waited else Command.DISARM

    def _targets(
        self,
        t: float,
        phase: Phase,
        pos: Vec,
        nav: Vec,
        vel: Vec,
        tel: Telemetry,
        est: TargetEstimate | None,
        height: float | None,
        err_h: float | None,
    ) -> PhaseTargets:
        """What this phase asks of the controller."""
        m = self.mission
        c = m.controller
        search_d = -m.fsm.search_altitude_m
        wp = m.fsm.search_waypoint_ned_m
        if phase in (Phase.TOUCHDOWN, Phase.DISARM):
            # On the roof, the feet carry the vehicle with the robot: ask for the velocity it has,
            # so the autopilot demands no acceleration and no tilt (chasing the pad on the ground
            # tilts it, and a tilted ArduPilot never detects its landing); press down gently.
            v = (float(vel[0]), float(vel[1]), m.fsm.guards.on_roof_push_mps)
            return PhaseTargets(TargetKind.VELOCITY, velocity_ned_mps=v, slew=False)
        if phase is Phase.TAKEOFF:
            home = self.home_ned_m if self.home_ned_m is not None else pos
            return PhaseTargets(TargetKind.GO_TO, np.array([home[0], home[1], search_d]), 0.5)
        if phase is Phase.SEARCH and est is not None and self._pursuing(est):
            # A moving pad just lost: look for it where it should be now, not back at the waypoint.
            return PhaseTargets(
                TargetKind.FOLLOW_PAD,
                aim_ned_m=self._aim(est, height) + self._pursuit_sweep_ned_m(t, est),
                hold_down_m=self._pursuit_d_m(t),
                feedforward_weight=self._feedforward_weight(est),
            )
        if (
            phase is Phase.SEARCH
            and self.search is not None
            and (self.fsm.time_in_phase_s(t) >= m.fsm.search.dwell_at_waypoint_s)
        ):
            n, e = self.search_target_ne_m = self.search.target((float(pos[0]), float(pos[1])))
            return PhaseTargets(TargetKind.GO_TO, np.array([n, e, search_d]), m.fsm.search.speed_mps)
        if phase in (Phase.GOTO_SEARCH, Phase.SEARCH):
            return PhaseTargets(
                TargetKind.GO_TO, np.array([wp[0], wp[1], search_d]), c.max_horizontal_speed_mps / 2
            )
        if est is None:
            return PhaseTargets(TargetKind.GO_TO, np.array([pos[0], pos[1], self._hold_d(pos)]), 0.0)
        down_mps, hold_d = self._vertical(t, phase, pos, float(vel[2]), height, err_h)
        # integral action only low over the pad, where a steady offset keeps it from committing
        low = height is not None and height <= c.integrate_below_height_m
        return PhaseTargets(
            TargetKind.FOLLOW_PAD,
            aim_ned_m=self._aim(est, height),
            down_mps=down_mps,
            hold_down_m=hold_d,
            feedforward_weight=self._feedforward_weight(est),
            integrate=low and phase in (Phase.TRACK, Phase.DESCEND, Phase.COMMIT),
            view=self._view_limit(tel, nav, est, height),
        )

    def _aim(self, est: TargetEstimate, height_m: float | None) -> Vec:
        """Where to put the vehicle: over the pad, or ahead of a fast one by where the lean its
        speed needs points the camera (control/view.py); none of it below the commit height."""
        c = self.mission.controller
        if not c.view_keeping or height_m is None:
            return est.position_ned_m
        weight = self._feedforward_weight(est)
        above = max(height_m - c.commit_height_m, 0.0)
        return est.position_ned_m + self.lean.view_lead_m(est.velocity_ned_mps * weight, above)

    def _view_limit(
        self, tel: Telemetry, nav: Vec, est: TargetEstimate, height_m: float | None
    ) -> ViewLimit | None:
        """While the pad is followed in view: bound the setpoint so its lean keeps it there."""
        c = self.mission.controller
        following = self.fsm.phase in (Phase.TRACK, Phase.DESCEND, Phase.COMMIT)
        lean = self.lean_ne
        if not c.keep_in_view or not following or height_m is None or lean is None:
            return None
        intr = self.mission.camera.intrinsics
        offset = est.position_ned_m - nav
        return ViewLimit(
            pad_offset_ne_m=(float(offset[0]), float(offset[1])),
            height_m=height_m,
            yaw_rad=tel.attitude.yaw_rad,
            lean_ne=lean,
            half_forward_m=height_m * min(intr.cy_px, intr.height_px - intr.cy_px) / intr.fy_px,
            half_right_m=height_m * min(intr.cx_px, intr.width_px - intr.cx_px) / intr.fx_px,
            velocity_gain_per_s=c.autopilot_velocity_gain_per_s,
            margin=c.view_margin,
        )

    def _lean_now(self, tel: Telemetry) -> tuple[float, float] | None:
        """The vehicle's lean, only when a view feature uses it (not on every tick's path)."""
        c = self.mission.controller
        a = tel.attitude
        if not (c.view_keeping or c.keep_in_view):
            return None
        if not (math.isfinite(a.roll_rad) and math.isfinite(a.pitch_rad) and math.isfinite(a.yaw_rad)):
            return None
        return lean_of(rot_from_rpy(a.roll_rad, a.pitch_rad, a.yaw_rad))

    def _search_follower(self, pos: Vec) -> SearchFollower:
        f = self.mission.fsm
        home = self.home_ned_m if self.home_ned_m is not None else pos
        points = pattern_points(
            f.search,
            self.mission.camera.intrinsics,
            f.search_altitude_m,
            f.search_waypoint_ned_m,
            (float(home[0]), float(home[1])),
            f.geofence_radius_m,
        )
        return SearchFollower(points, reach_m=max(f.waypoint_radius_m, 0.5 * f.search.speed_mps))

    def _feedforward_weight(self, est: TargetEstimate) -> float:
        """How much of the pad's estimated velocity to fly: by its confidence, except when the pad
        is out of view and chased on its prediction, where the estimate is the best there is
        (half-trusting it at 10 m/s falls behind for good)."""
        chased = self.fsm.phase in (Phase.LOST, Phase.SEARCH)
        if chased and self.filter.feedforward_weight(self._pursuit_velocity_std_mps(est)) >= 0.5:
            return 1.0
        return self.filter.feedforward_weight(est.velocity_std_at_fix_mps)

    def _pursuing(self, est: TargetEstimate) -> bool:
        moving = float(np.hypot(est.velocity_ned_mps[0], est.velocity_ned_mps[1])) > 0.3
        known = self.filter.feedforward_weight(self._pursuit_velocity_std_mps(est)) >= 0.5
        return moving and known and est.age_s <= self.mission.fsm.search_pursuit_s

    def _pursuit_velocity_std_mps(self, est: TargetEstimate) -> float:
        """How well the pursuit knows the pad's velocity.  Sweeping, the best this track has had:
        a glimpse of the pad far along its track is a fix that puts it right but leaves its
        velocity unsure, and should not send the vehicle back to the waypoint."""
        if self.mission.fsm.search.pursuit_sweep_period_s is None:
            return est.velocity_std_at_fix_mps
        return min(est.velocity_std_at_fix_mps, self.filter.track_velocity_std_mps)

    def _pursuit_d_m(self, t: float) -> float:
        """Altitude (down) while searching along the predicted track: climbing, so the footprint
        grows with the prediction's drift."""
        f = self.mission.fsm
        ceiling_m = min(f.search.pursuit_max_altitude_m, f.geofence_max_altitude_m - 1.0)
        climb_m = f.search.pursuit_climb_mps * self.fsm.time_in_phase_s(t)
        return -max(min(f.search_altitude_m + climb_m, ceiling_m), f.search_altitude_m)

    def _pursuit_sweep_ned_m(self, t: float, est: TargetEstimate) -> Vec:
        """Across the predicted track, where the pad may have drifted since its last fix
        (control/search.py); nought without a sweep period or a course."""
        f = self.mission.fsm
        period_s = f.search.pursuit_sweep_period_s
        vn, ve = float(est.velocity_ned_mps[0]), float(est.velocity_ned_mps[1])
        speed = math.hypot(vn, ve)
        if period_s is None or not (math.isfinite(speed) and speed > 0.0):
            return np.zeros(3)
        height_m = -self._pursuit_d_m(t)
        half_m = 0.5 * min(footprint_m(self.mission.camera.intrinsics, height_m))
        # the σ is of both horizontal axes together: one axis takes half its variance
        cross_std = self._pursuit_velocity_std_mps(est) / math.sqrt(2.0)
        offset = pursuit_sweep_offset_m(
            self.fsm.time_in_phase_s(t), est.age_s, cross_std, half_m, period_s, f.search.max_radius_m
        )
        return np.array([-ve / speed * offset, vn / speed * offset, 0.0])

    def _hold_d(self, pos: Vec) -> float:
        if self.hold_d_m is None:
            self.hold_d_m = float(pos[2])
        return self.hold_d_m

    def _vertical(
        self, t: float, phase: Phase, pos: Vec, down_mps: float, height: float | None, err_h: float | None
    ) -> tuple[float | None, float | None]:
        """The descent law: a down speed, or (None, an altitude to hold)."""
        m = self.mission
        c = m.controller
        if phase is Phase.COMMIT:
            return final_descent_speed_mps(c, height if height is not None else 0.0, down_mps), None
        if phase in (Phase.GO_AROUND, Phase.REACQUIRE):
            target = self.climb_target_d_m if self.climb_target_d_m is not None else float(pos[2])
            self.hold_d_m = target
            return None, target
        if phase is Phase.DESCEND and height is not None and err_h is not None:
            fresh = self.fsm.guards.fix_fresh(self._fix_age_s(t))
            cone = self.fsm.guards.cone_m(height)
            aligned = err_h <= cone
            speed = 0.0
            standing = self.pad_standing
            if fresh and aligned and height > c.commit_height_m:
                alignment = clamp(2.0 * (1.0 - err_h / cone), 0.0, 1.0)
                law_mps = descent_speed_mps(c, height, m.fsm.search_altitude_m)
                if standing and c.standing_descent_speed_mps is not None:
                    law_mps = max(law_mps, c.standing_descent_speed_mps)
                speed = law_mps * alignment
                # never descend past the commit height without committing
                speed = min(speed, max(height - c.commit_height_m, 0.0) * 4.0 + 0.05)
            self.descent_gate = DescentGate(height, err_h, cone, fresh, aligned, speed, standing)
            if speed > 0.0:
                self.hold_d_m = float(pos[2])
                return speed, None
        return None, self._hold_d(pos)
