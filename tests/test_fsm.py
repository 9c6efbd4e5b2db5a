from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest

from lander.config import MissionConfig
from lander.fsm import AIRBORNE, TERMINAL, TRANSITIONS, Event, Guards, Observations, Phase, StateMachine


def _reachable(start: Phase) -> set[Phase]:
    seen = {start}
    todo = deque([start])
    while todo:
        p = todo.popleft()
        for (src, _), dst in TRANSITIONS.items():
            if src is p and dst not in seen:
                seen.add(dst)
                todo.append(dst)
    return seen


def test_every_phase_is_reachable_from_takeoff() -> None:
    assert _reachable(Phase.TAKEOFF) == set(Phase)


def test_no_trap_phases_and_terminals_stay_terminal() -> None:
    for phase in Phase:
        if phase in TERMINAL:
            assert not [k for k in TRANSITIONS if k[0] is phase]
        else:
            assert _reachable(phase) & TERMINAL, f"{phase} cannot end"


def test_pilot_takeover_and_failsafes_everywhere_they_matter() -> None:
    for phase in Phase:
        if phase not in TERMINAL:
            assert TRANSITIONS[(phase, Event.PILOT_TAKEOVER)] is Phase.RELEASED
    for phase in AIRBORNE:
        for event in (Event.BATTERY_LOW, Event.GEOFENCE, Event.MISSION_TIMEOUT):
            assert TRANSITIONS[(phase, event)] is Phase.ABORT


def test_descent_only_through_tracking() -> None:
    # COMMIT is entered only from DESCEND, and DESCEND only from TRACK
    assert {src for (src, _), dst in TRANSITIONS.items() if dst is Phase.COMMIT} == {Phase.DESCEND}
    assert {src for (src, _), dst in TRANSITIONS.items() if dst is Phase.DESCEND} == {Phase.TRACK}


# ---------------------------------------------------------------- guards: hysteresis and dwell


def _obs(t: float, **values: float | bool | None) -> Observations:
    base: dict[str, float | bool | None] = dict(
        time_s=t,
        offboard_lost=False,
        landed=False,
        contact=False,
        armed=True,
        battery_fraction=1.0,
        distance_from_home_m=0.0,
        altitude_m=4.0,
        mission_elapsed_s=t,
        search_altitude_error_m=2.0,
        waypoint_distance_m=5.0,
        fix_age_s=0.02,
        prediction_age_s=0.02,
        height_m=4.0,
        lead_error_m=0.0,
        error_now_m=0.0,
        predicted_miss_m=1.0,
        touchdown_speed_mps=0.0,
    )
    base.update(values)
    return Observations(**base)  # type: ignore[arg-type]


def _machine(phase: Phase, mission: MissionConfig | None = None) -> StateMachine:
    m = mission or MissionConfig()
    return StateMachine(Guards(m.fsm, m.controller), phase=phase)


def test_no_flip_flop_at_the_cone_edge() -> None:
    """A lead error hovering at the descent cone's edge (noise ±20% of it, every tick for 30 s)
    enters the descent once and never flips back: leaving needs 1.6× the cone for 0.2 s."""
    sm = _machine(Phase.TRACK)
    cone = sm.guards.cone_m(4.0)
    rng = np.random.default_rng(0)
    for i in range(900):
        t = i / 30.0
        sm.step(_obs(t, lead_error_m=cone * (1.0 + 0.2 * rng.standard_normal())))
    pairs = [(tr.source, tr.target) for tr in sm.history]
    assert pairs == [(Phase.TRACK, Phase.DESCEND)]


def test_no_flip_flop_when_the_error_jumps_across_the_wide_cone() -> None:
    """A noisy fast chase: the lead error jumps between inside the cone and outside the wide
    cone on alternate ticks (without dwell this flipped track ↔ descend every tick)."""
    sm = _machine(Phase.TRACK)
    cone = sm.guards.cone_m(4.0)
    for i in range(900):
        sm.step(_obs(i / 30.0, lead_error_m=cone * (0.9 if i % 2 else 1.7)))
    assert len(sm.history) <= 1


def test_misaligned_needs_the_wide_cone_for_its_dwell() -> None:
    m = MissionConfig()
    g = m.fsm.guards
    sm = _machine(Phase.DESCEND, m)
    cone = sm.guards.cone_m(4.0)
    wide = g.misaligned_cone_ratio * cone
    # outside the wide cone for less than the dwell, then back: stays descending
    t = 0.0
    for _ in range(int(g.misaligned_dwell_s * 30) - 1):
        assert sm.step(_obs(t, lead_error_m=1.05 * wide)) is None
        t += 1 / 30
    sm.step(_obs(t, lead_error_m=0.5 * cone))
    assert sm.phase is Phase.DESCEND
    # held outside for the dwell: back to track, after the dwell and not before
    start = t = t + 1 / 30
    tr = None
    while tr is None and t < start + 2.0:
        tr = sm.step(_obs(t, lead_error_m=1.05 * wide))
        t += 1 / 30
    assert tr is not None and tr.target is Phase.TRACK
    assert tr.time_s - start == pytest.approx(g.misaligned_dwell_s, abs=1 / 30 + 1e-9)


def test_aligned_needs_its_dwell_and_a_fresh_fix() -> None:
    m = MissionConfig()
    guards = m.fsm.guards.model_copy(update={"aligned_dwell_s": 0.1, "lost_after_s": 0.4})
    m = m.model_copy(update={"fsm": m.fsm.model_copy(update={"guards": guards})})
    sm = _machine(Phase.TRACK, m)
    # inside the cone, but the fix is stale-but-not-lost: neither descends nor goes lost
    for i in range(30):
        assert sm.step(_obs(i / 30, fix_age_s=0.3, lead_error_m=0.0)) is None
    tr = None
    t0 = 1.0
    for i in range(30):
        tr = tr or sm.step(_obs(t0 + i / 30, lead_error_m=0.0))
    assert tr is not None and tr.target is Phase.DESCEND
    assert tr.time_s - t0 == pytest.approx(m.fsm.guards.aligned_dwell_s, abs=1 / 30 + 1e-9)


def test_lost_only_after_lost_after_s() -> None:
    m = MissionConfig()
    sm = _machine(Phase.TRACK, m)
    g = m.fsm.guards
    assert sm.step(_obs(0.0, fix_age_s=g.lost_after_s - 0.01, lead_error_m=10.0)) is None
    tr = sm.step(_obs(0.1, fix_age_s=g.lost_after_s + 0.01, lead_error_m=10.0))
    assert tr is not None and tr.target is Phase.LOST


def test_go_around_after_its_dwell_low_and_unable_to_commit() -> None:
    m = MissionConfig()
    sm = _machine(Phase.DESCEND, m)
    low = m.controller.commit_height_m - 0.1
    dwell = m.fsm.guards.go_around_after_s
    tr = None
    t = 0.0
    while tr is None and t < 5.0:
        # aligned for the cone, but the predicted miss is off the pad
        tr = sm.step(_obs(t, height_m=low, lead_error_m=0.05, error_now_m=0.05, predicted_miss_m=0.3))
        t += 1 / 30
    assert tr is not None and tr.target is Phase.GO_AROUND
    assert tr.time_s == pytest.approx(dwell, abs=1 / 30 + 1e-9)
    assert math.isclose(sm.retries, 1)


@pytest.mark.parametrize(
    ("sink_mps", "error_now_m", "commits"),
    [
        (2.1, 0.13, True),  # cannot stop in 0.4 m at 3 m/s²: the predicted touchdown suffices
        (1.0, 0.13, False),  # can stop: the thesis's gate (centred within 0.10 m) holds
        (1.0, 0.05, True),  # centred: commits as ever
    ],
)
def test_commit_when_the_roof_can_no_longer_be_avoided(
    sink_mps: float, error_now_m: float, commits: bool
) -> None:
    """Below the commit height, off-centre, sinking faster than the final descent can stop before
    the feet meet the roof: a climb would only touch it and lift off (a touch-and-go), so the
    predicted touchdown on the pad is enough to commit.  Slower, the gate stays the thesis's."""
    m = MissionConfig()
    c = m.controller
    sm = _machine(Phase.DESCEND, m)
    height = c.landing_gear_height_m + 0.4
    assert height <= c.commit_height_m
    obs = _obs(0.0, height_m=height, error_now_m=error_now_m, predicted_miss_m=0.04, sink_speed_mps=sink_mps)
    tr = sm.step(obs)
    if commits:
        assert tr is not None and tr.target is Phase.COMMIT
        assert ("too fast to stop" in tr.reason) == (error_now_m > c.commit_radius_m)
    else:
        assert tr is None and sm.phase is Phase.DESCEND
    # never on a stale fix, nor on a predicted miss
    for stale in ({"fix_age_s": 1.0}, {"predicted_miss_m": 0.3}):
        sm = _machine(Phase.DESCEND, m)
        tr = sm.step(
            _obs(
                0.0,
                height_m=height,
                error_now_m=0.13,
                sink_speed_mps=3.0,
                **{"predicted_miss_m": 0.04, **stale},
            )
        )
        assert tr is None or tr.target is not Phase.COMMIT


# ---------------------------------------------------------------- on the roof: never disarm a flying vehicle


def _delegate_mission() -> MissionConfig:
    return MissionConfig.model_validate({"controller": {"mode": "delegate"}})


@pytest.mark.parametrize("phase", [Phase.TOUCHDOWN, Phase.DISARM])
def test_a_touchdown_that_climbs_away_goes_around(phase: Phase) -> None:
    """Offboard: a 'touchdown' after which the vehicle climbs past fsm.guards.lift_off_m was a
    hover, not a landing: go around instead of disarming."""
    m = MissionConfig()
    sm = _machine(phase, m)
    lift = m.fsm.guards.lift_off_m
    assert sm.step(_obs(0.0, risen_m=lift - 0.05, height_m=None)) is None
    tr = sm.step(_obs(0.1, risen_m=lift + 0.05, height_m=None))
    assert tr is not None and tr.event is Event.LIFTED_OFF and tr.target is Phase.GO_AROUND


@pytest.mark.parametrize("phase", [Phase.TOUCHDOWN, Phase.DISARM])
def test_delegated_roof_phases_return_to_the_autopilots_landing_when_it_climbs(phase: Phase) -> None:
    """Delegate mode: the autopilot's landing lifted the vehicle off the roof again (PX4's
    precision landing lost the pad and climbs to search): lander does not disarm it."""
    m = _delegate_mission()
    sm = _machine(phase, m)
    assert sm.step(_obs(0.0, risen_m=m.fsm.guards.lift_off_m - 0.05, height_m=None)) is None
    tr = sm.step(_obs(0.1, risen_m=m.fsm.guards.lift_off_m + 0.05, height_m=None))
    assert tr is not None and tr.event is Event.AUTOPILOT_RESUMED and tr.target is Phase.DELEGATED


def test_a_disarmed_vehicle_is_done_even_if_its_estimate_moved() -> None:
    sm = _machine(Phase.DISARM)
    tr = sm.step(_obs(0.0, armed=False, risen_m=0.5, height_m=None))
    assert tr is not None and tr.target is Phase.DONE


def test_the_pad_counts_as_standing_with_hysteresis_kept_across_phases() -> None:
    m = MissionConfig()
    guards = Guards(m.fsm, m.controller)  # standing from 0.8, driving again below 0.5
    verdicts = [guards.pad_standing(p) for p in (0.3, 0.79, 0.85, 0.6)]
    guards.reset()  # a phase change: the pad stands on
    verdicts += [guards.pad_standing(p) for p in (0.6, 0.49, 0.7)]
    assert verdicts == [False, False, True, True, True, False, False]
    assert guards.pad_standing(0.95) and not guards.pad_standing(None)  # no stationary model: never


def test_a_hand_over_waits_for_the_targets_fed_before_it() -> None:
    """With ``controller.delegate.feed_before_hand_over_s``, centred over the pad on a fresh fix is
    not enough: the autopilot's filter must have had that long of targets (ArduPilot acts on one
    only after 2 s)."""
    m = MissionConfig.model_validate(
        {"controller": {"mode": "delegate", "delegate": {"feed_before_hand_over_s": 2.5}}}
    )
    sm = _machine(Phase.TRACK, m)
    assert sm.step(_obs(0.0, fed_s=None)) is None
    assert sm.step(_obs(0.1, fed_s=2.4)) is None
    tr = sm.step(_obs(0.2, fed_s=2.5))
    assert tr is not None and tr.event is Event.HAND_OVER and tr.target is Phase.DELEGATED
    # without it, as before: the first centred, fresh tick hands over
    tr = _machine(Phase.TRACK, _delegate_mission()).step(_obs(0.0, fed_s=None))
    assert tr is not None and tr.event is Event.HAND_OVER
