"""How well the target estimator follows the robot's true motion, away from the control loop.

The robot of a mission drives its path; fixes of its pad arrive at the camera rate with the
latency, frame drops and noise of a detection, and the filter is asked for the pad's position and
velocity at every tick, as the pipeline asks it.  The errors against the robot's truth, per tick,
are what a change of motion model is judged on (docs/results.md); closed-loop landings are judged
by the campaign.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lander.config import EstimatorConfig, SimUgvConfig
from lander.estimation.target import TargetFilter
from lander.sim.robot import GroundRobot


@dataclass(frozen=True, slots=True)
class EstimatorErrors:
    rms_position_m: float
    rms_velocity_mps: float
    p95_position_m: float
    p95_velocity_mps: float
    ticks: int
    # per tick: time, position error, velocity error, the model probabilities
    series: list[tuple[float, float, float, dict[str, float]]] = field(default_factory=list)


def track_errors(
    estimator: EstimatorConfig,
    ugv: SimUgvConfig,
    seed: int,
    duration_s: float = 30.0,
    frame_rate_hz: float = 30.0,
    tick_rate_hz: float = 30.0,
    latency_s: float = 0.06,
    position_noise_m: float = 0.02,
    frame_drop_prob: float = 0.1,
    physics_rate_hz: float = 120.0,
) -> EstimatorErrors:
    """Run the filter on noisy fixes of a robot's path; errors of what the pipeline would read."""
    rng = np.random.default_rng(seed)
    robot = GroundRobot(ugv)
    filt = TargetFilter(estimator)
    dt = 1.0 / physics_rate_hz
    truth: list[tuple[float, np.ndarray, np.ndarray]] = []
    pending: list[tuple[float, float, np.ndarray]] = []  # (available at, captured at, fix)
    next_frame = next_tick = 0.0
    series: list[tuple[float, float, float, dict[str, float]]] = []
    t = 0.0
    cov = np.eye(3) * position_noise_m**2
    while t < duration_s:
        robot.step(dt)
        t = robot.time_s
        pad = robot.pad_center_ned_m()
        vel = np.array([*robot.velocity_ne_mps(), 0.0])
        truth.append((t, pad, vel))
        if t >= next_frame:
            next_frame += 1.0 / frame_rate_hz
            if rng.random() >= frame_drop_prob:
                z = pad + rng.normal(0.0, position_noise_m, 3)
                pending.append((t + latency_s, t, z))
        while pending and pending[0][0] <= t:
            _, captured, z = pending.pop(0)
            filt.update(captured, z, cov, 0.0)
        if t >= next_tick:
            next_tick += 1.0 / tick_rate_hz
            est = filt.estimate(t)
            if est is None:
                continue
            pe = float(np.hypot(*(est.position_ned_m[:2] - pad[:2])))
            ve = float(np.hypot(*(est.velocity_ned_mps[:2] - vel[:2])))
            probs = {str(k): v for k, v in (est.model_probabilities or {}).items()}
            series.append((t, pe, ve, probs))
    if not series:
        return EstimatorErrors(math.nan, math.nan, math.nan, math.nan, 0, series)
    settled = [s for s in series if s[0] >= 1.0] or series  # after the first second of track
    pos = np.array([s[1] for s in settled])
    vel_err = np.array([s[2] for s in settled])
    return EstimatorErrors(
        rms_position_m=float(np.sqrt(np.mean(pos**2))),
        rms_velocity_mps=float(np.sqrt(np.mean(vel_err**2))),
        p95_position_m=float(np.percentile(pos, 95)),
        p95_velocity_mps=float(np.percentile(vel_err, 95)),
        ticks=len(settled),
        series=series,
    )
