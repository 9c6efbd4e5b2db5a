"""Motion models of the ground robot, each a linear (F, Q) over one state [p, v, a] in NED.

All share the 9-state layout, so an interacting multiple model filter can mix them without
conversions; a model that has no acceleration simply drives it to zero.

- constant velocity: a straight-driving robot; a small white acceleration.
- constant acceleration: a robot braking or speeding up; the acceleration persists, white jerk.
- Singer: a manoeuvring robot (a turn's rotating acceleration): the acceleration is a state that
  decays back to zero, with white jerk.  Alone, it was the estimator before the bank (a compromise
  that helps circles and hurts stop-and-go).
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
    return s2 * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])


def _white_jerk_q(sigma: float, dt: float) -> Mat:
    """(p, v, a) block of a white jerk of density σ²."""
    g2 = sigma * sigma
    return g2 * np.array(
        [
            [dt**5 / 20.0, dt**4 / 8.0, dt**3 / 6.0],
            [dt**4 / 8.0, dt**3 / 3.0, dt**2 / 2.0],
            [dt**3 / 6.0, dt**2 / 2.0, dt],
        ]
    )


def transition(model: MotionModel, cfg: EstimatorConfig, dt: float) -> tuple[Mat, Mat]:
    """State transition F and process noise Q over ``dt`` seconds."""
    dt = max(dt, 0.0)
    f = np.eye(9)
    q = np.zeros((9, 9))
    f[0:3, 3:6] = np.eye(3) * dt
    if model is MotionModel.CONSTANT_VELOCITY:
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
