from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lander.config import CameraConfig, ControllerConfig, EstimatorConfig, GuardConfig, MountConfig
from lander.control.contact import ContactDetector, OnTheRoof, SinkRate
from lander.control.landing import (
    LandingController,
    along_track_accel_mps2,
    final_descent_speed_mps,
    final_descent_time_s,
    predicted_miss_m,
)
from lander.control.view import wide_axis_heading_deg, wide_axis_yaw_deg
from lander.estimation.target import TargetFilter

CFG = ControllerConfig()
anyfloat = st.floats(allow_nan=True, allow_infinity=True, width=64)
bounded = st.floats(-1e4, 1e4)


@settings(max_examples=300, deadline=None)
@given(st.lists(anyfloat, min_size=12, max_size=12), st.floats(0.0, 0.5), st.floats(0.0, 1.0))
def test_setpoints_are_finite_and_bounded(values: list[float], dt: float, weight: float) -> None:
    ctrl = LandingController(CFG)
    arr = np.array(values)
    with np.errstate(invalid="ignore", over="ignore"):  # NaN and inf inputs are the point here
        out = ctrl.track(arr[0:3], arr[3:6], arr[6:9], arr[9:12], float(values[0]), dt, weight)
    v = out.velocity_ned_mps
    assert all(math.isfinite(c) for c in v)
    assert math.hypot(v[0], v[1]) <= CFG.max_horizontal_speed_mps + 1e-9
    assert -CFG.max_climb_speed_mps - 1e-9 <= v[2] <= CFG.max_descent_speed_mps + 1e-9


@settings(max_examples=100, deadline=None)
@given(st.lists(bounded, min_size=12, max_size=12))
def test_both_axes_are_controlled(values: list[float]) -> None:
    # An error purely east gives an east command, purely north a north one (no x-twice-y-never bug).
    for axis in (0, 1):
        ctrl = LandingController(CFG)
        pad = np.zeros(3)
        pad[axis] = 1.0
        out = ctrl.track(np.zeros(3), np.zeros(3), pad, np.zeros(3), 0.0, 0.05)
        assert out.velocity_ned_mps[axis] > 0.0
        assert abs(out.velocity_ned_mps[1 - axis]) < 1e-12


def test_estimator_learns_the_robot_velocity() -> None:
    f = TargetFilter(EstimatorConfig())
    rng = np.random.default_rng(0)
    velocity = np.array([2.0, -1.0, 0.0])
    for k in range(90):
        t = k / 30.0
        z = np.array([1.0, 2.0, -0.28]) + velocity * t + rng.normal(0, 0.03, 3)
        f.update(t, z, np.eye(3) * 0.03**2, 0.0)
    est = f.estimate(3.0)
    assert est is not None
    assert np.allclose(est.velocity_ned_mps[:2], velocity[:2], atol=0.25)
    # predicting through a dropout follows the motion
    later = f.estimate(4.0)
    assert later is not None
    # (within 0.35 m after a 1 s dropout: the acceleration state picks up some of the noise)
    assert np.allclose(later.position_ned_m[:2], (np.array([1.0, 2.0]) + velocity[:2] * 4.0), atol=0.35)
    assert later.age_s > est.age_s


def test_estimator_gates_outliers_then_resets_on_a_real_jump() -> None:
    cfg = EstimatorConfig()
    f = TargetFilter(cfg)
    for k in range(30):
        f.update(k / 30.0, np.array([0.0, 0.0, -0.28]), np.eye(3) * 1e-4, 0.0)
    res = f.update(1.0, np.array([3.0, 0.0, -0.28]), np.eye(3) * 1e-4, 0.0)
    assert not res.accepted
    est = f.estimate(1.0)
    assert est is not None and abs(est.position_ned_m[0]) < 0.05
    resets = [
        f.update(1.0 + k / 30.0, np.array([3.0, 0.0, -0.28]), np.eye(3) * 1e-4, 0.0) for k in range(1, 6)
    ]
    assert any(r.reset for r in resets)
    est = f.estimate(1.2)
    assert est is not None and abs(est.position_ned_m[0] - 3.0) < 0.05


def test_a_fresh_track_does_not_lunge_at_where_the_pad_was_seen() -> None:
    # A pad 2 m south driving north: its velocity not yet known (weight 0), the position term
    # runs at `uncertain_position_gain` of what it will once the velocity is trusted.
    pad, zero = np.array([-2.0, 0.0, 0.0]), np.zeros(3)
    fresh = LandingController(CFG).track(zero, zero, pad, np.array([2.0, 0.0, 0.0]), 0.0, 1.0, 0.0)
    trusted = LandingController(CFG).track(zero, zero, pad, zero, 0.0, 1.0, 1.0)
    assert trusted.velocity_ned_mps[0] < -1.0  # towards the pad, at full gain
    ratio = fresh.velocity_ned_mps[0] / trusted.velocity_ned_mps[0]
    assert ratio == pytest.approx(CFG.uncertain_position_gain, abs=1e-9)


def test_final_descent_slows_to_the_contact_speed_before_the_feet_touch() -> None:
    c = ControllerConfig()
    heights_m = np.linspace(2.0, 0.0, 201)
    speeds = [final_descent_speed_mps(c, h) for h in heights_m]
    assert max(speeds) == pytest.approx(c.commit_speed_mps)
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(speeds))  # never speeds up
    contact_h = c.landing_gear_height_m + c.vertical_response_s * c.contact_speed_mps
    assert final_descent_speed_mps(c, contact_h) == pytest.approx(c.contact_speed_mps)
    assert final_descent_speed_mps(c, 0.0) == pytest.approx(c.contact_speed_mps)
    # descending fast, the setpoint slows a response time earlier
    assert final_descent_speed_mps(c, 0.6, down_mps=1.2) < final_descent_speed_mps(c, 0.6)
    # no vertical speed or height known: the slow end, never NaN
    assert final_descent_speed_mps(c, 0.6, down_mps=math.nan) == c.contact_speed_mps
    assert final_descent_speed_mps(c, math.nan) == c.contact_speed_mps


def test_thesis_constant_speed_descent_is_the_contact_speed_at_the_commit_speed() -> None:
    c = ControllerConfig(contact_speed_mps=1.2)
    assert all(final_descent_speed_mps(c, h) == pytest.approx(1.2) for h in (0.7, 0.3, 0.0))
    assert final_descent_time_s(c, 0.7) == pytest.approx((0.7 - c.landing_gear_height_m) / 1.2)


@pytest.mark.parametrize("height_m", [2.0, 0.7, 0.4, 0.2])
def test_final_descent_time_is_the_profile_integrated(height_m: float) -> None:
    c = ControllerConfig()
    h, t, dt = height_m, 0.0, 1e-4
    while h > c.landing_gear_height_m:
        h -= final_descent_speed_mps(c, h) * dt
        t += dt
    assert final_descent_time_s(c, height_m) == pytest.approx(t, abs=2e-3)


def test_contact_speed_above_the_commit_speed_is_refused() -> None:
    with pytest.raises(ValueError, match="contact_speed_mps"):
        ControllerConfig(contact_speed_mps=1.5)


def _integral_behind_a_circling_pad(frame: str) -> tuple[float, float]:
    """Follow a pad circling at 0.5 rad/s with the vehicle 0.2 m behind it along its path (the
    autopilot's lag in a turn); return the cosine between the integral term and the lag, and its
    size, after 1.5 turns."""
    cfg = ControllerConfig(horizontal=CFG.horizontal.model_copy(update={"integral_frame": frame}))
    ctrl = LandingController(cfg)
    omega, speed, dt = 0.5, 2.0, 0.05
    terms = None
    for k in range(int(1.5 * 2 * math.pi / omega / dt)):
        heading = omega * k * dt
        along = np.array([math.cos(heading), math.sin(heading), 0.0])
        pad_v = speed * along
        vehicle = -0.2 * along  # the pad at the origin, the vehicle behind it
        out = ctrl.track(vehicle, pad_v, np.zeros(3), pad_v, 0.0, dt, integrate=True)
        terms = out.pid
    assert terms is not None
    i_n, i_e = terms.i_mps
    size = math.hypot(i_n, i_e)
    heading = omega * (k * dt)
    return (i_n * math.cos(heading) + i_e * math.sin(heading)) / size, size


def test_the_integral_turns_with_a_circling_pad() -> None:
    # Kept along the pad's path, the integral keeps pushing towards the lag as the robot turns;
    # kept in north/east, it averages a lag that rotates under it and points off the lag.
    cos_path, size_path = _integral_behind_a_circling_pad("pad_path")
    cos_fixed, _ = _integral_behind_a_circling_pad("north_east")
    assert cos_path > 0.99
    assert size_path > 0.3  # it has grown: the lag is steady in the path frame
    assert cos_fixed < 0.8


def test_a_non_finite_pad_velocity_leaves_the_integral_usable() -> None:
    # One tick of an infinite or NaN velocity must not poison the integral's frame for good.
    ctrl = LandingController(CFG)
    vehicle, pad = np.array([-0.1, 0.0, 0.0]), np.zeros(3)
    with np.errstate(invalid="ignore"):
        ctrl.track(vehicle, np.zeros(3), pad, np.array([math.inf, math.nan, 0.0]), 0.0, 0.05, integrate=True)
    assert math.isfinite(ctrl.path_heading_rad)
    out = ctrl.track(vehicle, np.zeros(3), pad, np.array([1.0, 0.0, 0.0]), 0.0, 0.05, integrate=True)
    assert out.pid is not None and all(math.isfinite(v) for v in out.pid.i_mps)
    assert out.velocity_ned_mps[0] > 0.0  # still following the pad north


def test_the_lead_across_a_turn_is_where_the_pad_will_be_along_a_brake_the_feedforward() -> None:
    # On the pad, moving with it, as a 3 m/s robot turns (1.8 m/s² across its path): the position
    # term sees only how far the turn moves the pad in the lead time (½·a·L²); it once compared
    # against the feed-forward velocity (a·τ faster across the path), which held the vehicle
    # τ·a·L inside the circle.
    ctrl = LandingController(CFG)
    pad_v = np.array([3.0, 0.0, 0.0])
    accel = np.array([0.0, 1.8, 0.0])
    out = ctrl.track(np.zeros(3), pad_v, np.zeros(3), pad_v, 0.0, 0.05, 1.0, accel)
    assert out.pid is not None
    lead_s = CFG.lead_time_s
    a_used = 1.8 - CFG.pad_accel_deadband_mps2  # the dead band shrinks the estimate
    expected_p = CFG.horizontal.kp_per_s * 0.5 * a_used * lead_s**2
    assert out.pid.p_mps[1] == pytest.approx(expected_p, rel=0.05)
    assert abs(out.pid.p_mps[0]) < 1e-9
    # the feed-forward still asks for the velocity the pad will have one inner-loop lag from now
    assert out.feedforward_mps[1] == pytest.approx(a_used * CFG.accel_feedforward_s, rel=0.01)
    # Braking, the lead takes the feed-forward's velocity along the track: the filter's estimate
    # of a brake lags, and the longer horizon makes up for it.
    ctrl.reset()
    brake = ctrl.track(np.zeros(3), pad_v, np.zeros(3), pad_v, 0.0, 0.05, 1.0, np.array([-1.5, 0.0, 0.0]))
    assert brake.pid is not None
    slowing = (1.5 - CFG.pad_accel_deadband_mps2) * CFG.accel_feedforward_s
    assert brake.pid.p_mps[0] == pytest.approx(-CFG.horizontal.kp_per_s * slowing * lead_s, rel=0.05)
    assert abs(brake.pid.p_mps[1]) < 1e-9


def test_a_turn_is_followed_a_brake_is_not() -> None:
    # The predicted miss carries on only the part of the pad's acceleration along its track.
    v = np.array([3.0, 0.0, 0.0])
    turn = along_track_accel_mps2(v, np.array([0.0, 1.8, 0.0]), 0.5)
    brake = along_track_accel_mps2(v, np.array([-3.0, 0.0, 0.0]), 0.5)
    both = along_track_accel_mps2(v, np.array([-1.0, 1.8, 0.0]), 0.5)
    start = along_track_accel_mps2(np.array([0.1, 0.0, 0.0]), np.array([0.0, 1.5, 0.0]), 0.5)
    assert turn is not None and brake is not None and both is not None and start is not None
    assert np.allclose(turn, 0.0)
    assert np.allclose(brake, [-3.0, 0.0, 0.0])
    assert np.allclose(both, [-1.0, 0.0, 0.0])
    assert np.allclose(start, [0.0, 1.5, 0.0])  # too slow to have a track: all of it counts
    assert along_track_accel_mps2(v, None, 0.5) is None
    # centred over a circling pad and moving with it, the turn predicts no miss; a brake does
    assert predicted_miss_m(np.zeros(3), np.zeros(3), 0.9, turn) == pytest.approx(0.0)
    assert predicted_miss_m(np.zeros(3), np.zeros(3), 0.9, brake) > 1.0


def test_the_wide_axis_of_the_image_and_the_yaw_that_lays_it_along_a_path() -> None:
    assert wide_axis_heading_deg(CameraConfig()) == pytest.approx(90.0)  # 848 wide: body right
    turned = CameraConfig(mount=MountConfig(tilt_rpy_deg=(0.0, 0.0, 90.0)))
    assert abs(wide_axis_heading_deg(turned)) % 180.0 == pytest.approx(0.0, abs=1e-9)  # now fore-aft
    # a robot driving north: face east or west, whichever is nearer
    assert wide_axis_yaw_deg(0.0, 90.0, current_yaw_deg=-10.0) == pytest.approx(-90.0)
    assert wide_axis_yaw_deg(0.0, 90.0, current_yaw_deg=170.0) == pytest.approx(90.0)
    assert wide_axis_yaw_deg(45.0, 90.0, current_yaw_deg=-30.0) == pytest.approx(-45.0)
    assert wide_axis_yaw_deg(-170.0, 90.0, current_yaw_deg=100.0) == pytest.approx(100.0)


def test_the_sink_rate_is_the_positions_own_over_its_window() -> None:
    """On the pad, the rate comes from the position, whatever the estimate's velocity says; none
    until a whole window has been seen, and a reset starts the window again."""
    rate = SinkRate(window_s=1.0)
    out = [rate.step(0.02 * i, 0.06 * 0.02 * i) for i in range(101)]  # sinking 0.06 m/s
    assert all(r is None for r in out[:50])
    assert out[-1] == pytest.approx(0.06, abs=1e-9)
    flying = [rate.step(2.0 + 0.02 * i, 2.0 * 0.06 + 0.3 * 0.02 * i) for i in range(100)]
    assert flying[-1] == pytest.approx(0.3, abs=1e-9)  # truly descending at the push: 0.3 m/s
    rate.reset()
    assert rate.step(10.0, 0.0) is None and rate.step(10.5, 0.0) is None


def test_on_the_roof_only_a_steady_position_is_resting() -> None:
    """Resting (a forced disarm may follow) needs a whole window of a steady position; a vehicle
    truly flying down at the push, or one that climbed off the roof, is not resting."""
    roof = OnTheRoof(lift_off_m=0.3, max_sink_mps=0.15, window_s=1.0)
    assert roof.risen_m(-1.0) is None and not roof.resting()
    roof.touched_down(-1.0)
    for i in range(30):  # 0.6 s: not a whole window yet
        roof.step(0.02 * i, -1.0)
    assert not roof.resting()
    for i in range(30, 80):  # sinking 0.08 m/s, as PX4's EKF2 did resting on the ground
        roof.step(0.02 * i, -1.0 + 0.08 * 0.02 * (i - 30))
    assert roof.resting()
    for i in range(80, 140):  # then truly descending at 0.3 m/s
        roof.step(0.02 * i, -0.92 + 0.3 * 0.02 * (i - 80))
    assert not roof.resting()
    roof.touched_down(-1.0)
    for i in range(60):
        roof.step(5.0 + 0.02 * i, -1.4)  # steady, but 0.4 m above where it touched down
    assert roof.risen_m(-1.4) == pytest.approx(0.4) and not roof.resting()


def test_contact_needs_the_push_the_slow_sink_and_the_height_for_the_confirm_time() -> None:
    """First contact: pushed down at least the configured speed, sinking slower than the limit,
    low over the pad, for the whole confirm time; any one missing restarts the wait."""
    det = ContactDetector(
        GuardConfig(
            contact_push_min_mps=0.5,
            contact_sink_max_mps=0.1,
            contact_height_max_m=0.3,
            contact_confirm_s=0.2,
        )
    )
    assert not det.step(0.0, 0.5, 0.05, 0.1)
    assert not det.step(0.1, 0.5, 0.05, 0.1)
    assert det.step(0.2, 0.5, 0.05, 0.1)
    for t, push, sink, height in ((1.0, 0.45, 0.05, 0.1), (2.0, 0.5, 0.12, 0.1), (3.0, 0.5, 0.05, 0.35)):
        det.reset()
        assert not det.step(t, push, sink, height) and not det.step(t + 0.3, push, sink, height)
    det.reset()
    assert not det.step(4.0, 0.5, 0.05, None) and det.step(4.2, 0.5, 0.05, None)  # height unknown: not needed
