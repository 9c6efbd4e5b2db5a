"""The target estimator's filter bank, judged on a robot's true motion (sim/estimator_eval.py)."""

from __future__ import annotations

import numpy as np
import pytest

from lander.config import EstimatorConfig, MotionModel, SimUgvConfig, UgvPath
from lander.estimation.target import TargetFilter
from lander.sim.estimator_eval import track_errors

CV = str(MotionModel.CONSTANT_VELOCITY)
CA = str(MotionModel.CONSTANT_ACCELERATION)
BANK = EstimatorConfig(
    models=[MotionModel.CONSTANT_VELOCITY, MotionModel.CONSTANT_ACCELERATION, MotionModel.SINGER]
)
BRAKING = SimUgvConfig(path=UgvPath.STOP_AND_GO, speed_mps=2.0, accel_mps2=3.0, stop_go_period_s=6.0)


def test_the_bank_switches_to_constant_acceleration_when_the_robot_brakes() -> None:
    """Stop-and-go at 3 m/s²: it drives 3 s, brakes at t = 3 s (stopped by 3.67 s), starts at 6 s.
    Cruising or standing, constant velocity holds the bank; within half a second of the brake
    the constant-acceleration model takes over; once stopped, constant velocity again."""
    e = track_errors(BANK, BRAKING, seed=0, duration_s=9.0, frame_drop_prob=0.0)
    at = {round(t, 2): p for t, _, _, p in e.series}

    def prob(t: float, model: str) -> float:
        key = min(at, key=lambda k: abs(k - t))
        return at[key][model]

    assert prob(2.5, CV) > 0.8  # cruising at 2 m/s
    braking = [prob(3.0 + dt, CA) for dt in np.arange(0.1, 0.6, 1 / 30)]
    assert max(braking) > 0.6 and max(braking) > max(prob(3.0 + dt, CV) for dt in np.arange(0.4, 0.6, 1 / 30))
    assert prob(5.5, CV) > 0.8  # standing still
    starting = [prob(6.0 + dt, CA) for dt in np.arange(0.1, 0.6, 1 / 30)]
    assert max(starting) > 0.6


def test_a_single_model_bank_is_the_plain_filter() -> None:
    f = TargetFilter(EstimatorConfig(models=[MotionModel.SINGER]))
    rng = np.random.default_rng(1)
    for k in range(60):
        f.update(k / 30, np.array([0.1 * k / 30, 0.0, -0.3]) + rng.normal(0, 0.02, 3), np.eye(3) * 4e-4, 0.0)
    est = f.estimate(2.0)
    assert est is not None and est.model_probabilities == {MotionModel.SINGER: pytest.approx(1.0)}


@pytest.mark.parametrize(
    ("ugv", "max_ratio"),
    [
        (SimUgvConfig(path=UgvPath.STRAIGHT, speed_mps=7.0), 0.6),  # the bank is sure it is straight
        (BRAKING, 1.05),  # and no worse than the Singer filter when it brakes
        (SimUgvConfig(path=UgvPath.CIRCLE, speed_mps=3.0, circle_radius_m=5.0), 1.1),
    ],
)
def test_bank_velocity_error_against_the_singer_filter(ugv: SimUgvConfig, max_ratio: float) -> None:
    def rms(cfg: EstimatorConfig) -> float:
        return float(np.mean([track_errors(cfg, ugv, s, duration_s=15.0).rms_velocity_mps for s in range(3)]))

    bank, singer = rms(BANK), rms(EstimatorConfig(models=[MotionModel.SINGER]))
    assert bank <= max_ratio * singer, (bank, singer)
