"""The target estimator's filter bank, judged on a robot's true motion (sim/estimator_eval.py)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from lander.config import EstimatorConfig, MotionModel, SimUgvConfig, UgvPath
from lander.estimation.models import coast_turning
from lander.estimation.target import TargetFilter
from lander.sim.estimator_eval import track_errors
from tests.sim_models import with_untuned_ekf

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


STANDING_BANK = EstimatorConfig(
    models=[MotionModel.STATIONARY, MotionModel.SINGER], stationary_drift_std_mps=0.05, model_sojourn_s=2.0
)
ST = str(MotionModel.STATIONARY)


def test_the_stationary_model_says_a_braking_robot_has_stopped_within_half_a_second() -> None:
    """Stop-and-go at 3 m/s² (stopped from 3.67 s to 6 s): the stationary model holds the bank
    within 0.5 s of the stop and while the robot stands, and lets go within 0.4 s of the start;
    driving, it stays out."""
    e = track_errors(STANDING_BANK, BRAKING, seed=0, duration_s=9.0, frame_drop_prob=0.0)
    at = {round(t, 2): p for t, _, _, p in e.series}

    def prob(t: float) -> float:
        return at[min(at, key=lambda k: abs(k - t))][ST]

    assert max(prob(t) for t in np.arange(1.0, 3.0, 1 / 30)) < 0.2  # driving
    assert all(prob(t) > 0.8 for t in np.arange(4.2, 6.0, 1 / 30))  # standing, from 0.5 s after the stop
    assert prob(6.4) < 0.5  # driving off again


def test_the_stationary_model_holds_a_standing_pad_still() -> None:
    """F keeps the horizontal position and drops velocity and acceleration; Q lets the position
    wander by the drift density only."""
    from lander.estimation.models import transition

    cfg = EstimatorConfig(stationary_drift_std_mps=0.05)
    f, q = transition(MotionModel.STATIONARY, cfg, 0.5)
    x = np.array([1.0, 2.0, -0.3, 2.0, -1.0, 0.0, 3.0, 1.0, 0.0])
    y = f @ x
    assert y[:2] == pytest.approx([1.0, 2.0]) and y[3:5] == pytest.approx([0.0, 0.0])
    assert y[6:9] == pytest.approx([0.0, 0.0, 0.0])
    assert q[0, 0] == pytest.approx(0.05**2 * 0.5) and q[3, 3] == 0.0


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


def test_the_turning_model_follows_a_circle_closer_than_singer_and_a_straight_line_as_well() -> None:
    """On a 3 m/s circle of 5 m radius Singer's decaying acceleration trails the rotating one; the
    turning model keeps its size and turns it (bench/estimator.py: 0.188 -> 0.126 m/s RMS).  On a
    straight line it must not invent a turn."""
    turning = EstimatorConfig(models=[MotionModel.TURNING])
    singer = EstimatorConfig(models=[MotionModel.SINGER])

    def rms(cfg: EstimatorConfig, ugv: SimUgvConfig) -> float:
        return float(np.mean([track_errors(cfg, ugv, s, duration_s=15.0).rms_velocity_mps for s in range(3)]))

    circle = SimUgvConfig(path=UgvPath.CIRCLE, speed_mps=3.0, circle_radius_m=5.0)
    straight = SimUgvConfig(path=UgvPath.STRAIGHT, speed_mps=3.0)
    assert rms(turning, circle) < 0.8 * rms(singer, circle)
    assert rms(turning, straight) <= rms(singer, straight)


def test_the_turning_model_turns_its_acceleration_with_the_track() -> None:
    """Its F about a mean driving north at 3 m/s, accelerating 1.8 m/s² east (a 0.6 rad/s turn):
    a second on, the acceleration has turned 0.6 rad and kept its size, and the velocity its."""
    from lander.estimation.models import transition

    cfg = EstimatorConfig(models=[MotionModel.TURNING])
    x = np.zeros(9)
    x[3], x[7] = 3.0, 1.8
    f, q = transition(MotionModel.TURNING, cfg, 1.0, x)
    x1 = f @ x
    assert math.hypot(x1[6], x1[7]) == pytest.approx(1.8, rel=1e-6)
    assert math.atan2(-x1[6], x1[7]) == pytest.approx(0.6, abs=1e-6)  # east, turning to the north's left
    assert math.hypot(x1[3], x1[4]) == pytest.approx(3.0, rel=0.03)
    assert np.all(np.isfinite(q)) and np.all(np.linalg.eigvalsh(q) > -1e-12)
    # too slow to have a heading: Singer's
    slow = x.copy()
    slow[3] = 0.1
    assert np.allclose(
        transition(MotionModel.TURNING, cfg, 1.0, slow)[0], transition(MotionModel.SINGER, cfg, 1.0)[0]
    )


def test_a_long_prediction_coasts_at_the_velocity_reached_past_the_horizon() -> None:
    """A pad seen speeding up (0.5 s at 2 m/s², from 7 m/s) and then lost: within the horizon the
    prediction carries the acceleration as before; past it, the velocity holds and the position
    moves on at that velocity, while without a horizon the acceleration keeps changing it."""

    def filt(horizon_s: float | None) -> TargetFilter:
        f = TargetFilter(EstimatorConfig(models=[MotionModel.SINGER], accel_horizon_s=horizon_s))
        rng = np.random.default_rng(3)
        for k in range(31):  # 7 m/s, then 2 m/s² from t = 0.5 s
            t = k / 30
            x = 7.0 * t + (t > 0.5) * (t - 0.5) ** 2
            f.update(t, np.array([x, 0.0, -0.3]) + rng.normal(0, 0.01, 3), np.eye(3) * 1e-4, 0.0)
        return f

    coasting, carried = filt(0.5), filt(None)
    last_s = 1.0
    # inside the horizon both predict the same
    a, b = coasting.estimate(last_s + 0.4), carried.estimate(last_s + 0.4)
    assert a is not None and b is not None
    np.testing.assert_allclose(a.position_ned_m, b.position_ned_m, atol=1e-9)
    assert a.acceleration_ned_mps2 is not None and a.acceleration_ned_mps2[0] > 0.5  # it saw the push
    # past it, the coasting one holds the velocity it reached at the horizon
    at_horizon = coasting.estimate(last_s + 0.5)
    late, later = coasting.estimate(last_s + 3.0), coasting.estimate(last_s + 6.0)
    assert at_horizon is not None and late is not None and later is not None
    np.testing.assert_allclose(late.velocity_ned_mps, at_horizon.velocity_ned_mps, atol=1e-9)
    assert late.acceleration_ned_mps2 is not None and not late.acceleration_ned_mps2.any()
    np.testing.assert_allclose(
        later.position_ned_m - late.position_ned_m, 3.0 * late.velocity_ned_mps, atol=1e-9
    )
    # the model's own prediction keeps accelerating: a different velocity by then
    carried_late = carried.estimate(last_s + 3.0)
    assert carried_late is not None
    assert carried_late.velocity_ned_mps[0] - late.velocity_ned_mps[0] > 0.2
    # the uncertainty grows the same either way: only the mean coasts
    assert late.position_std_m == pytest.approx(carried_late.position_std_m)


def test_a_glimpse_after_a_long_chase_leaves_the_velocity_unsure_but_the_track_remembers_it() -> None:
    """A pad followed for 1 s at 10 m/s, then out of view for 15 s, then one fix: the estimate's
    velocity σ at that fix is far above what the track had (one fix moves the position, it does
    not measure a velocity); the track's best σ is kept for the pursuit, and a new track forgets it."""
    f = TargetFilter(EstimatorConfig(models=[MotionModel.SINGER]))
    rng = np.random.default_rng(5)
    for k in range(31):
        t = k / 30
        f.update(t, np.array([10.0 * t, 0.0, -0.3]) + rng.normal(0, 0.02, 3), np.eye(3) * 4e-4, 0.0)
    followed = f.estimate(1.0)
    assert followed is not None
    assert f.track_velocity_std_mps == pytest.approx(followed.velocity_std_at_fix_mps)
    assert f.track_velocity_std_mps < 0.5
    f.update(16.0, np.array([160.0, 1.0, -0.3]), np.eye(3) * 4e-4, 0.0)
    glimpsed = f.estimate(16.0)
    assert glimpsed is not None
    assert glimpsed.velocity_std_at_fix_mps > 5.0 * f.track_velocity_std_mps
    assert f.track_velocity_std_mps == pytest.approx(followed.velocity_std_at_fix_mps)
    f.reset()
    assert f.track_velocity_std_mps == math.inf


def test_coasting_turning_follows_a_circle_and_a_brake_stops() -> None:
    """The ground robot's coast: on a circle (3 m/s, 5 m radius: 1.8 m/s² across the track) it
    stays on the circle at 3 m/s; a robot braking at 3 m/s² from 2 m/s stops after 0.67 m and
    does not reverse; without acceleration it drives straight; slower than 0.3 m/s, straight."""
    x0 = np.zeros(9)
    x0[3], x0[7] = 3.0, 3.0**2 / 5.0  # heading north, turning east
    for t in (1.0, 3.0, 5.0):
        x = coast_turning(x0, t, None, math.radians(60.0))
        angle = 3.0 * t / 5.0
        np.testing.assert_allclose(x[:2], [5.0 * math.sin(angle), 5.0 * (1.0 - math.cos(angle))], atol=1e-3)
        assert math.hypot(x[3], x[4]) == pytest.approx(3.0)
        assert math.hypot(x[6], x[7]) == pytest.approx(1.8)  # still the centripetal acceleration
    capped = coast_turning(x0, 5.0, None, math.radians(10.0))  # turning at most 10°/s
    assert math.degrees(math.atan2(capped[4], capped[3])) == pytest.approx(50.0)
    brake = np.zeros(9)
    brake[3], brake[6] = 2.0, -3.0
    stopped = coast_turning(brake, 2.0, None, 1.0)
    assert stopped[0] == pytest.approx(2.0**2 / (2 * 3.0), abs=0.01) and stopped[3] == 0.0
    assert stopped[6] == 0.0  # a stopped robot has no acceleration left
    straight = np.zeros(9)
    straight[3:5] = (1.0, 1.0)
    np.testing.assert_allclose(coast_turning(straight, 2.0, 1.5, 1.0)[:2], [2.0, 2.0], atol=1e-9)
    slow = np.zeros(9)
    slow[3], slow[7] = 0.2, 1.0
    np.testing.assert_allclose(coast_turning(slow, 2.0, 1.5, 1.0)[:2], [0.4, 0.0], atol=1e-9)


def test_a_circling_pad_out_of_view_is_predicted_on_its_circle_not_along_a_tangent() -> None:
    """Tracked on a 3 m/s circle of 5 m radius and then lost for 3 s: the model's own prediction
    carries the centripetal acceleration in a straight line, speeding the pad up and putting it
    metres off; coasting as a turning robot keeps it nearer the truth and nearer its speed."""

    def lost_for(after_s: float | None) -> tuple[float, float]:
        f = TargetFilter(EstimatorConfig(models=[MotionModel.SINGER], coast_turning_after_s=after_s))
        rng = np.random.default_rng(5)
        omega, radius = 3.0 / 5.0, 5.0
        for k in range(91):  # 3 s of fixes at 30 Hz
            th = omega * k / 30
            p = np.array([radius * math.sin(th), radius * (1 - math.cos(th)), -0.3])
            f.update(k / 30, p + rng.normal(0, 0.01, 3), np.eye(3) * 1e-4, 0.0)
        est = f.estimate(6.0)
        assert est is not None
        th = omega * 6.0
        truth = np.array([radius * math.sin(th), radius * (1 - math.cos(th))])
        return float(np.hypot(*(est.position_ned_m[:2] - truth))), float(np.hypot(*est.velocity_ned_mps[:2]))

    linear_off_m, linear_speed = lost_for(None)
    turning_off_m, turning_speed = lost_for(0.25)
    # measured: 5.7 m off at 3.8 m/s, against 2.5 m at 3.4 m/s (the filter's acceleration lags the
    # turning one by about a quarter, so the predicted turn is slower than the robot's)
    assert linear_off_m > 5.0 and linear_speed > 3.6
    assert turning_off_m < 0.5 * linear_off_m and abs(turning_speed - 3.0) < 0.5 * (linear_speed - 3.0) + 0.05


def _velocity_error_run(
    error_at: Callable[[float], tuple[float, float]], jump_at_s: float | None = None, seconds: float = 6.0
) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """An autopilot at 50 Hz whose velocity is off by error_at(t) while GNSS holds its position on the
    truth (0.5 mm noise); the vehicle circles at 2 m/s.  Returns (t, observed, true error)."""
    from lander.config import VelocityErrorConfig
    from lander.estimation.velocity_error import VelocityErrorObserver

    observer = VelocityErrorObserver(VelocityErrorConfig(enabled=True))
    rng = np.random.default_rng(3)
    out = []
    for i in range(int(seconds * 50)):
        t = i / 50.0
        w = 0.4
        p_true = np.array([5.0 * math.cos(w * t), 5.0 * math.sin(w * t), -4.0])
        v_true = np.array([-2.0 * math.sin(w * t), 2.0 * math.cos(w * t), 0.0])
        b = np.array([*error_at(t), 0.0])
        p = p_true + rng.normal(0.0, 0.0005, 3)
        if jump_at_s is not None and t >= jump_at_s:
            p = p + np.array([3.0, -2.0, 0.0])  # the estimate resets
        out.append((t, observer.update(t, p, v_true + b), b))
    return out


def test_the_autopilots_velocity_error_is_observed_from_its_position() -> None:
    run = _velocity_error_run(lambda t: (0.3, -0.2) if t < 3.0 else (-0.1, 0.25))
    settled = [(obs, b) for t, obs, b in run if 1.5 <= t < 3.0 or t >= 4.5]
    worst = max(float(np.linalg.norm(obs - b)) for obs, b in settled)
    assert worst < 0.02
    assert all(obs[2] == 0.0 for _, obs, _ in run)  # horizontal only


def test_a_position_reset_is_not_taken_for_a_velocity_error() -> None:
    run = _velocity_error_run(lambda t: (0.2, 0.0), jump_at_s=3.0)
    after = [float(np.linalg.norm(obs - b)) for t, obs, b in run if t >= 3.0]
    assert max(after) < 0.02  # the jump restarted the integral, the error estimate kept


def test_the_observed_velocity_error_is_bounded_and_off_unless_asked() -> None:
    from lander.config import VelocityErrorConfig
    from lander.estimation.velocity_error import VelocityErrorObserver

    bounded = VelocityErrorObserver(VelocityErrorConfig(enabled=True, max_mps=0.5))
    off = VelocityErrorObserver(VelocityErrorConfig())
    for i in range(300):
        t = i / 50.0
        p, v = np.zeros(3), np.array([3.0, 0.0, 0.0])  # says it moves, never does
        assert float(np.linalg.norm(bounded.update(t, p, v))) <= 0.5 + 1e-12
        assert not np.any(off.update(t, p, v))
    assert float(np.linalg.norm(bounded.error_ned_mps())) == pytest.approx(0.5)


def test_in_closed_loop_the_observer_follows_the_simulated_autopilots_velocity_error() -> None:
    """The 2 m/s circle (the observer on in the mission): the error it reads is the simulated
    EKF's, and what leaves lander is the controller's setpoint plus that error."""
    from pathlib import Path

    from lander.config import load_mission
    from lander.sim.lockstep import run_landing

    # against an error the size of SIH's untuned EKF2's, where reading it pays; the tuned one
    # (0.12 m/s per axis) is near the floor the 0.02 m position noise leaves the observer
    mission = with_untuned_ekf(
        load_mission(Path(__file__).resolve().parents[1] / "missions/hard_circle_2mps.yaml")
    )
    assert mission.estimator.autopilot_velocity_error.enabled
    misses, truths, added = [], [], []

    def watch(inputs: Any, out: Any, world: Any) -> None:
        seen = out.record.velocity_error_ne_mps
        if seen is None or world.quad.state.on_ground or inputs.time_s < 2.0:
            return
        truth = world.estimator_velocity_error()[:2]
        misses.append(np.hypot(*(np.asarray(seen) - truth)))
        truths.append(np.hypot(*truth))
        if out.setpoint is not None and out.record.control is not None:
            sent = np.asarray(out.setpoint.velocity_ned_mps[:2]) - np.asarray(
                out.record.control.velocity_ned_mps[:2]
            )
            added.append(np.hypot(*(sent - np.asarray(seen))))

    result = run_landing(mission, seed=0, on_tick=watch)
    assert result.outcome == "landed"
    rms_miss = float(np.sqrt(np.mean(np.square(misses))))
    rms_truth = float(np.sqrt(np.mean(np.square(truths))))
    assert rms_miss < 0.75 * rms_truth  # measured 0.16 against 0.25 m/s (the 0.02 m position noise)
    assert added and max(added) < 1e-9  # and it is what the setpoint carries over the controller's


def test_a_telemetry_gap_restarts_the_observer_and_keeps_its_estimate() -> None:
    from lander.config import VelocityErrorConfig
    from lander.estimation.velocity_error import VelocityErrorObserver

    observer = VelocityErrorObserver(VelocityErrorConfig(enabled=True))
    for i in range(200):  # 4 s at 50 Hz, reported 0.2 m/s north while standing still
        observer.update(i / 50.0, np.zeros(3), np.array([0.2, 0.0, 0.0]))
    before = observer.error_ned_mps()
    assert before[0] == pytest.approx(0.2, abs=0.01)
    # the link is out for 2 s while the position moved 3 m: no velocity error explains that
    after = observer.update(6.0, np.array([3.0, 0.0, 0.0]), np.array([0.2, 0.0, 0.0]))
    assert np.allclose(after, before)
    assert np.isfinite(observer.update(6.02, np.array([3.0, 0.0, 0.0]), np.array([0.2, 0.0, 0.0]))).all()


def _gnss_run(
    error_ne_mps: tuple[float, float], seconds: float, gnss_until_s: float | None = None
) -> list[tuple[float, np.ndarray]]:
    """50 Hz telemetry reporting the true velocity plus ``error_ne_mps``; an 8 Hz receiver
    reporting it with PX4 SIH's 0.07 m/s noise (until ``gnss_until_s``)."""
    from lander.config import VelocityErrorConfig
    from lander.estimation.velocity_error import make_velocity_error_observer
    from lander.frames import Attitude
    from lander.telemetry import FlightMode, LandedState, Telemetry

    observer = make_velocity_error_observer(VelocityErrorConfig(enabled=True, source="gnss"))
    rng = np.random.default_rng(5)
    fix: tuple[float, tuple[float, float]] | None = None
    out = []
    for i in range(int(seconds * 50)):
        t = i / 50.0
        v_true = np.array([1.0 * math.cos(0.5 * t), 0.5, 0.0])
        if (gnss_until_s is None or t < gnss_until_s) and (fix is None or t - fix[0] >= 0.125 - 1e-9):
            g = v_true[:2] + rng.normal(0.0, 0.07, 2)
            fix = (t, (float(g[0]), float(g[1])))
        tel = Telemetry(
            time_s=t,
            position_ned_m=(0.0, 0.0, -4.0),
            velocity_ned_mps=(v_true[0] + error_ne_mps[0], v_true[1] + error_ne_mps[1], 0.0),
            attitude=Attitude(0.0, 0.0, 0.0),
            armed=True,
            landed_state=LandedState.IN_AIR,
            flight_mode=FlightMode.OFFBOARD,
            gnss_velocity_ne_mps=None if fix is None else fix[1],
            gnss_time_s=None if fix is None else fix[0],
        )
        out.append((t, observer.observe(tel)))
    return out


def test_the_autopilots_velocity_error_is_read_against_the_receivers_velocity() -> None:
    run = _gnss_run((0.25, -0.15), seconds=12.0)
    settled = np.array([e[:2] for t, e in run if t >= 1.5])
    assert np.abs(settled.mean(axis=0) - (0.25, -0.15)).max() < 0.03
    # the receiver's noise, low-passed over 0.25 s: measured 0.02-0.03 m/s per axis
    assert float(np.abs(settled - (0.25, -0.15)).max()) < 0.12
    assert all(e[2] == 0.0 for _, e in run)


def test_without_fresh_receiver_velocity_the_read_error_decays_to_nothing() -> None:
    run = _gnss_run((0.3, 0.0), seconds=6.0, gnss_until_s=3.0)
    at = {round(t, 2): e for t, e in run}
    assert at[2.98][0] == pytest.approx(0.3, abs=0.06)
    assert at[3.5][0] == pytest.approx(at[2.98][0], abs=1e-9)  # held while the last fix is young
    assert abs(at[5.98][0]) < 0.02  # then let go: the autopilot's own velocity is trusted again


def test_in_closed_loop_the_receiver_reads_the_simulated_error_closer_than_the_position() -> None:
    """The 2 m/s circle, both observers on the same seed: the simulated EKF's error as each reads it."""
    from pathlib import Path

    from lander.config import load_mission
    from lander.sim.lockstep import run_landing

    base = load_mission(Path(__file__).resolve().parents[1] / "missions/hard_circle_2mps.yaml")
    rms: dict[str, float] = {}
    for source in ("position", "gnss"):
        cfg = base.estimator.autopilot_velocity_error.model_copy(update={"source": source})
        mission = base.model_copy(
            update={"estimator": base.estimator.model_copy(update={"autopilot_velocity_error": cfg})}
        )
        misses: list[float] = []

        def watch(inputs: Any, out: Any, world: Any, misses: list[float] = misses) -> None:
            seen = out.record.velocity_error_ne_mps
            if seen is not None and not world.quad.state.on_ground and inputs.time_s >= 2.0:
                misses.append(float(np.hypot(*(np.asarray(seen) - world.estimator_velocity_error()[:2]))))

        assert run_landing(mission, seed=0, on_tick=watch).outcome == "landed"
        rms[source] = float(np.sqrt(np.mean(np.square(misses))))
    assert rms["gnss"] < 0.85 * rms["position"], rms  # measured 0.112 against 0.156 m/s


def test_the_ground_velocity_is_the_slope_of_the_pad_offsets_and_bridges_no_gap() -> None:
    from lander.estimation.ground_velocity import GroundVelocityWindow

    rng = np.random.default_rng(3)
    window = GroundVelocityWindow(0.2)
    vehicle_mps = np.array([0.3, -0.2, 0.1])
    pad = np.array([1.0, 2.0, 3.0])
    errors, sds = [], []
    for k in range(120):
        t = k / 30.0
        offset = pad - vehicle_mps * t + rng.normal(0.0, 0.004, 3)
        window.add(t, offset)
        ground = window.velocity()
        if k < 3:
            assert ground is None  # fewer than four fixes: no slope
            continue
        assert ground is not None
        if k >= 7:  # a full window: stamped at its middle
            assert ground.time_s == pytest.approx(t - 0.1, abs=0.02)
        errors.append(ground.velocity_ned_mps - vehicle_mps)
        sds.append(ground.sd_mps)
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    assert np.all(rms < 0.06), rms
    # the reported scatter is the slope's: within a factor two of what it is
    assert 0.5 < float(np.median(sds)) / float(np.sqrt(np.mean(rms[:2] ** 2))) < 2.0
    window.add(4.5, pad)  # after a gap: a new window, no slope across it
    assert window.velocity() is None
    window.add(4.6, np.array([np.nan, 0.0, 0.0]))  # a non-finite fix is left out
    assert window.velocity() is None
