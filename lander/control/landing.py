"""The cascade controller: horizontal PID plus pad-velocity feed-forward, and the descent law.

It implements :class:`lander.control.base.Controller` (``command``); the autopilot's velocity loop
is the inner stage of the cascade.

Outputs a NED velocity setpoint.  Everything is saturated (speed, acceleration of the setpoint,
climb and descent rates) and checked finite: a non-finite input gives a zero-velocity hover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lander.config import ControllerConfig
from lander.control.base import ControlOutput, Diagnostic, PhaseTargets, TargetKind, VehicleState
from lander.control.pid import HorizontalPid, PidTerms, clamp, limit_norm
from lander.control.tracking import VelocityShortfall
from lander.control.view import ViewLimit
from lander.estimation.target import TargetEstimate

Vec = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class DescentGate:
    """Why the descent law chose its vertical speed (recorded every tick)."""

    height_m: float
    horizontal_error_m: float
    cone_radius_m: float
    fresh_fix: bool
    aligned: bool
    descend_speed_mps: float
    pad_standing: bool = False  # the stationary model's verdict (controller.standing_*)


@dataclass(frozen=True, slots=True)
class CascadeOutput:
    velocity_ned_mps: tuple[float, float, float]
    pid: PidTerms | None
    feedforward_mps: tuple[float, float]

    def diagnostics(self) -> dict[str, Diagnostic]:
        out: dict[str, Diagnostic] = {"feedforward_mps": self.feedforward_mps}
        if self.pid is not None:
            out.update(
                p_mps=self.pid.p_mps,
                i_mps=self.pid.i_mps,
                d_mps=self.pid.d_mps,
                pid_output_mps=self.pid.output_mps,
                saturated=self.pid.saturated,
            )
        return out


def descent_speed_mps(cfg: ControllerConfig, height_m: float, search_height_m: float) -> float:
    """From ``descent_speed_far_mps`` at the search height to ``descent_speed_near_mps`` at the
    commit height, linearly (the thesis's integral descent, as a plain law; by default quicker high
    up, where the camera's footprint is wide, and slower as the pad fills the view)."""
    if height_m > search_height_m:
        # back from a pursuit climb: the footprint is wide up there, the field of view no concern
        return cfg.descent_speed_high_mps
    span = max(search_height_m - cfg.commit_height_m, 1e-3)
    closeness = clamp((search_height_m - height_m) / span, 0.0, 1.0)
    return cfg.descent_speed_far_mps + (cfg.descent_speed_near_mps - cfg.descent_speed_far_mps) * closeness


def _flare_end_m(cfg: ControllerConfig) -> float:
    """Height over the pad by which the final descent is down to the contact speed: the feet's
    height plus one time constant of the vertical loop at that speed."""
    return cfg.landing_gear_height_m + cfg.vertical_response_s * cfg.contact_speed_mps


def final_descent_speed_mps(cfg: ControllerConfig, height_m: float, down_mps: float = 0.0) -> float:
    """The committed descent: at most the commit speed, slowing at a constant deceleration to the
    contact speed (v² = v_contact² + 2·a·(h − h_end)) and holding it to the roof.  The height is
    taken where the vehicle will be one response time from now, so the setpoint leads the lag."""
    if not (math.isfinite(down_mps) and math.isfinite(height_m)):  # no telemetry: the slow end
        return cfg.contact_speed_mps
    ahead_m = height_m - max(down_mps, 0.0) * cfg.vertical_response_s
    above_m = max(ahead_m - _flare_end_m(cfg), 0.0)
    v = math.sqrt(cfg.contact_speed_mps**2 + 2.0 * cfg.final_deceleration_mps2 * above_m)
    return min(cfg.commit_speed_mps, v)


def final_descent_time_s(cfg: ControllerConfig, height_m: float) -> float:
    """Time to contact from ``height_m`` on that profile's setpoint (the vertical loop's lag,
    which the setpoint leads, left out)."""
    v_top, v_end, decel = cfg.commit_speed_mps, cfg.contact_speed_mps, cfg.final_deceleration_mps2
    end_m = _flare_end_m(cfg)
    h = max(height_m - cfg.landing_gear_height_m, 0.0)
    hold_m = min(h, end_m - cfg.landing_gear_height_m)  # at the contact speed
    ramp_m = max(height_m - end_m, 0.0)
    cap_m = max(ramp_m - (v_top**2 - v_end**2) / (2.0 * decel), 0.0)  # at the commit speed
    ramp_m -= cap_m
    v_ramp_top = math.sqrt(v_end**2 + 2.0 * decel * ramp_m)
    return hold_m / v_end + (v_ramp_top - v_end) / decel + cap_m / v_top


def along_track_accel_mps2(
    pad_velocity_mps: Vec, pad_accel_mps2: Vec | None, min_speed_mps: float
) -> Vec | None:
    """The part of a moving pad's acceleration along its track: its braking or speeding up.
    Across the track (a turn) the vehicle follows it, as the feed-forward turns with the pad, so
    only a change of speed opens a gap during the committed descent.  A pad slower than
    ``min_speed_mps`` has no track to speak of: all of its acceleration counts."""
    if pad_accel_mps2 is None:
        return None
    return _along_track(pad_velocity_mps, pad_accel_mps2, min_speed_mps)


def _along_track(pad_velocity_mps: Vec, pad_accel_mps2: Vec, min_speed_mps: float) -> Vec:
    vn, ve = float(pad_velocity_mps[0]), float(pad_velocity_mps[1])
    speed = math.hypot(vn, ve)
    if not speed >= min_speed_mps:
        return pad_accel_mps2
    un, ue = vn / speed, ve / speed
    along = un * float(pad_accel_mps2[0]) + ue * float(pad_accel_mps2[1])
    out = np.array(pad_accel_mps2, dtype=np.float64)
    out[0], out[1] = along * un, along * ue
    return out


def predicted_miss_m(
    error_m: Vec,
    relative_velocity_mps: Vec,
    time_to_contact_s: float,
    pad_accel_mps2: Vec | None = None,
) -> float:
    """Horizontal miss at touchdown if the relative motion stays as it is now (the pad's
    acceleration, when known, carried on)."""
    t = max(time_to_contact_s, 0.0)
    miss = error_m + relative_velocity_mps * t
    if pad_accel_mps2 is not None:
        miss = miss + 0.5 * pad_accel_mps2 * t * t
    return float(math.hypot(miss[0], miss[1]))


def predicted_touchdown_speed_mps(
    relative_velocity_mps: Vec, time_to_contact_s: float, pad_accel_mps2: Vec | None = None
) -> float:
    """Horizontal speed of the pad relative to the vehicle at touchdown: a robot that brakes or
    pulls away during the committed descent turns a centred touchdown into a skid."""
    t = max(time_to_contact_s, 0.0)
    v = relative_velocity_mps if pad_accel_mps2 is None else relative_velocity_mps + pad_accel_mps2 * t
    return float(math.hypot(v[0], v[1]))


def relative_lead_m(
    vehicle_ned_m: Vec, vehicle_velocity_mps: Vec, pad_ned_m: Vec, pad_velocity_mps: Vec, lead_time_s: float
) -> Vec:
    """Pad minus vehicle, both predicted ``lead_time_s`` ahead at their current velocities."""
    return (pad_ned_m - vehicle_ned_m) + (pad_velocity_mps - vehicle_velocity_mps) * lead_time_s


def _velocity_change_mps(pad_velocity_mps: Vec, accel_mps2: Vec, horizon_s: float) -> Vec:
    """How the pad's velocity changes over ``horizon_s`` at ``accel_mps2``.  A braking robot stops,
    it does not reverse: the velocity it will have is at least zero along its motion (the bank's
    constant-acceleration model would carry on)."""
    dv: Vec = horizon_s * np.array([float(accel_mps2[0]), float(accel_mps2[1]), 0.0])
    vn, ve = float(pad_velocity_mps[0]), float(pad_velocity_mps[1])
    speed = math.hypot(vn, ve)
    if speed > 1e-6:
        along = (dv[0] * vn + dv[1] * ve) / speed
        if along < -speed:
            dv[:2] -= (along + speed) * np.array([vn, ve]) / speed
    return dv


class LandingController:
    """The cascade's outer loop; ``dt_s`` and all state come in, nothing is read from a clock."""

    def __init__(self, cfg: ControllerConfig) -> None:
        self.cfg = cfg
        self.pid = HorizontalPid(cfg.horizontal)
        self.last_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.shortfall = VelocityShortfall()  # made up for while following the pad
        self.path_heading_rad = 0.0  # the pad's heading, the integral's frame (pad_path)

    def command(
        self, vehicle: VehicleState, estimate: TargetEstimate | None, targets: PhaseTargets
    ) -> ControlOutput:
        """The controller protocol (control/base.py): one phase target to one setpoint."""
        dt = vehicle.dt_s
        if targets.kind is TargetKind.VELOCITY:
            v = targets.velocity_ned_mps or (0.0, 0.0, 0.0)
            return ControlOutput(self.emit(v, dt, slew=targets.slew), {})
        if targets.kind is TargetKind.GO_TO:
            point = targets.point_ned_m if targets.point_ned_m is not None else vehicle.position_ned_m
            out = self.go_to(vehicle.position_ned_m, point, targets.max_speed_mps, dt)
            return ControlOutput(out.velocity_ned_mps, out.diagnostics())
        if estimate is None or targets.aim_ned_m is None:
            return ControlOutput(self.emit((0.0, 0.0, 0.0), dt), {})  # nothing to follow: hover
        if targets.down_mps is not None:
            vertical = targets.down_mps
        else:
            hold = (
                targets.hold_down_m if targets.hold_down_m is not None else float(vehicle.position_ned_m[2])
            )
            vertical = self.hold_altitude_mps(hold - float(vehicle.position_ned_m[2]))
        out = self.track(
            vehicle.nav_ned_m,
            vehicle.velocity_ned_mps,
            targets.aim_ned_m,
            estimate.velocity_ned_mps,
            vertical,
            dt,
            targets.feedforward_weight,
            estimate.acceleration_ned_mps2,
            integrate=targets.integrate,
            view=targets.view,
        )
        return ControlOutput(out.velocity_ned_mps, out.diagnostics())

    def observe(self, time_s: float, dt_s: float, vehicle_velocity_mps: Vec) -> None:
        """Once a tick, before the law: how far the vehicle falls short of what it was sent."""
        v = (float(vehicle_velocity_mps[0]), float(vehicle_velocity_mps[1]))
        self.shortfall.update(time_s, dt_s, v, (self.last_mps[0], self.last_mps[1]))

    def reset(self) -> None:
        """Bumpless restart: keep the last setpoint as the slew-limit origin."""
        self.pid.reset()

    def _slew(self, target: tuple[float, float, float], dt_s: float) -> tuple[float, float, float]:
        step = self.cfg.max_setpoint_accel_mps2 * max(dt_s, 0.0)
        dx, dy, _ = limit_norm(target[0] - self.last_mps[0], target[1] - self.last_mps[1], step)
        # Descent may only grow gradually, but it stops at once: never keep sinking on momentum
        # of the setpoint after the reason to descend (a fresh fix, alignment) is gone.
        dz = target[2] - self.last_mps[2]
        if dz > 0.0 and target[2] > 0.0:
            dz = min(dz, 2.0 * step)
        out = (self.last_mps[0] + dx, self.last_mps[1] + dy, self.last_mps[2] + dz)
        return self._saturate(out)

    def _saturate(self, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(math.isfinite(c) for c in v):
            v = (0.0, 0.0, 0.0)
        x, y, _ = limit_norm(v[0], v[1], self.cfg.max_horizontal_speed_mps)
        z = clamp(v[2], -self.cfg.max_climb_speed_mps, self.cfg.max_descent_speed_mps)
        return (x, y, z)

    def emit(
        self, target: tuple[float, float, float], dt_s: float, slew: bool = True
    ) -> tuple[float, float, float]:
        out = self._slew(target, dt_s) if slew else self._saturate(target)
        self.last_mps = out
        return out

    def hold_altitude_mps(self, altitude_error_m: float) -> float:
        """Down velocity that holds an altitude (error = target_d - current_d)."""
        v = self.cfg.altitude_kp_per_s * altitude_error_m
        return clamp(v, -self.cfg.max_climb_speed_mps, self.cfg.max_descent_speed_mps)

    def go_to(
        self, vehicle_ned_m: Vec, target_ned_m: Vec, max_speed_mps: float, dt_s: float
    ) -> CascadeOutput:
        """Fly to a point (takeoff, search waypoint, climbs) with a plain P law."""
        e = target_ned_m - vehicle_ned_m
        vx, vy, _ = limit_norm(
            self.cfg.waypoint_kp_per_s * float(e[0]), self.cfg.waypoint_kp_per_s * float(e[1]), max_speed_mps
        )
        vz = self.hold_altitude_mps(float(e[2]))
        self.pid.reset()
        return CascadeOutput(self.emit((vx, vy, vz), dt_s), None, (0.0, 0.0))

    def _follow_heading(self, pad_velocity_mps: Vec) -> None:
        """The integral's frame follows the pad's heading while it moves (held while it stands)."""
        h = self.cfg.horizontal
        vn, ve = float(pad_velocity_mps[0]), float(pad_velocity_mps[1])
        if h.integral_frame == "pad_path" and math.hypot(vn, ve) >= h.path_frame_min_speed_mps:
            heading = math.atan2(ve, vn)
            if math.isfinite(heading):  # an infinite velocity must not turn the integral into NaN
                self.path_heading_rad = heading

    def _pad_accel_mps2(self, pad_accel_mps2: Vec | None) -> Vec | None:
        """The pad's estimated acceleration as the feed-forward uses it: capped, and shrunk by a
        dead band (a straight-driving pad's estimated acceleration is noise)."""
        if pad_accel_mps2 is None or not np.all(np.isfinite(pad_accel_mps2)):
            return None
        ax, ay, _ = limit_norm(
            float(pad_accel_mps2[0]), float(pad_accel_mps2[1]), self.cfg.max_pad_accel_mps2
        )
        size = math.hypot(ax, ay)
        shrink = max(0.0, 1.0 - self.cfg.pad_accel_deadband_mps2 / size) if size > 0.0 else 0.0
        return np.array([ax * shrink, ay * shrink, 0.0])

    def track(
        self,
        vehicle_ned_m: Vec,
        vehicle_velocity_mps: Vec,
        pad_ned_m: Vec,
        pad_velocity_mps: Vec,
        vertical_mps: float,
        dt_s: float,
        feedforward_weight: float = 1.0,
        pad_accel_mps2: Vec | None = None,
        integrate: bool = False,
        view: ViewLimit | None = None,
    ) -> CascadeOutput:
        """Follow the pad horizontally (aiming ahead by the lead time); vertical speed given.

        ``feedforward_weight`` (0..1) scales how much the estimated pad velocity is trusted: a
        fresh track's velocity is mostly noise and would send the vehicle chasing it.
        """
        weight = clamp(feedforward_weight, 0.0, 1.0)
        pad_velocity_mps = pad_velocity_mps * weight
        self._follow_heading(pad_velocity_mps)
        lead_velocity_mps = pad_velocity_mps
        accel = self._pad_accel_mps2(pad_accel_mps2)
        if accel is not None:
            # Where the pad's velocity is going: the inner loop lags by about its time constant,
            # so ask now for the velocity the pad will have then (a turning robot's centripetal
            # acceleration is otherwise a steady lag).
            feedforward_mps = pad_velocity_mps + _velocity_change_mps(
                pad_velocity_mps, weight * accel, self.cfg.accel_feedforward_s
            )
            # The lead compares positions one lead time ahead.  Along the track it takes the
            # feed-forward's velocity: the filter's estimate of a brake or a start lags, and that
            # longer horizon makes up for it (stop-and-go 38/40 with it, 29/40 without).  Across
            # the track the pad's velocity at the lead's midpoint: a turn moves the pad only
            # ½·a·L² across, and a·τ there held the vehicle τ·a·L inside the circle (0.3-0.5 m on
            # a 3 m/s circle of 5 m radius, outside the descent cone until the mission timed out).
            along = _along_track(pad_velocity_mps, accel, self.cfg.horizontal.path_frame_min_speed_mps)
            across = (accel - along) * weight
            # the feed-forward, its across-track part taken back from τ to the lead's midpoint
            lead_velocity_mps = feedforward_mps - across * (
                self.cfg.accel_feedforward_s - 0.5 * self.cfg.lead_time_s
            )
            pad_velocity_mps = feedforward_mps
        # Lead: compare where both will be one lead time ahead (the inner loop's lag), not where
        # the pad was seen; latency is already removed by the estimator.
        e = relative_lead_m(
            vehicle_ned_m, vehicle_velocity_mps, pad_ned_m, lead_velocity_mps, self.cfg.lead_time_s
        )
        rel_v = lead_velocity_mps - vehicle_velocity_mps
        terms = self.pid.step(
            (float(e[0]), float(e[1])),
            (float(rel_v[0]), float(rel_v[1])),
            dt_s,
            integrate,
            frame_rad=self.path_heading_rad,
        )
        ff = (float(pad_velocity_mps[0]), float(pad_velocity_mps[1]))
        # The position term too waits for the pad's velocity: on a fresh track of a pad driving
        # towards the vehicle, full gain lunges at where it was seen, then must reverse, and the
        # tilt of that reversal swings the camera off the pad.
        k = self.cfg.uncertain_position_gain + (1.0 - self.cfg.uncertain_position_gain) * weight
        horizontal = (ff[0] + k * terms.output_mps[0], ff[1] + k * terms.output_mps[1])
        if self.cfg.compensate_shortfall:
            sn, se = self.shortfall.estimate_mps
            horizontal = (horizontal[0] + sn, horizontal[1] + se)
        if view is not None:
            horizontal = view.clamp(horizontal, (self.last_mps[0], self.last_mps[1]))
        target = (horizontal[0], horizontal[1], vertical_mps)
        return CascadeOutput(self.emit(target, dt_s), terms, ff)
