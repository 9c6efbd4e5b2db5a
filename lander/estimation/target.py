"""The pad's NED position, velocity and acceleration: a filter bank over the robot's motion models.

Measurements are pad fixes at their *capture* time, turned into NED with the vehicle's position at
that time (interpolated from telemetry history): latency is compensated by construction, and the
pad's velocity comes out as a state — the robot does not have to say it is moving.  The filter
keeps its state at the last accepted measurement and predicts forward on demand, without mutating
(past ``estimator.coast_turning_after_s``, if set, as a ground robot drives, turning; else past
``estimator.accel_horizon_s``, if set, at the velocity reached: a long chase coasts).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lander.config import EstimatorConfig, MotionModel
from lander.estimation.models import coast_turning, transition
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
    # the filter bank's predicted probability of each motion model now
    model_probabilities: dict[MotionModel, float] | None = None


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
    """Interacting multiple model (IMM) filter of the pad in NED over a bank of motion models.

    State [p_n, p_e, p_d, v_n, v_e, v_d, a_n, a_e, a_d] in every model (estimation/models.py):
    constant velocity for a straight-driving robot, constant acceleration for one that brakes or
    speeds up, Singer for one that manoeuvres.  Each fix mixes the models' states by the
    probabilities of switching since the last (a Markov chain whose mean sojourn is
    ``model_sojourn_s``), predicts each to the capture time, weighs them by how well they
    predicted the fix, and updates each.  The estimate is the probability-weighted mixture, and the
    probabilities are part of it (recorded every tick).  With one model it is a plain Kalman filter.
    """

    def __init__(self, cfg: EstimatorConfig) -> None:
        self._cfg = cfg
        self.models: tuple[MotionModel, ...] = tuple(dict.fromkeys(cfg.models))
        self.x: Vec | None = None  # the mixture at the last accepted fix
        self.p = np.zeros((9, 9))
        self.xs: list[Vec] = []  # per model, at the last accepted fix
        self.ps: list[NDArray[np.float64]] = []
        self.mu = np.full(len(self.models), 1.0 / len(self.models))
        self.time_s = 0.0
        self.rejects_in_row = 0
        self._yaw_rad: float | None = None
        # the best the pad's velocity has been known in this track (σ at a fix): a single fix
        # after a long chase out of view corrects the position but leaves the velocity unsure
        self.track_velocity_std_mps = math.inf

    def reset(self) -> None:
        self.x = None
        self.xs, self.ps = [], []
        self.rejects_in_row = 0
        self._yaw_rad = None
        self.track_velocity_std_mps = math.inf

    def _switching(self, dt: float) -> NDArray[np.float64]:
        """Π[i, j]: probability of being in model j now having been in model i ``dt`` ago."""
        n = len(self.models)
        if n == 1:
            return np.ones((1, 1))
        # the continuous-time chain that leaves each model at 1 / sojourn, to each other model
        # alike: over a long prediction it tends to "any model alike", never to "surely another"
        rate = n / (n - 1) / self._cfg.model_sojourn_s
        stay = 1.0 / n + (1.0 - 1.0 / n) * math.exp(-rate * max(dt, 0.0))
        pi = np.full((n, n), (1.0 - stay) / (n - 1))
        np.fill_diagonal(pi, stay)
        return pi

    def _mixed_predictions(
        self, time_s: float
    ) -> tuple[NDArray[np.float64], list[tuple[Vec, NDArray[np.float64]]]]:
        """Each model's prediction at ``time_s`` from the mixed states, and the predicted model
        probabilities."""
        dt = max(0.0, time_s - self.time_s)
        pi = self._switching(dt)
        c = self.mu @ pi  # predicted model probabilities
        out: list[tuple[Vec, NDArray[np.float64]]] = []
        for j, model in enumerate(self.models):
            if len(self.models) == 1:
                x0, p0 = self.xs[0], self.ps[0]
            else:
                w = pi[:, j] * self.mu / max(c[j], 1e-300)
                x0 = sum((w[i] * self.xs[i] for i in range(len(self.models))), np.zeros(9))
                p0 = np.zeros((9, 9))
                for i in range(len(self.models)):
                    d = self.xs[i] - x0
                    p0 += w[i] * (self.ps[i] + np.outer(d, d))
            f, q = transition(model, self._cfg, dt, x0)
            out.append((self._coast(model, x0, dt, f), f @ p0 @ f.T + q))
        return c, out

    def _coast(self, model: MotionModel, x0: Vec, dt: float, f: NDArray[np.float64]) -> Vec:
        """The predicted mean: past ``coast_turning_after_s`` without a fix, driving on and turning
        as the robot was (models.coast_turning); else past ``accel_horizon_s``, at the velocity
        reached by then.  Either way the acceleration of the last fixes (often of a pad at the
        image's edge) is not carried on in a straight line; the covariance still grows by the model."""
        if model is MotionModel.STATIONARY:
            return f @ x0  # it stands: nothing to coast
        turn_after_s = self._cfg.coast_turning_after_s
        if turn_after_s is not None and dt > turn_after_s:
            if model is MotionModel.CONSTANT_VELOCITY:
                x0 = x0.copy()
                x0[6:9] = 0.0  # this model has no acceleration to carry
            keep = model is MotionModel.CONSTANT_ACCELERATION
            tau = None if keep else self._cfg.accel_time_constant_s
            return coast_turning(x0, dt, tau, math.radians(self._cfg.max_turn_rate_deg_s))
        horizon_s = self._cfg.accel_horizon_s
        if horizon_s is None or dt <= horizon_s:
            return f @ x0
        f_h, _ = transition(model, self._cfg, horizon_s, x0)
        x = f_h @ x0
        x[0:3] += x[3:6] * (dt - horizon_s)
        x[6:9] = 0.0
        return x

    @staticmethod
    def _combine(
        weights: NDArray[np.float64], states: list[tuple[Vec, NDArray[np.float64]]]
    ) -> tuple[Vec, NDArray[np.float64]]:
        if len(states) == 1:
            return states[0]
        x = sum((w * xj for w, (xj, _) in zip(weights, states, strict=True)), np.zeros(9))
        p = np.zeros((9, 9))
        for w, (xj, pj) in zip(weights, states, strict=True):
            d = xj - x
            p += w * (pj + np.outer(d, d))
        return x, p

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
        c, predictions = self._mixed_predictions(capture_time_s)
        # Gate on the model that explains the fix best: when a straight-driving robot brakes, the
        # confident constant-velocity prediction alone would refuse the very fixes that should
        # hand the bank to the constant-acceleration model (and then reset the track).
        innovations = [pad_ned_m - xj[:3] for xj, _ in predictions]
        s_list = [pj[:3, :3] + r for _, pj in predictions]
        s_invs = [np.linalg.inv(sj) for sj in s_list]
        d2s = [float(nu @ si @ nu) for nu, si in zip(innovations, s_invs, strict=True)]
        d2 = min(d2s)
        if d2 > self._cfg.gate_chi2:
            self.rejects_in_row += 1
            if self.rejects_in_row >= self._cfg.reset_after_rejects:
                # The gate has been refusing a consistent target: it moved, the filter is wrong.
                return self._initialize(capture_time_s, pad_ned_m, r, yaw_ned_deg, reset=True, d2=d2)
            return UpdateResult(False, False, d2)
        h = np.zeros((3, 9))
        h[:, :3] = np.eye(3)
        updated: list[tuple[Vec, NDArray[np.float64]]] = []
        log_likelihood = np.zeros(len(self.models))
        for j, (xj, pj) in enumerate(predictions):
            nu, s_j_inv = innovations[j], s_invs[j]
            sign, logdet = np.linalg.slogdet(s_list[j])
            log_likelihood[j] = -0.5 * d2s[j] - 0.5 * logdet if sign > 0 else -math.inf
            gain = pj @ h.T @ s_j_inv
            joseph = np.eye(9) - gain @ h
            updated.append((xj + gain @ nu, joseph @ pj @ joseph.T + gain @ r @ gain.T))
        weights = c * np.exp(log_likelihood - np.max(log_likelihood))
        total = float(weights.sum())
        self.mu = weights / total if total > 0.0 and math.isfinite(total) else c
        self.xs = [x for x, _ in updated]
        self.ps = [p for _, p in updated]
        self.x, self.p = self._combine(self.mu, updated)
        self.time_s = capture_time_s
        self.rejects_in_row = 0
        self.track_velocity_std_mps = min(self.track_velocity_std_mps, _horizontal_velocity_std(self.p))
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
        x = np.concatenate([z, np.zeros(6)])
        p = np.zeros((9, 9))
        p[:3, :3] = r
        v = self._cfg.initial_velocity_std_mps**2
        p[3:6, 3:6] = np.diag([v, v, 0.1 * v])
        a = self._cfg.initial_accel_std_mps2**2
        p[6:9, 6:9] = np.diag([a, a, 0.01 * a])
        self.x, self.p = x, p
        self.xs = [x.copy() for _ in self.models]
        self.ps = [p.copy() for _ in self.models]
        self.mu = np.full(len(self.models), 1.0 / len(self.models))
        self.time_s = time_s
        self.rejects_in_row = 0
        self._yaw_rad = None
        self.track_velocity_std_mps = math.inf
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
        c, predictions = self._mixed_predictions(time_s)
        x, p = self._combine(c, predictions)
        return TargetEstimate(
            position_ned_m=x[:3],
            velocity_ned_mps=x[3:6],
            acceleration_ned_mps2=x[6:9],
            position_std_m=float(math.sqrt(max(np.trace(p[:3, :3]), 0.0))),
            velocity_std_mps=_horizontal_velocity_std(p),
            age_s=time_s - self.time_s,
            yaw_ned_deg=None if self._yaw_rad is None else math.degrees(self._yaw_rad),
            covariance=p,
            velocity_std_at_fix_mps=_horizontal_velocity_std(self.p),
            model_probabilities=dict(zip(self.models, (float(v) for v in c), strict=True)),
        )


def _horizontal_velocity_std(p: NDArray[np.float64]) -> float:
    """σ of the horizontal velocity, both axes together, from the 9×9 covariance."""
    return float(math.sqrt(max(p[3, 3] + p[4, 4], 0.0)))
