"""A Kalman filter of the pad's NED position and ground velocity.

Measurements are pad fixes at their *capture* time, turned into NED with the vehicle's position at
that time (interpolated from telemetry history): latency is compensated by construction, and the
pad's velocity comes out as a state — the robot does not have to say it is moving.  The filter
keeps its state at the last accepted measurement and predicts forward on demand, without mutating.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lander.config import EstimatorConfig
from lander.frames import wrap_angle_rad

Vec = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class TargetEstimate:
    position_ned_m: Vec
    velocity_ned_mps: Vec
    position_std_m: float
    velocity_std_mps: float
    age_s: float  # since the last accepted measurement's capture
    yaw_ned_deg: float | None
    acceleration_ned_mps2: Vec | None = None
    covariance: NDArray[np.float64] | None = None  # 9×9 over (position, velocity, acceleration) NED
    # Velocity σ as of the last accepted fix: how well the motion was known when the pad was last
    # seen.  Feed-forward trusts this one, so a confident track keeps its speed through a dropout
    # instead of decaying with the growing prediction uncertainty.
    velocity_std_at_fix_mps: float = math.inf


@dataclass(frozen=True, slots=True)
class UpdateResult:
    accepted: bool
    reset: bool
    mahalanobis2: float


class PositionHistory:
    """Recent vehicle positions, to know where the vehicle was when a frame was captured."""

    def __init__(self, horizon_s: float = 2.0) -> None:
        self._horizon_s = horizon_s
        self._samples: deque[tuple[float, Vec]] = deque()

    def add(self, time_s: float, position_ned_m: Vec) -> None:
        if self._samples and time_s <= self._samples[-1][0]:
            return
        self._samples.append((time_s, position_ned_m))
        while self._samples and self._samples[0][0] < time_s - self._horizon_s:
            self._samples.popleft()

    def at(self, time_s: float) -> Vec | None:
        if not self._samples:
            return None
        if time_s <= self._samples[0][0]:
            return self._samples[0][1]
        if time_s >= self._samples[-1][0]:
            return self._samples[-1][1]
        prev = self._samples[0]
        for sample in self._samples:
            if sample[0] >= time_s:
                t0, p0 = prev
                t1, p1 = sample
                w = (time_s - t0) / (t1 - t0) if t1 > t0 else 1.0
                return p0 + w * (p1 - p0)
            prev = sample
        return self._samples[-1][1]


class TargetFilter:
    """Kalman filter of the pad in NED with a decaying (Singer) acceleration.

    State [p_n, p_e, p_d, v_n, v_e, v_d, a_n, a_e, a_d].  The acceleration state lets a turning
    robot be followed without the lag a constant-velocity model has (a circle's centripetal
    acceleration is estimated, not chased); it decays with ``accel_time_constant_s``, so a
    prediction through a dropout drifts back to constant velocity instead of extrapolating a
    parabola.
    """

    def __init__(self, cfg: EstimatorConfig) -> None:
        self._cfg = cfg
        self.x: Vec | None = None
        self.p = np.zeros((9, 9))
        self.time_s = 0.0
        self.rejects_in_row = 0
        self._yaw_rad: float | None = None

    def reset(self) -> None:
        self.x = None
        self.rejects_in_row = 0
        self._yaw_rad = None

    def _transition(self, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        cfg = self._cfg
        alpha = 1.0 / cfg.accel_time_constant_s
        decay = math.exp(-alpha * dt)
        f = np.eye(9)
        f[0:3, 3:6] = np.eye(3) * dt
        f[0:3, 6:9] = np.eye(3) * ((alpha * dt - 1.0 + decay) / (alpha * alpha))
        f[3:6, 6:9] = np.eye(3) * ((1.0 - decay) / alpha)
        f[6:9, 6:9] = np.eye(3) * decay
        q = np.zeros((9, 9))
        for axis, accel_sigma, jerk_sigma in (
            (0, cfg.process_accel_std_mps2, cfg.process_jerk_std_mps3),
            (1, cfg.process_accel_std_mps2, cfg.process_jerk_std_mps3),
            (2, cfg.vertical_accel_std_mps2, 0.0),
        ):
            i, j, k = axis, axis + 3, axis + 6
            s2 = accel_sigma * accel_sigma  # unmodelled acceleration (white): the old CV part
            q[i, i] += s2 * dt**3 / 3.0
            q[i, j] += s2 * dt**2 / 2.0
            q[j, i] += s2 * dt**2 / 2.0
            q[j, j] += s2 * dt
            g2 = jerk_sigma * jerk_sigma  # changes of the modelled acceleration (white jerk)
            block = np.array(
                [
                    [dt**5 / 20.0, dt**4 / 8.0, dt**3 / 6.0],
                    [dt**4 / 8.0, dt**3 / 3.0, dt**2 / 2.0],
                    [dt**3 / 6.0, dt**2 / 2.0, dt],
                ]
            )
            idx = np.array([i, j, k])
            q[np.ix_(idx, idx)] += g2 * block
        return f, q

    def _predicted(self, time_s: float) -> tuple[Vec, NDArray[np.float64]]:
        assert self.x is not None
        dt = max(0.0, time_s - self.time_s)
        f, q = self._transition(dt)
        return f @ self.x, f @ self.p @ f.T + q

    def update(
        self,
        capture_time_s: float,
        pad_ned_m: Vec,
        covariance_m2: NDArray[np.float64],
        yaw_ned_deg: float,
        range_m: float = 0.0,
    ) -> UpdateResult:
        r = covariance_m2 + np.eye(3) * self._cfg.measurement_std_floor_m**2
        if range_m > 0.0:
            # attitude error rotates the whole offset; telemetry noise moves its origin
            att = math.radians(self._cfg.attitude_std_deg) * range_m
            r = r + np.eye(3) * (att * att + self._cfg.vehicle_position_std_m**2)
        if self.x is None or capture_time_s < self.time_s - 1e-9:
            if self.x is not None:
                return UpdateResult(False, False, math.nan)  # out of order: older than the state
            return self._initialize(capture_time_s, pad_ned_m, r, yaw_ned_deg)
        x_pred, p_pred = self._predicted(capture_time_s)
        h = np.zeros((3, 9))
        h[:, :3] = np.eye(3)
        innovation = pad_ned_m - x_pred[:3]
        s = p_pred[:3, :3] + r
        s_inv = np.linalg.inv(s)
        d2 = float(innovation @ s_inv @ innovation)
        if d2 > self._cfg.gate_chi2:
            self.rejects_in_row += 1
            if self.rejects_in_row >= self._cfg.reset_after_rejects:
                # The gate has been refusing a consistent target: it moved, the filter is wrong.
                return self._initialize(capture_time_s, pad_ned_m, r, yaw_ned_deg, reset=True, d2=d2)
            return UpdateResult(False, False, d2)
        gain = p_pred @ h.T @ s_inv
        self.x = x_pred + gain @ innovation
        joseph = np.eye(9) - gain @ h
        self.p = joseph @ p_pred @ joseph.T + gain @ r @ gain.T
        self.time_s = capture_time_s
        self.rejects_in_row = 0
        self._update_yaw(yaw_ned_deg)
        return UpdateResult(True, False, d2)

    def _initialize(
        self,
        time_s: float,
        z: Vec,
        r: NDArray[np.float64],
        yaw_ned_deg: float,
        reset: bool = False,
        d2: float = 0.0,
    ) -> UpdateResult:
        self.x = np.concatenate([z, np.zeros(6)])
        self.p = np.zeros((9, 9))
        self.p[:3, :3] = r
        v = self._cfg.initial_velocity_std_mps**2
        self.p[3:6, 3:6] = np.diag([v, v, 0.1 * v])
        a = self._cfg.initial_accel_std_mps2**2
        self.p[6:9, 6:9] = np.diag([a, a, 0.01 * a])
        self.time_s = time_s
        self.rejects_in_row = 0
        self._yaw_rad = None
        self._update_yaw(yaw_ned_deg)
        return UpdateResult(True, reset, d2)

    def _update_yaw(self, yaw_ned_deg: float) -> None:
        yaw = math.radians(yaw_ned_deg)
        if self._yaw_rad is None:
            self._yaw_rad = yaw
        else:
            self._yaw_rad = wrap_angle_rad(self._yaw_rad + 0.3 * wrap_angle_rad(yaw - self._yaw_rad))

    def feedforward_weight(self, velocity_std_mps: float) -> float:
        lo, hi = self._cfg.feedforward_full_below_mps, self._cfg.feedforward_zero_above_mps
        if hi <= lo:
            return 1.0 if velocity_std_mps <= lo else 0.0
        return min(max((hi - velocity_std_mps) / (hi - lo), 0.0), 1.0)

    def estimate(self, time_s: float) -> TargetEstimate | None:
        if self.x is None:
            return None
        x, p = self._predicted(time_s)
        return TargetEstimate(
            position_ned_m=x[:3],
            velocity_ned_mps=x[3:6],
            acceleration_ned_mps2=x[6:9],
            position_std_m=float(math.sqrt(max(np.trace(p[:3, :3]), 0.0))),
            velocity_std_mps=float(math.sqrt(max(p[3, 3] + p[4, 4], 0.0))),
            age_s=time_s - self.time_s,
            yaw_ned_deg=None if self._yaw_rad is None else math.degrees(self._yaw_rad),
            covariance=p,
            velocity_std_at_fix_mps=float(math.sqrt(max(self.p[3, 3] + self.p[4, 4], 0.0))),
        )
