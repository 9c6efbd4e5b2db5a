"""The search pattern: its shape from the camera footprint, its bounds, and a flight that finds a
pad out of view from the search point."""

from __future__ import annotations

import math
from itertools import pairwise
from pathlib import Path

import pytest

from lander.config import (
    IntrinsicsConfig,
    MissionConfig,
    MotionModel,
    SearchConfig,
    SearchPattern,
    load_mission,
)
from lander.control.search import (
    SearchFollower,
    footprint_m,
    pattern_points,
    pursuit_sweep_offset_m,
    track_spacing_m,
)
from lander.fsm import Phase
from lander.pipeline import TickInputs, TickOutput
from lander.sim.lockstep import run_landing
from lander.sim.world import World

ROOT = Path(__file__).resolve().parents[1]
CAMERA = IntrinsicsConfig(width_px=848, height_px=480, fx_px=615.0, fy_px=615.0, cx_px=424.0, cy_px=240.0)


def test_footprint_and_spacing_follow_the_camera() -> None:
    w, h = footprint_m(CAMERA, 6.0)
    assert w == pytest.approx(6.0 * 848 / 615) and h == pytest.approx(6.0 * 480 / 615)
    cfg = SearchConfig(track_overlap=0.25)
    assert track_spacing_m(cfg, CAMERA, 6.0) == pytest.approx(h * 0.75)
    # twice as high: tracks twice as far apart
    assert track_spacing_m(cfg, CAMERA, 12.0) == pytest.approx(2 * h * 0.75)


def test_expanding_square_grows_one_spacing_every_two_legs_and_stays_in_bounds() -> None:
    cfg = SearchConfig(pattern=SearchPattern.EXPANDING_SQUARE, max_radius_m=15.0)
    s = track_spacing_m(cfg, CAMERA, 6.0)
    pts = pattern_points(cfg, CAMERA, 6.0, (0.0, 0.0), (0.0, 0.0), 100.0)
    legs = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in pairwise(pts)]
    for i, length in enumerate(legs[:-1]):  # the last leg is cut at the radius
        assert length == pytest.approx(s * (i // 2 + 1))
    assert max(max(abs(n), abs(e)) for n, e in pts) <= 15.0 + 1e-9
    # every leg turns by 90°, clockwise seen from above (N, E, S, W)
    headings = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in pairwise(pts)]
    for h0, h1 in pairwise(headings):
        turn = math.degrees((h1 - h0 + math.pi) % (2 * math.pi) - math.pi)
        assert turn == pytest.approx(90.0)


def test_spiral_keeps_its_spacing_between_turns() -> None:
    cfg = SearchConfig(pattern=SearchPattern.SPIRAL, max_radius_m=12.0)
    s = track_spacing_m(cfg, CAMERA, 6.0)
    pts = pattern_points(cfg, CAMERA, 6.0, (2.0, -1.0), (0.0, 0.0), 100.0)
    radii = [math.hypot(n - 2.0, e + 1.0) for n, e in pts]
    assert radii == sorted(radii) and radii[-1] <= 12.0
    steps = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in pairwise(pts)]
    assert max(steps) <= 0.6 * s


def test_pattern_stays_inside_the_geofence() -> None:
    cfg = SearchConfig(max_radius_m=40.0)
    s = track_spacing_m(cfg, CAMERA, 6.0)
    pts = pattern_points(cfg, CAMERA, 6.0, (5.0, 0.0), (0.0, 0.0), 20.0)
    assert max(math.hypot(n, e) for n, e in pts) <= 20.0 - s + 1e-9


def test_none_hovers_at_the_waypoint() -> None:
    cfg = SearchConfig(pattern=SearchPattern.NONE)
    assert pattern_points(cfg, CAMERA, 6.0, (3.0, 4.0), (0.0, 0.0), 50.0) == [(3.0, 4.0)]


def test_follower_advances_in_order_and_repeats() -> None:
    f = SearchFollower([(0.0, 0.0), (5.0, 0.0), (5.0, 5.0)], reach_m=0.5)
    assert f.target((0.0, 0.0)) == (5.0, 0.0)
    assert f.target((2.0, 0.0)) == (5.0, 0.0)
    assert f.target((5.0, 0.2)) == (5.0, 5.0)
    assert f.target((5.0, 5.0)) == (0.0, 0.0) and f.laps == 1


def test_pad_out_of_view_is_found_by_the_pattern_and_landed_on() -> None:
    """The pad is 12 m from the search point: invisible from there.  The drone waits out its
    dwell at the waypoint, flies the pattern's points in order, sees the pad, and lands."""
    mission = load_mission(ROOT / "missions/hard_search_12m.yaml")
    targets: list[tuple[float, tuple[float, float]]] = []

    def watch(inp: TickInputs, out: TickOutput, world: World) -> None:
        if out.record.search_target_ne_m is not None:
            targets.append((inp.time_s, out.record.search_target_ne_m))

    result = run_landing(mission, seed=3, on_tick=watch)
    assert result.outcome == "landed"
    pairs = [(t.source, t.target) for t in result.transitions]
    assert pairs[:3] == [
        (Phase.TAKEOFF, Phase.GOTO_SEARCH),
        (Phase.GOTO_SEARCH, Phase.SEARCH),
        (Phase.SEARCH, Phase.TRACK),
    ]
    search_start = result.transitions[1].time_s
    assert targets and targets[0][0] - search_start >= mission.fsm.search.dwell_at_waypoint_s - 1e-6
    # the points were flown in the pattern's order, none skipped
    f = mission.fsm
    expected = pattern_points(
        f.search,
        mission.camera.intrinsics,
        f.search_altitude_m,
        f.search_waypoint_ned_m,
        (0.0, 0.0),
        f.geofence_radius_m,
    )
    flown = [p for i, (_, p) in enumerate(targets) if i == 0 or p != targets[i - 1][1]]
    assert flown == expected[1 : 1 + len(flown)]
    assert len(flown) >= 3  # it had to fly out to see the pad
    assert result.first_detection_s is not None and result.first_detection_s < f.search_timeout_s


def test_thesis_pattern_none_never_leaves_the_waypoint() -> None:
    mission = load_mission(ROOT / "missions/hard_search_12m.yaml")
    fsm = mission.fsm.model_copy(
        update={"search": SearchConfig(pattern=SearchPattern.NONE), "search_timeout_s": 8.0}
    )
    result = run_landing(mission.model_copy(update={"fsm": fsm}), seed=0)
    assert result.outcome == "aborted"
    assert result.transitions[-1].reason == "no pad found within the search time"


def test_the_pursuit_sweeps_across_the_track_only_as_far_as_the_pad_can_have_drifted() -> None:
    # σ 0.3 m/s across the track, a footprint 6 m to either side, an 8 s sweep
    def offset(time_s: float, age_s: float) -> float:
        return pursuit_sweep_offset_m(time_s, age_s, 0.3, 6.0, 8.0, 30.0)

    # 3σ × 5 s = 4.5 m: the footprint still covers it, so the track itself is flown
    assert offset(2.0, 5.0) == 0.0
    # 3σ × 20 s = 18 m: 12 m beyond the footprint, right of the course a quarter period in, left
    # three quarters in, back on the track each half period
    assert offset(2.0, 20.0) == pytest.approx(12.0)
    assert offset(6.0, 20.0) == pytest.approx(-12.0)
    assert offset(4.0, 20.0) == pytest.approx(0.0, abs=1e-9)
    # it widens with the age of the last fix
    assert abs(offset(2.0, 25.0)) > abs(offset(2.0, 20.0))
    # bounded: a poorly known velocity sweeps no farther than the cap, an unknown one not at all
    assert pursuit_sweep_offset_m(2.0, 20.0, 3.0, 6.0, 8.0, 30.0) == pytest.approx(30.0)
    assert pursuit_sweep_offset_m(2.0, 20.0, math.inf, 6.0, 8.0, 30.0) == 0.0
    assert pursuit_sweep_offset_m(2.0, 20.0, math.nan, 6.0, 8.0, 30.0) == 0.0


def test_a_fast_pad_lost_on_the_first_pass_is_found_by_sweeping_across_its_predicted_track() -> None:
    """10 m/s, seed 3 (seed 4 until the simulated EKF's position error was recalibrated): the pad
    is lost on the first pass and its predicted track drifts off it.  Sweeping across the predicted
    track finds it and lands; flying the predicted track itself never sees it again."""
    mission = load_mission(ROOT / "missions/hard_straight_10mps.yaml")
    assert mission.fsm.search.pursuit_sweep_period_s is not None
    # the scenario as measured: the descent of before (0.8 / 1.1 m/s), which loses this pad on the first pass
    slow = mission.controller.model_copy(update={"descent_speed_far_mps": 0.8, "descent_speed_near_mps": 1.1})
    mission = mission.model_copy(update={"controller": slow})
    search = mission.fsm.search.model_copy(update={"pursuit_sweep_period_s": None})
    straight = mission.model_copy(update={"fsm": mission.fsm.model_copy(update={"search": search})})

    def fly(m: MissionConfig) -> tuple[str, float | None, list[float]]:
        cross_m: list[float] = []  # the vehicle's offset across the pad's predicted track, right +

        def watch(inp: TickInputs, out: TickOutput, world: World) -> None:
            est = out.record.estimate
            nav = out.record.dead_reckoned_ned_m  # the frame the pad is placed in
            pursuing = est is not None and 5.0 < est.age_s < m.fsm.search_pursuit_s
            if out.phase is Phase.SEARCH and pursuing and est is not None and nav is not None:
                vn, ve = float(est.velocity_ned_mps[0]), float(est.velocity_ned_mps[1])
                north_m = nav[0] - float(est.position_ned_m[0])
                east_m = nav[1] - float(est.position_ned_m[1])
                cross_m.append((east_m * vn - north_m * ve) / math.hypot(vn, ve))

        result = run_landing(m, seed=3, on_tick=watch)
        return result.outcome, result.touchdown_error_m, cross_m

    outcome, error_m, swept_m = fly(mission)
    assert outcome == "landed"
    assert error_m is not None and error_m < 0.2
    outcome, _, along_m = fly(straight)
    assert outcome == "aborted"
    # while pursuing, it flew to both sides of the predicted track (measured: -1.36 to +1.29 m),
    # not along it (-0.71 to +0.26 m)
    assert max(swept_m) > 1.0 and min(swept_m) < -1.0
    assert max(swept_m) - min(swept_m) > 2.0 * (max(along_m) - min(along_m))


def test_a_circling_pad_lost_is_pursued_round_its_circle_not_out_along_a_tangent() -> None:
    """The 3 m/s circle with the Singer filter (as the mission flew before its turning model),
    seed 1: lost in the turn, the model's own prediction speeds the pad up along a tangent (its
    centripetal acceleration carried in a straight line), and the pursuit follows it out.
    Coasting as a turning robot (the mission's estimator.coast_turning_after_s) it stays with the
    robot and keeps seeing it (measured over the first 30 s: within 3.5 m, 198 fixes; the
    straight-line coast over 20 m, 45 fixes; 220 and 32 under the untuned EKF's error)."""
    mission = load_mission(ROOT / "missions/hard_circle_3mps.yaml")
    assert mission.estimator.coast_turning_after_s is not None
    singer = mission.estimator.model_copy(
        update={"models": [MotionModel.SINGER], "accel_time_constant_s": 1.5}
    )
    controller = mission.controller.model_copy(update={"accel_feedforward_s": 1.2})
    fsm = mission.fsm.model_copy(update={"mission_timeout_s": 30.0})
    turning = mission.model_copy(update={"fsm": fsm, "estimator": singer, "controller": controller})
    linear = turning.model_copy(
        update={"estimator": singer.model_copy(update={"coast_turning_after_s": None})}
    )

    def fly(m: MissionConfig) -> tuple[float, int]:
        seen = {"far_m": 0.0, "fixes": 0}

        def watch(inp: TickInputs, out: TickOutput, world: World) -> None:
            if out.phase is Phase.ABORT:  # the mission time is up: it stops following
                return
            q, pad = world.quad.state.position_ned_m, world.robot.pad_center_ned_m()
            seen["far_m"] = max(seen["far_m"], math.hypot(q[0] - pad[0], q[1] - pad[1]))
            seen["fixes"] += inp.frame is not None and inp.frame.fix is not None

        run_landing(m, seed=1, on_tick=watch)
        return seen["far_m"], int(seen["fixes"])

    linear_far_m, linear_fixes = fly(linear)
    turning_far_m, turning_fixes = fly(turning)
    assert linear_far_m > 20.0
    assert turning_far_m < 10.0 and turning_fixes > 3 * linear_fixes
