"""Motion models of the ground robot, each a linear (F, Q) over one state [p, v, a] in NED.

All share the 9-state layout, so an interacting multiple model filter can mix them without
conversions; a model that has no acceleration simply drives it to zero.

- constant velocity: a straight-driving robot; a small white acceleration.
- constant acceleration: a robot braking or speeding up; the acceleration persists, white jerk.
- Singer: a manoeuvring robot (a turn's rotating acceleration): the acceleration is a state that
  decays back to zero, with white jerk.  Alone, it was the estimator before the bank (a compromise
  that helps circles and hurts stop-and-go).
- stationary: a robot that stands (parked, or stopped between drives): no velocity, no
  acceleration, its position wandering a little.  In a bank it says quickly that a braking robot
  has stopped, where a moving model's velocity takes a second or more to decay.
- turning: a robot that drives where it heads.  Its acceleration across the track keeps its size
  and turns with the heading; along the track it decays as Singer's.  Linear about the mean's turn
  rate (so F depends on the state); Singer's below 0.3 m/s.

Out of view for long, the mean can instead coast as a ground robot drives (``coast_turning``): its
speed along its track, its heading turning at the rate its acceleration across the track says.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lander.config import EstimatorConfig, MotionModel

Mat = NDArray[np.float64]


def _white_accel_q(sigma: float, dt: float) -> Mat:
    """(p, v) block of a white acceleration of density σ²."""
    s2 = sigma * sigma
    block: Mat = np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
    return s2 * block


def _white_jerk_q(sigma: float, dt: float) -> Mat:
    """(p, v, a) block of a white jerk of density σ²."""
    g2 = sigma * sigma
    block: Mat = np.array(
        [
            [dt**5 / 20.0, dt**4 / 8.0, dt**3 / 6.0],
            [dt**4 / 8.0, dt**3 / 3.0, dt**2 / 2.0],
            [dt**3 / 6.0, dt**2 / 2.0, dt],
        ]
    )
    return g2 * block


def _rotation(angle_rad: float) -> NDArray[np.float64]:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


# slower than this a robot's heading is unknown: neither turning prediction turns it
_MIN_TURN_SPEED_MPS = 0.3


def _track_turn(
    x: NDArray[np.float64], max_turn_rate_rad_s: float
) -> tuple[float, NDArray[np.float64], float] | None:
    """The mean's speed, unit tangent (north, east) and the turn rate its acceleration across the
    track gives (a_across / speed, positive turning right, bounded); None below
    ``_MIN_TURN_SPEED_MPS``."""
    vn, ve = float(x[3]), float(x[4])
    speed = math.hypot(vn, ve)
    if not speed >= _MIN_TURN_SPEED_MPS:
        return None
    t = np.array([vn, ve]) / speed
    across = -float(x[6]) * t[1] + float(x[7]) * t[0]
    return speed, t, max(-max_turn_rate_rad_s, min(max_turn_rate_rad_s, across / speed))


def _turning_f(cfg: EstimatorConfig, dt: float, x: NDArray[np.float64]) -> Mat | None:
    """The turning model's F about the mean ``x``: the horizontal acceleration splits into along
    the track (decaying as Singer's does) and across it, which keeps its size and turns with the
    heading at the rate it turns the velocity (a_across / speed, at most ``max_turn_rate_deg_s``).
    Linear for that turn rate, which the mean gives; None below 0.3 m/s, where the heading is
    unknown."""
    track = _track_turn(x, math.radians(cfg.max_turn_rate_deg_s))
    if track is None:
        return None
    _, t, turn_rate = track
    n = np.array([-t[1], t[0]])
    steps = min(max(1, math.ceil(dt / 0.02)), 50)
    h = dt / steps
    rot = _rotation(turn_rate * h)
    decay = math.exp(-h / cfg.accel_time_constant_s)
    horizontal = np.eye(6)
    for _ in range(steps):
        # one step: along the track the acceleration decays, across it is kept, and both turn
        # with the track (so the next step splits them along the turned heading); p and v
        # integrate the step's mean acceleration
        a_step = rot @ (np.outer(n, n) + decay * np.outer(t, t))
        step = np.eye(6)
        step[0:2, 2:4] = np.eye(2) * h
        step[0:2, 4:6] = 0.25 * h * h * (np.eye(2) + a_step)
        step[2:4, 4:6] = 0.5 * h * (np.eye(2) + a_step)
        step[4:6, 4:6] = a_step
        horizontal = step @ horizontal
        t, n = rot @ t, rot @ n
    f = np.eye(9)
    f[2, 5] = dt
    idx = [0, 1, 3, 4, 6, 7]
    f[np.ix_(idx, idx)] = horizontal
    return f


def transition(
    model: MotionModel, cfg: EstimatorConfig, dt: float, x: NDArray[np.float64] | None = None
) -> tuple[Mat, Mat]:
    """State transition F and process noise Q over ``dt`` seconds (the turning model's F depends
    on the mean ``x``; without one, or slower than it can turn, it is Singer's)."""
    dt = max(dt, 0.0)
    f = np.eye(9)
    q = np.zeros((9, 9))
    f[0:3, 3:6] = np.eye(3) * dt
    turning = _turning_f(cfg, dt, x) if model is MotionModel.TURNING and x is not None else None
    if turning is not None:
        f = turning
        alpha = 1.0 / cfg.accel_time_constant_s  # vertical: as Singer's
        decay = math.exp(-alpha * dt)
        f[2, 8] = (alpha * dt - 1.0 + decay) / (alpha * alpha)
        f[5, 8] = (1.0 - decay) / alpha
        f[8, 8] = decay
        horizontal_accel, horizontal_jerk = cfg.process_accel_std_mps2, cfg.turning_jerk_std_mps3
    elif model is MotionModel.STATIONARY:
        # horizontally the position stays and velocity and acceleration are dropped; vertically
        # as constant velocity (a roof's height hardly moves either way)
        f = np.eye(9)
        f[2, 5] = dt
        f[3, 3] = f[4, 4] = 0.0
        f[6:9, 6:9] = 0.0
        for axis in range(2):
            q[axis, axis] = cfg.stationary_drift_std_mps**2 * dt
        q[np.ix_([2, 5], [2, 5])] = _white_accel_q(cfg.vertical_accel_std_mps2, dt)
        return f, q
    elif model is MotionModel.CONSTANT_VELOCITY:
        f[6:9, 6:9] = 0.0  # no acceleration in this model: whatever was mixed in is dropped
        horizontal_accel, horizontal_jerk = cfg.cv_accel_std_mps2, 0.0
    elif model is MotionModel.CONSTANT_ACCELERATION:
        f[0:3, 6:9] = np.eye(3) * (0.5 * dt * dt)
        f[3:6, 6:9] = np.eye(3) * dt
        horizontal_accel, horizontal_jerk = cfg.cv_accel_std_mps2, cfg.ca_jerk_std_mps3
    else:
        alpha = 1.0 / cfg.accel_time_constant_s
        decay = math.exp(-alpha * dt)
        f[0:3, 6:9] = np.eye(3) * ((alpha * dt - 1.0 + decay) / (alpha * alpha))
        f[3:6, 6:9] = np.eye(3) * ((1.0 - decay) / alpha)
        f[6:9, 6:9] = np.eye(3) * decay
        horizontal_accel, horizontal_jerk = cfg.process_accel_std_mps2, cfg.process_jerk_std_mps3
    for axis in range(3):
        i, j, k = axis, axis + 3, axis + 6
        accel = horizontal_accel if axis < 2 else cfg.vertical_accel_std_mps2
        jerk = horizontal_jerk if axis < 2 else 0.0
        q[np.ix_([i, j], [i, j])] += _white_accel_q(accel, dt)
        if jerk > 0.0:
            idx = [i, j, k]
            q[np.ix_(idx, idx)] += _white_jerk_q(jerk, dt)
    return f, q


def coast_turning(
    x0: NDArray[np.float64],
    dt_s: float,
    along_time_constant_s: float | None,
    max_turn_rate_rad_s: float,
    step_s: float = 0.05,
) -> NDArray[np.float64]:
    """The mean ``dt_s`` past a fix, for a robot that drives where it heads (a coordinated turn).

    The acceleration at the fix splits into along the track, which changes the speed (decaying over
    ``along_time_constant_s``; None keeps it, as the constant-acceleration model does; the speed
    stops at zero, a braking robot does not reverse), and across it, which turns the heading at
    a_across / speed (at most ``max_turn_rate_rad_s``) for the rest of the prediction.  A linear
    model carries a turn's centripetal acceleration in a straight line: a circling robot, out of
    view for seconds, is predicted ever faster along a tangent.  Below 0.3 m/s the heading is
    unknown and the mean is the straight-line one at the speed it has.
    """
    x = np.array(x0, np.float64)
    dt_s = max(dt_s, 0.0)
    track = _track_turn(x, max_turn_rate_rad_s)
    if track is None or dt_s <= 0.0:
        x[0:3] += x[3:6] * dt_s
        x[6:9] = 0.0
        return x
    speed, t, turn_rate = track
    heading = math.atan2(t[1], t[0])
    along0 = float(x[6]) * t[0] + float(x[7]) * t[1]
    n_steps = min(max(1, math.ceil(dt_s / step_s)), 100)  # a long chase: coarser steps, bounded cost
    h = dt_s / n_steps
    pn, pe = float(x[0]), float(x[1])
    along = along0
    for k in range(n_steps):
        if along_time_constant_s is not None:
            along = along0 * math.exp(-(k + 0.5) * h / along_time_constant_s)
        new_speed = max(speed + along * h, 0.0)
        mid_speed, mid_heading = 0.5 * (speed + new_speed), heading + 0.5 * turn_rate * h
        pn += mid_speed * math.cos(mid_heading) * h
        pe += mid_speed * math.sin(mid_heading) * h
        speed, heading = new_speed, heading + turn_rate * h
    if along_time_constant_s is not None:
        along = along0 * math.exp(-dt_s / along_time_constant_s)
    if speed <= 0.0:
        along = 0.0
    c, s = math.cos(heading), math.sin(heading)
    x[0], x[1], x[2] = pn, pe, float(x[2]) + float(x[5]) * dt_s
    x[3], x[4] = speed * c, speed * s
    x[6] = along * c - speed * turn_rate * s
    x[7] = along * s + speed * turn_rate * c
    x[8] = 0.0
    return x
