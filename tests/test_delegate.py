"""Delegate mode: the autopilot's precision landing flies the descent, fed with lander's target.

Against the built-in fake PX4 (a stand-in for PX4's precision landing, docs/delegate.md) through
the real MAVSDK library, and in the lockstep simulator.  What the real autopilots do with the
messages is measured by `make sitl-test` and docs/results.md, not here.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import lander.app
from lander.config import MissionConfig, load_mission
from lander.control.delegate import landing_target
from lander.frames import Attitude, rot_from_rpy
from lander.fsm import Phase
from lander.record.mcap_recorder import McapRecorder
from lander.record.reader import read_log
from lander.record.replay import replay
from lander.sim.harness import BuiltInAutopilot
from lander.sim.lockstep import run_landing
from lander.summary import FlightSummary
from lander.telemetry import TargetFrame
from lander.wiring import build_flight
from tests.sim_models import with_untuned_ekf

MISSIONS = Path(__file__).resolve().parents[1] / "missions"


def _delegate(
    name: str = "sim-stationary.yaml", approach_gain_per_s: float | None = 1.0, **sim_faults: Any
) -> MissionConfig:
    """The mission in delegate mode.  ``approach_gain_per_s``: the stand-in's MPC_XY_TRAJ_P set for
    the flight and the lead that undoes it, as px4-sitl-virtual-camera does (None: PX4's 0.5, no lead)."""
    m = load_mission(MISSIONS / name)
    assert m.sim is not None
    delegate = m.controller.delegate
    if approach_gain_per_s is not None:
        delegate = delegate.model_copy(
            update={
                "autopilot_params": {"MPC_XY_TRAJ_P": approach_gain_per_s},
                "lead_s": 1.0 / approach_gain_per_s,
            }
        )
    controller = m.controller.model_copy(update={"mode": "delegate", "delegate": delegate})
    sim = m.sim.model_copy(update={"faults": m.sim.faults.model_copy(update=sim_faults)})
    return m.model_copy(update={"controller": controller, "sim": sim})


def _with_autopilot_params(mission: MissionConfig, params: dict[str, float]) -> MissionConfig:
    """The mission with exactly these ``controller.delegate.autopilot_params``."""
    delegate = mission.controller.delegate.model_copy(update={"autopilot_params": params})
    return mission.model_copy(
        update={"controller": mission.controller.model_copy(update={"delegate": delegate})}
    )


def _short(mission: MissionConfig) -> MissionConfig:
    """The same delegated landing, shorter in real time: airborne at 3 m, the pad 1 m off."""
    assert mission.sim is not None
    uav = mission.sim.uav.model_copy(update={"start_ned_m": (0.0, 0.0, -3.0)})
    ugv = mission.sim.ugv.model_copy(update={"start_ned_m": (1.0, 0.5)})
    sim = mission.sim.model_copy(update={"uav": uav, "ugv": ugv})
    fsm = mission.fsm.model_copy(update={"search_altitude_m": 3.0})
    connection = mission.connection.model_copy(update={"link_grace_s": 1.0})
    return mission.model_copy(update={"sim": sim, "fsm": fsm, "connection": connection})


def _estimate(position_ned_m: tuple[float, float, float]) -> np.ndarray:
    return np.array(position_ned_m)


def test_the_target_in_every_frame_an_autopilot_takes() -> None:
    # the vehicle at 5 m, heading east; the pad 1 m north and 0.5 m east of it on the ground
    nav = np.array([10.0, 20.0, -5.0])
    autopilot = nav + np.array([0.3, -0.2, 0.1])  # the autopilot's own frame is offset from ours
    att = Attitude(0.0, 0.0, math.radians(90.0))
    t = landing_target(7.0, _estimate((11.0, 20.5, 0.0)), nav, autopilot, att, 0.2, None)
    assert t is not None and t.frame is None
    assert t.position_ned_m == pytest.approx((11.3, 20.3, 0.1))  # the same offset, in its frame
    # heading east: north is to the vehicle's left, east ahead
    assert t.offset_frd_m == pytest.approx((0.5, -1.0, 5.0))
    assert t.distance_m == pytest.approx(math.sqrt(0.25 + 1.0 + 25.0))
    assert t.angle_x_rad == pytest.approx(math.atan2(-1.0, 5.0))  # left of the optical axis
    assert t.angle_y_rad == pytest.approx(math.atan2(-0.5, 5.0))  # ahead: negative, as ArduPilot reads it
    # ArduPilot's own conversion of the angles gives the body direction back
    los = np.array([-math.tan(t.angle_y_rad), math.tan(t.angle_x_rad), 1.0])
    assert los / np.linalg.norm(los) == pytest.approx(np.array(t.offset_frd_m) / t.distance_m)
    assert t.size_rad == pytest.approx(2 * math.atan2(0.2, t.distance_m))
    # never NaN on the wire: an attitude it does not know gives no message
    nan = Attitude(math.nan, 0.0, 0.0)
    assert landing_target(7.0, _estimate((11.0, 20.5, 0.0)), nav, autopilot, nan, 0.2, None) is None
    framed = landing_target(7.0, _estimate((11.0, 20.5, 0.0)), nav, autopilot, att, 0.2, TargetFrame.ANGLES)
    assert framed is not None and framed.frame is TargetFrame.ANGLES
    # a quicker approach: the position carries twice the horizontal offset, the body forms the pad
    quick = landing_target(7.0, _estimate((11.0, 20.5, 0.0)), nav, autopilot, att, 0.2, None, offset_gain=2.0)
    assert quick is not None and quick.position_ned_m == pytest.approx((12.3, 20.8, 0.1))
    assert quick.offset_frd_m == pytest.approx(t.offset_frd_m) and quick.angle_x_rad == t.angle_x_rad


def test_lockstep_hands_over_when_centred_and_the_autopilot_lands() -> None:
    result = run_landing(_delegate(), seed=1)
    phases = [t.target for t in result.transitions]
    assert phases.index(Phase.TRACK) < phases.index(Phase.DELEGATED) < phases.index(Phase.DONE)
    assert Phase.DESCEND not in phases and Phase.COMMIT not in phases  # lander never flew the descent
    hand_over = next(t for t in result.transitions if t.target is Phase.DELEGATED)
    assert "precision landing" in hand_over.reason
    modes = [mode for _, mode, _ in result.autopilot_modes]
    assert "PRECLAND" in modes
    # the stand-in descends within PX4's 0.2 m acceptance radius of the target: on the pad or beside it
    assert result.outcome in ("landed", "missed")
    assert result.touchdown_error_m is not None and result.touchdown_error_m <= 0.4
    # handed over centred: within delegate.hand_over_radius_m of the pad, on a fresh fix
    assert hand_over.time_s > 0.0


def test_lockstep_pilot_takeover_while_delegated_stops_the_targets() -> None:
    sent: list[tuple[float, Phase]] = []

    def watch(inputs: Any, out: Any, world: Any) -> None:
        if out.landing_target is not None:
            sent.append((inputs.time_s, out.phase))

    mission = _delegate(pilot_takeover_at_s=12.0)
    result = run_landing(mission, seed=1, on_tick=watch)
    phases = [t.target for t in result.transitions]
    assert Phase.DELEGATED in phases and phases[-1] is Phase.RELEASED
    released_s = result.transitions[-1].time_s
    assert sent and all(t < released_s for t, _ in sent)  # not one message after the pilot has it
    assert all(phase is Phase.DELEGATED for _, phase in sent)  # and none before the hand-over


def test_a_delegated_landing_that_climbs_off_the_roof_is_never_disarmed_in_the_air() -> None:
    """What PX4 SITL did (docs/results.md): its precision landing touched the roof, the targets had
    stopped, and after PLD_BTOUT it climbed to search.  lander, waiting on the roof to disarm,
    must give the vehicle back to the autopilot's landing, never force a disarm in the air."""
    # no target after 13 s, as the vehicle rests on the roof (under the untuned EKF's error, seed 1)
    mission = with_untuned_ekf(_delegate(camera_freeze_at_s=13.0, camera_freeze_for_s=120.0))
    assert mission.sim is not None
    autopilot = mission.sim.autopilot.model_copy(update={"precland_target_timeout_s": 8.0})
    mission = mission.model_copy(update={"sim": mission.sim.model_copy(update={"autopilot": autopilot})})
    disarmed_in_air: list[float] = []
    heights: list[float] = []

    def watch(inputs: Any, out: Any, world: Any) -> None:
        q = world.quad.state
        heights.append(-float(q.position_ned_m[2]))
        if not q.armed and not q.on_ground:
            disarmed_in_air.append(inputs.time_s)

    result = run_landing(mission, seed=1, on_tick=watch)
    pairs = [(t.source, t.target) for t in result.transitions]
    touchdown = pairs.index((Phase.DELEGATED, Phase.TOUCHDOWN))
    resumed = next(t for t in result.transitions if t.source is Phase.DISARM)
    assert resumed.target is Phase.DELEGATED and "since touching down" in resumed.reason
    assert max(heights) > 9.0  # the stand-in's search climb (PLD_SRCH_ALT) did happen
    assert not disarmed_in_air
    assert pairs.index((Phase.DISARM, Phase.DELEGATED)) > touchdown
    assert result.transitions[-1].target is Phase.DONE  # its fallback landing, then its disarm


async def _fly(mission: MissionConfig, path: Path | None = None) -> tuple[FlightSummary, Any]:
    recorder = McapRecorder.open(path, mission) if path is not None else None
    if recorder is not None:
        recorder.start()
    flight = build_flight(mission, recorder=recorder, record_path=str(path) if path else None)
    try:
        summary = await asyncio.wait_for(flight.run(), 150.0)
    finally:
        if recorder is not None:
            await recorder.close()
    return summary, flight


def test_a_delegated_landing_over_mavlink_sends_targets_at_the_camera_rate_and_replays(
    tmp_path: Path,
) -> None:
    params = {"MPC_XY_TRAJ_P": 1.0, "MPC_JERK_AUTO": 8.0}
    mission = _with_autopilot_params(_delegate(), params)
    path = tmp_path / "delegate.mcap"
    summary, flight = asyncio.run(_fly(mission, path))
    # the stand-in lands within PX4's 0.2 m acceptance radius of the target, as PX4 SITL did: on
    # the pad's edge or beside it (how close is measured on the real autopilots, docs/results.md)
    assert summary.outcome in ("landed", "missed"), summary.lines()
    phases = [t["to"] for t in summary.transitions]
    # the autopilot lands; it disarms, or lander does once it rests on the roof
    assert "delegated" in phases and phases[-1] == "done"
    assert set(phases[phases.index("delegated") :]) <= {"delegated", "touchdown", "disarm", "done"}
    assert summary.touchdown_error_m is not None and summary.touchdown_error_m < 0.4
    assert summary.setpoints_sent > 0 and summary.landing_targets_sent > 30
    assert isinstance(flight.sim, BuiltInAutopilot)
    fake = flight.sim.fake
    # PX4's precision land was asked for, as PX4 wants it (DO_SET_MODE AUTO / PRECLAND)
    assert any(mode == "PRECLAND" and result == "ACCEPTED" for _, mode, result in fake.stats.mode_requests)
    # every target in MAV_FRAME_LOCAL_NED with its position valid: the one form PX4 takes
    targets = fake.stats.landing_targets
    assert len(targets) == summary.landing_targets_sent
    assert {(frame, valid) for _, frame, valid in targets} == {(1, 1)}
    # lander sends no setpoint after the hand-over; MAVSDK's offboard plugin repeats the last one
    # until the heartbeat shows the new mode (PX4 ignores them outside offboard), then nothing
    announced_s = next(t for t, mode in fake.stats.mode_announced if mode == "PRECLAND")
    late = [t for t in fake.stats.setpoint_times_s if t > announced_s + 1.5]
    assert not late, (announced_s, late)
    # at the camera's rate while the pad is in view: one per accepted fix, never faster
    times = np.array([t for t, _, _ in targets])
    rate_hz = (len(times) - 1) / (times[-1] - times[0])
    assert 10.0 <= rate_hz <= mission.camera.frame_rate_hz * 1.1
    # and the log replays to the same messages, tick by tick
    log = read_log(path)
    recorded = [k["landing_target"] for k in log.ticks if k.get("landing_target")]
    assert len(recorded) == summary.landing_targets_sent
    stamps = [r["time_s"] for r in recorded]
    assert stamps == sorted(stamps)  # stamped with the tick's own time, in order
    report = replay(log)
    assert report.verdict(0.0) == "exact", report.as_json()
    # the parameters asked for were set before take-off and set back, as they were, at the end
    ours = [(t, name, value) for t, name, value, taken in fake.stats.param_sets if taken and name in params]
    assert [(name, value) for _, name, value in ours] == [
        ("MPC_XY_TRAJ_P", 1.0),
        ("MPC_JERK_AUTO", 8.0),
        ("MPC_XY_TRAJ_P", 0.5),
        ("MPC_JERK_AUTO", 4.0),
    ]
    set_s = [t for t, _, _ in ours]
    assert max(set_s[:2]) < min(t for t, mode in fake.stats.mode_announced if mode == "TAKEOFF")
    assert min(set_s[2:]) > times[-1]  # after the last target: the landing flew with them
    assert {k: fake.px4.params()[k] for k in params} == {"MPC_XY_TRAJ_P": 0.5, "MPC_JERK_AUTO": 4.0}


def test_no_forced_disarm_after_px4s_precision_landing(monkeypatch: pytest.MonkeyPatch) -> None:
    """PX4 reports LANDING while its precision landing hovers (0.22 m over the ground on SITL,
    after a timed-out target), and its own land detector disarms it: once delegated to PX4,
    lander asks for a disarm and never forces one.  A land detector that never agrees leaves the
    vehicle armed for the autopilot's own landing: a failed run, never a vehicle dropped."""
    monkeypatch.setattr(lander.app, "_LANDING_WAIT_S", 3.0)
    mission = _short(_delegate())
    assert mission.sim is not None
    autopilot = mission.sim.autopilot.model_copy(update={"land_detect_delay_s": 1e4})
    fsm = mission.fsm.model_copy(update={"force_disarm_after_s": 1.0, "disarm_timeout_s": 4.0})
    mission = mission.model_copy(
        update={"fsm": fsm, "sim": mission.sim.model_copy(update={"autopilot": autopilot})}
    )
    summary, flight = asyncio.run(_fly(mission))
    phases = [t["to"] for t in summary.transitions]
    assert "delegated" in phases and "disarm" in phases, summary.lines()
    assert isinstance(flight.sim, BuiltInAutopilot)
    events = [e.text for e in flight.sim.fake.px4.events]
    assert "disarm denied: not landed" in events
    assert "disarmed" not in events  # a forced disarm would have gone through
    assert summary.outcome == "left_armed", summary.lines()


def test_a_parameter_the_autopilot_lacks_stops_delegate_mode_on_the_ground() -> None:
    params = {"MPC_XY_TRAJ_P": 1.0, "MPC_NOT_THERE": 2.0}
    mission = _with_autopilot_params(_short(_delegate()), params)
    summary, flight = asyncio.run(_fly(mission))
    assert summary.outcome == "vehicle_error" and summary.exit_code == 3, summary.lines()
    assert "MPC_NOT_THERE is not a parameter of this autopilot" in summary.message
    assert not summary.transitions  # never armed
    fake = flight.sim.fake
    assert fake.px4.params()["MPC_XY_TRAJ_P"] == 0.5  # the one it had set went back


def test_link_loss_while_delegated_is_a_lost_link(tmp_path: Path) -> None:
    mission = _short(_delegate())

    async def go() -> FlightSummary:
        flight = build_flight(mission)

        async def cut_when_delegated() -> None:
            while flight.pipeline is None or flight.pipeline.fsm.phase is not Phase.DELEGATED:  # noqa: ASYNC110
                await asyncio.sleep(0.02)  # polled: the phase is the pipeline's, no event tells it
            assert isinstance(flight.sim, BuiltInAutopilot)
            with flight.sim.fake.lock:
                flight.sim.fake.px4.inject_link_drop(30.0)

        cutter = asyncio.create_task(cut_when_delegated())
        try:
            return await asyncio.wait_for(flight.run(), 150.0)
        finally:
            cutter.cancel()

    summary = asyncio.run(go())
    assert summary.outcome == "link_lost", summary.lines()
    assert "the autopilot's own failsafe has the vehicle" in "\n".join(summary.lines())


def _fly_taking_over(
    mission: MissionConfig, ready: Callable[[Any], bool], after_s: float = 0.0
) -> tuple[FlightSummary, Any]:
    """A flight over MAVLink in which the pilot takes over ``after_s`` once ``ready(flight)``."""

    async def go() -> tuple[FlightSummary, Any]:
        flight = build_flight(mission)

        async def take_over() -> None:
            while not ready(flight):  # noqa: ASYNC110
                await asyncio.sleep(0.02)  # polled: the state is the flight's, no event tells it
            await asyncio.sleep(after_s)
            assert isinstance(flight.sim, BuiltInAutopilot)
            with flight.sim.fake.lock:
                flight.sim.fake.px4.inject_pilot_takeover()

        pilot = asyncio.create_task(take_over())
        try:
            return await asyncio.wait_for(flight.run(), 150.0), flight
        finally:
            pilot.cancel()

    return asyncio.run(go())


def test_a_pilot_taking_over_a_delegated_landing_over_mavlink_ends_every_message() -> None:
    mission = _short(_delegate())
    summary, flight = _fly_taking_over(
        mission,
        lambda f: f.pipeline is not None and f.pipeline.fsm.phase is Phase.DELEGATED,
        after_s=0.5,  # a few targets first
    )
    assert summary.outcome == "released" and summary.exit_code == 5, summary.lines()
    fake = flight.sim.fake
    announced_s = next(t for t, mode in fake.stats.mode_announced if mode == "POSCTL")
    targets_s = [t for t, _, _ in fake.stats.landing_targets]
    assert targets_s and min(targets_s) < announced_s  # it was feeding the precision landing
    # after the heartbeat that showed the pilot's mode, at most one camera period more, then none
    assert not [t for t in targets_s if t > announced_s + 1.0 / mission.camera.frame_rate_hz + 0.05]
    assert not [t for t in fake.stats.setpoint_times_s if t > announced_s + 0.1]  # nor setpoints


def test_the_target_leads_an_autopilot_whose_velocity_estimate_is_off() -> None:
    """The autopilot's approach settles its velocity error ÷ its gain beside the target (the
    stand-in's, as PX4's MPC_XY_TRAJ_P: 0.5/s); observed and led by that, the delegated descent
    stays over the pad.  (The simulated EKF's wandering error as SIH's untuned EKF2's.)"""
    plain = with_untuned_ekf(_delegate(approach_gain_per_s=None, velocity_bias_ned_mps=(0.08, 0.0)))
    observer = plain.estimator.autopilot_velocity_error.model_copy(update={"enabled": True})
    delegate = plain.controller.delegate.model_copy(update={"lead_s": 2.0})
    led = plain.model_copy(
        update={
            "estimator": plain.estimator.model_copy(update={"autopilot_velocity_error": observer}),
            "controller": plain.controller.model_copy(update={"delegate": delegate}),
        }
    )
    off_m: dict[str, list[float]] = {"plain": [], "led": []}
    for name, mission in (("plain", plain), ("led", led)):

        def watch(inputs: Any, out: Any, world: Any, name: str = name) -> None:
            # while the autopilot descends on lander's targets (the pad in view)
            if out.phase is Phase.DELEGATED and out.landing_target is not None:
                q = world.quad.state.position_ned_m
                pad = world.robot.pad_center_ned_m()
                off_m[name].append(math.hypot(q[0] - pad[0], q[1] - pad[1]))

        result = run_landing(mission, seed=1, on_tick=watch)
        assert Phase.DELEGATED in [t.target for t in result.transitions]
        assert len(off_m[name]) > 100
    median_plain = float(np.median(off_m["plain"]))
    median_led = float(np.median(off_m["led"]))
    assert median_plain == pytest.approx(0.16, abs=0.05)  # error ÷ gain beside the pad
    assert median_led < 0.05


def test_a_lead_that_does_not_undo_the_autopilots_position_gain_is_pointed_out() -> None:
    from lander.control.delegate import lead_advice
    from lander.vehicle.base import PrecisionLandingParams

    assert lead_advice(2.0, "MPC_XY_TRAJ_P", 0.5) is None  # 1 / 0.5
    assert lead_advice(0.0, "MPC_XY_TRAJ_P", 0.8) is None  # no lead asked for
    assert lead_advice(2.0, None, None) is None  # an autopilot without such a gain (ArduPilot)
    advice = lead_advice(1.05, "MPC_XY_TRAJ_P", 0.5)
    assert advice is not None and "2.00 s" in advice and "MPC_XY_TRAJ_P is 0.5" in advice
    # the check's result resolves the gain from what it read
    read = PrecisionLandingParams({"PLD_HACC_RAD": 0.2, "MPC_XY_TRAJ_P": 0.5}, "MPC_XY_TRAJ_P")
    assert read.target_gain_per_s == 0.5
    assert PrecisionLandingParams({"PLND_TYPE": 1.0}).target_gain_per_s is None
    assert PrecisionLandingParams({"MPC_XY_TRAJ_P": 0.0}, "MPC_XY_TRAJ_P").target_gain_per_s is None


def test_the_trim_takes_out_an_offset_the_autopilot_leaves_and_lander_does_not_observe() -> None:
    """No observer, no lead: the stand-in's proportional loop settles its velocity error ÷ its
    gain beside the target; integrating the pad's measured offset into the target takes that out.
    (The simulated EKF's wandering error off: the constant one alone.)"""
    biased = _delegate(
        approach_gain_per_s=None, velocity_bias_ned_mps=(0.08, 0.0)
    )  # 0.16 m off: within PLD_HACC_RAD
    assert biased.sim is not None
    steady = biased.sim.telemetry.model_copy(update={"velocity_bias_std_mps": 0.0})
    plain = biased.model_copy(update={"sim": biased.sim.model_copy(update={"telemetry": steady})})
    trimmed_cfg = plain.controller.delegate.model_copy(update={"trim_rate_per_s": 0.5})
    trimmed = plain.model_copy(
        update={"controller": plain.controller.model_copy(update={"delegate": trimmed_cfg})}
    )
    off_m: dict[str, list[float]] = {"plain": [], "trimmed": []}
    for name, mission in (("plain", plain), ("trimmed", trimmed)):
        start_s: list[float] = []

        def watch(
            inputs: Any, out: Any, world: Any, name: str = name, start_s: list[float] = start_s
        ) -> None:
            if out.phase is Phase.DELEGATED and out.landing_target is not None:
                start_s.append(inputs.time_s) if not start_s else None
                if inputs.time_s - start_s[0] >= 3.0:  # the trim's integral has had its time
                    q = world.quad.state.position_ned_m
                    pad = world.robot.pad_center_ned_m()
                    off_m[name].append(math.hypot(q[0] - pad[0], q[1] - pad[1]))

        result = run_landing(mission, seed=1, on_tick=watch)
        assert result.outcome == "landed"
        assert len(off_m[name]) > 50
    assert float(np.median(off_m["plain"])) == pytest.approx(0.16, abs=0.05)
    assert float(np.median(off_m["trimmed"])) < 0.05


def test_the_trim_integrates_fixes_only_and_is_bounded() -> None:
    from lander.control.delegate import OffsetTrim

    trim = OffsetTrim(rate_per_s=0.5, max_m=0.3)
    assert not np.any(trim.update(0.0, np.array([0.2, -0.1])))  # the first fix starts it
    assert trim.update(0.1, np.array([0.2, -0.1])) == pytest.approx([0.01, -0.005])
    assert trim.update(1.1, np.array([0.2, -0.1])) == pytest.approx([0.01, -0.005])  # a gap adds nothing
    for i in range(200):
        trim.update(1.2 + 0.1 * i, np.array([1.0, 0.0]))
    assert float(np.linalg.norm(trim.trim_ne_m)) == pytest.approx(0.3)
    trim.reset()
    assert not np.any(trim.trim_ne_m) and not np.any(trim.update(50.0, np.array([1.0, 0.0])))
    off = OffsetTrim(rate_per_s=0.0, max_m=0.3)
    for i in range(20):
        assert not np.any(off.update(0.1 * i, np.array([1.0, 1.0])))


def _with_velocity_aid(mission: MissionConfig, mode: str = "always") -> MissionConfig:
    delegate = mission.controller.delegate.model_copy(
        update={
            "velocity_aid": mode,
            "autopilot_params": {
                **mission.controller.delegate.autopilot_params,
                "EKF2_EV_CTRL": 4.0,
                "EKF2_EV_DELAY": 130.0,
            },
        }
    )
    return mission.model_copy(
        update={"controller": mission.controller.model_copy(update={"delegate": delegate})}
    )


def test_the_velocity_aid_is_the_vehicles_ground_velocity_in_body_axes_and_replays(tmp_path: Path) -> None:
    """Over a standing pad, delegate mode sends the camera's ground velocity beside each target
    (ODOMETRY, body FRD) from below ``velocity_aid_max_height_m``; it is the truth's within the
    slope's noise, and a log replays to the same messages."""
    mission = _with_velocity_aid(_delegate())
    path = tmp_path / "aid.mcap"
    summary, flight = asyncio.run(_fly(mission, path))
    assert summary.outcome in ("landed", "missed"), summary.lines()
    assert isinstance(flight.sim, BuiltInAutopilot)
    odometry = flight.sim.fake.stats.odometry
    log = read_log(path)
    sent = [k for k in log.ticks if k.get("landing_target") and k["landing_target"]["velocity_aid"]]
    assert len(sent) > 10 and len(odometry) == len(sent) == summary.velocity_aids_sent
    # sent about half the slope's window after the middle it holds at, plus the camera's latency:
    # what PX4, stamping them on arrival, must be told as EKF2_EV_DELAY (the summary says it)
    window_s = mission.controller.delegate.velocity_aid_window_s
    assert summary.velocity_aid_age_s is not None
    assert window_s / 2 < summary.velocity_aid_age_s < window_s / 2 + 0.15
    assert "EKF2_EV_DELAY" in "\n".join(summary.lines())
    assert {o.velocity_frame for o in odometry} == {12}  # MAV_FRAME_BODY_FRD, the one PX4 takes
    limit_m = mission.controller.delegate.velocity_aid_max_height_m
    for k in sent:  # from below the aid's height only, and never without a target beside it
        assert k["landing_target"]["offset_frd_m"][2] <= limit_m + 0.3
    # against the truth: the vehicle's velocity from its true track, at the aid's time
    truth = [(m[0], m[2]["pose"]["position"]) for m in log.messages["/truth/uav"]]
    tick_s = {m[0]: m[2]["time_s"] for m in log.messages["/tick"]}
    times = np.array([tick_s[t] for t, _ in truth])
    track = np.array([[p["x"], p["y"], p["z"]] for _, p in truth])
    order = np.argsort(times)
    times, track = times[order], track[order]
    velocity = np.gradient(track, times, axis=0)
    errors = []
    for k in sent:
        aid = k["landing_target"]["velocity_aid"]
        roll, pitch, yaw = k["telemetry"]["attitude_rpy_rad"]
        ned = rot_from_rpy(roll, pitch, yaw) @ np.array(aid["velocity_frd_mps"])
        true = np.array([np.interp(aid["time_s"], times, velocity[:, i]) for i in range(2)])
        errors.append(ned[:2] - true)
    rms_mps = float(np.sqrt(np.mean(np.square(errors))))
    assert rms_mps < 0.1, rms_mps
    report = replay(log)
    assert report.verdict(0.0) == "exact", report.as_json()


def test_a_velocity_aid_while_standing_needs_the_stationary_model() -> None:
    mission = _delegate()
    with pytest.raises(ValueError, match="no stationary model"):
        MissionConfig.model_validate(
            {
                **mission.model_dump(),
                "controller": {**mission.controller.model_dump(), "delegate": {"velocity_aid": "standing"}},
            }
        )


def test_targets_fed_before_the_hand_over_go_out_beside_the_setpoints_and_replay(tmp_path: Path) -> None:
    """``feed_before_hand_over_s``: while lander still flies, each accepted fix sends the plain
    target beside the setpoint, and the precision landing is asked for only after that long of
    unbroken feeding; the log replays to the same messages."""
    delegate = _delegate().controller.delegate.model_copy(update={"feed_before_hand_over_s": 1.5})
    base = _delegate()
    mission = base.model_copy(
        update={"controller": base.controller.model_copy(update={"delegate": delegate})}
    )
    path = tmp_path / "fed.mcap"
    summary, flight = asyncio.run(_fly(mission, path))
    assert summary.outcome in ("landed", "missed"), summary.lines()
    assert isinstance(flight.sim, BuiltInAutopilot)
    fake = flight.sim.fake
    asked_s = next(t for t, mode, result in fake.stats.mode_requests if mode == "PRECLAND")
    before = [t for t, _, _ in fake.stats.landing_targets if t < asked_s]
    assert before and asked_s - before[0] >= 1.5 - 0.1  # fed at least that long first
    # lander flew meanwhile: setpoints went out between those targets
    assert [t for t in fake.stats.setpoint_times_s if before[0] < t < asked_s]
    log = read_log(path)
    fed = [k for k in log.ticks if k.get("landing_target") and k["phase"] == "track"]
    assert fed and all(k["setpoint"] is not None for k in fed)
    report = replay(log)
    assert report.verdict(0.0) == "exact", report.as_json()


def _with_position_aid(mission: MissionConfig, after_s: float | None = 0.5) -> MissionConfig:
    delegate = mission.controller.delegate.model_copy(
        update={
            "position_aid": "always",
            "pad_reference_after_s": after_s,
            "autopilot_params": {
                **mission.controller.delegate.autopilot_params,
                "EKF2_EV_CTRL": 1.0,
                "EKF2_EV_DELAY": 60.0,
            },
        }
    )
    return mission.model_copy(
        update={"controller": mission.controller.model_copy(update={"delegate": delegate})}
    )


def _gnss_sets(fake: Any) -> list[tuple[float, float]]:
    return [
        (t, value) for t, name, value, taken in fake.stats.param_sets if name == "EKF2_GPS_CTRL" and taken
    ]


def test_the_position_aid_places_the_vehicle_over_the_pad_and_the_pad_becomes_the_reference(
    tmp_path: Path,
) -> None:
    """``position_aid`` sends, beside each target, the vehicle's position from the fix (ODOMETRY,
    LOCAL_NED) in a frame pinned at the first: against the truth it moves as the vehicle moves over
    the pad.  ``pad_reference_after_s`` clears EKF2_GPS_CTRL's position bit once the aids have run
    that long while delegated, and the flight's end sets it back; the log replays exactly."""
    mission = _with_position_aid(_delegate())
    path = tmp_path / "position.mcap"
    summary, flight = asyncio.run(_fly(mission, path))
    assert summary.outcome in ("landed", "missed"), summary.lines()
    assert isinstance(flight.sim, BuiltInAutopilot)
    fake = flight.sim.fake
    log = read_log(path)
    sent = [k for k in log.ticks if k.get("landing_target") and k["landing_target"]["position_aid"]]
    assert len(sent) > 10 and summary.position_aids_sent == len(sent)
    positioned = [o for o in fake.stats.odometry if o.pose_frame == 1]  # MAV_FRAME_LOCAL_NED, as PX4 takes it
    assert len(positioned) == len(sent)
    d = mission.controller.delegate
    for k in sent:
        aid = k["landing_target"]["position_aid"]
        height_m = k["landing_target"]["offset_frd_m"][2]
        assert aid["sd_m"] >= d.position_aid_min_sd_m
        assert aid["sd_m"] == pytest.approx(
            max(d.position_aid_min_sd_m, d.position_aid_sd_per_height * height_m), rel=0.3
        )
    assert positioned[0].position_var_x == pytest.approx(
        sent[0]["landing_target"]["position_aid"]["sd_m"] ** 2, rel=1e-4
    )
    # against the truth: the aid less the vehicle's true place over the pad is the frame's pin
    truth_at = {m[0]: m[2]["pose"]["position"] for m in log.messages["/truth/uav"]}
    pad_at = {m[0]: m[2]["pose"]["position"] for m in log.messages["/truth/ugv"]}
    tick_log_s = {m[2]["seq"]: m[0] for m in log.messages["/tick"]}
    pins = []
    for k in sent:
        at = tick_log_s[k["seq"]]
        if at in truth_at and at in pad_at:
            q, p = truth_at[at], pad_at[at]
            aid = k["landing_target"]["position_aid"]["position_ned_m"]
            pins.append((aid[0] - (q["x"] - p["x"]), aid[1] - (q["y"] - p["y"])))
    assert len(pins) > 10
    assert float(np.max(np.std(np.array(pins), axis=0))) < 0.05  # the fix's noise and latency
    # GNSS position off once the aids had run 0.5 s while delegated; back as it was at the end
    asked_s = next(t for t, mode, result in fake.stats.mode_requests if mode == "PRECLAND")
    sets = _gnss_sets(fake)
    assert [v for _, v in sets] == [6.0, 7.0], fake.stats.param_sets
    first_aid_s = min(o.time_s for o in positioned)
    assert sets[0][0] >= max(asked_s, first_aid_s) + 0.5 - 0.1
    assert fake.px4.params()["EKF2_GPS_CTRL"] == 7.0
    assert summary.pad_reference_switches == [(True, True), (False, True)]  # back on once disarmed
    assert "navigating on the pad" in "\n".join(summary.lines())
    on = [k for k in log.ticks if k.get("pad_reference")]
    assert on and all(k["phase"] in ("delegated", "touchdown", "disarm", "done") for k in on)
    report = replay(log)
    assert report.verdict(0.0) == "exact", report.as_json()


def test_a_pilot_taking_over_while_the_pad_is_the_reference_gets_gnss_back() -> None:
    mission = _short(_with_position_aid(_delegate(), after_s=0.3))
    summary, flight = _fly_taking_over(mission, lambda f: bool(f.pad_reference.restore))  # GNSS is off
    assert summary.outcome == "released", summary.lines()
    fake = flight.sim.fake
    sets = _gnss_sets(fake)
    assert [v for _, v in sets] == [6.0, 7.0], fake.stats.param_sets
    announced_s = next(t for t, mode in fake.stats.mode_announced if mode == "POSCTL")
    # given back once the pilot took it (in the same step of the fake, at the soonest), not left off
    assert sets[1][0] >= announced_s
    assert summary.pad_reference_switches == [(True, True), (False, True)]
    targets_s = [t for t, _, _ in fake.stats.landing_targets]
    assert not [t for t in targets_s if t > announced_s + 1.0 / mission.camera.frame_rate_hz + 0.05]


def test_the_pad_becomes_the_reference_after_unbroken_aids_and_lets_go_only_high_up() -> None:
    from lander.control.delegate import PadReference

    ref = PadReference(after_s=0.5, release_height_m=1.0, break_s=0.5)
    t = 0.0
    for _ in range(10):  # lander still flies: not the autopilot's landing yet
        assert not ref.update(t, False, landing=False, settling=False, height_m=4.0)
        t += 0.1
    states = []
    for _ in range(8):
        states.append(ref.update(t, True, landing=True, settling=False, height_m=4.0))
        t += 0.1
    assert states.index(True) in (5, 6) and all(states[states.index(True) :])
    # the aids stop high up: GNSS back once the break is longer than 0.5 s
    lost = [ref.update(t + 0.1 * i, False, landing=True, settling=False, height_m=None) for i in range(1, 8)]
    assert lost[:3] == [True] * 3 and not lost[-1]  # the last aid was 0.1 s before the first of these
    # on again, then the pad lost low down (as on every landing): kept to the ground and the disarm
    t += 1.0
    for _ in range(8):
        ref.update(t, True, landing=True, settling=False, height_m=0.5)
        t += 0.1
    assert ref.on
    assert all(ref.update(t + 0.1 * i, False, landing=True, settling=False, height_m=None) for i in range(20))
    assert ref.update(t + 3.0, False, landing=False, settling=True, height_m=None)
    assert not ref.update(t + 3.1, False, landing=False, settling=False, height_m=None)  # done
    assert not PadReference(None, 1.0, 0.5).update(0.0, True, landing=True, settling=False, height_m=2.0)


def test_the_pad_as_reference_needs_the_position_aid() -> None:
    mission = _delegate()
    with pytest.raises(ValueError, match=r"needs controller\.delegate\.position_aid"):
        MissionConfig.model_validate(
            {
                **mission.model_dump(),
                "controller": {**mission.controller.model_dump(), "delegate": {"pad_reference_after_s": 0.5}},
            }
        )
    with pytest.raises(ValueError, match="no stationary model"):
        MissionConfig.model_validate(
            {
                **mission.model_dump(),
                "controller": {**mission.controller.model_dump(), "delegate": {"position_aid": "standing"}},
            }
        )


def test_an_autopilot_that_does_not_offer_it_keeps_gnss_and_is_asked_once() -> None:
    from lander.vehicle.base import VehicleError, VehicleFailure
    from lander.vehicle.pad_reference import PadReferenceSwitch

    class NoGnssSwitch:
        def __init__(self) -> None:
            self.asked = 0
            self.sets: list[dict[str, float]] = []

        async def stop_gnss_position(self) -> dict[str, float]:
            self.asked += 1
            raise VehicleError(VehicleFailure.NOT_READY, "ardupilot: not offered")

        async def set_params(self, values: dict[str, float]) -> dict[str, float]:
            self.sets.append(dict(values))
            return {}

    async def go() -> tuple[NoGnssSwitch, PadReferenceSwitch, dict[str, float]]:
        vehicle = NoGnssSwitch()
        switch = PadReferenceSwitch(vehicle)  # type: ignore[arg-type]
        for wanted in (True, False, True, True, False):
            switch.follow(wanted)
            await asyncio.sleep(0)
        return vehicle, switch, await switch.close()

    vehicle, switch, left = asyncio.run(go())
    assert vehicle.asked == 1 and not vehicle.sets and not left
    assert switch.switches == [(True, False)]


def _standing_aid(name: str) -> MissionConfig:
    from lander.config import MotionModel

    mission = _delegate(name)
    delegate = mission.controller.delegate.model_copy(
        update={"position_aid": "standing", "pad_reference_after_s": 0.5}
    )
    estimator = mission.estimator.model_copy(update={"models": [MotionModel.STATIONARY, MotionModel.SINGER]})
    return mission.model_copy(
        update={
            "estimator": estimator,
            "controller": mission.controller.model_copy(update={"delegate": delegate}),
        }
    )


def test_a_standing_position_aid_goes_out_over_a_pad_at_rest_and_never_over_a_moving_robot() -> None:
    """``position_aid: standing``: aids and the pad as the reference only while the stationary
    model judges the pad standing; over a robot driving at 1 m/s neither, and GNSS keeps its
    position (the fake's lockstep stand-in; what EKF2 does with them is the SITL's)."""
    counts: dict[str, list[int]] = {}
    for name in ("sim-stationary.yaml", "sim-moving-1ms.yaml"):
        seen = counts.setdefault(name, [0, 0])

        def watch(inputs: Any, out: Any, world: Any, seen: list[int] = seen) -> None:
            if out.landing_target is not None and out.landing_target.position_aid is not None:
                seen[0] += 1
            seen[1] += bool(out.pad_reference)

        result = run_landing(_standing_aid(name), seed=1, on_tick=watch)
        # the stand-in trails a 1 m/s target as PX4 does (0/10 on SITL) and times out: not asked here
        assert name != "sim-stationary.yaml" or result.outcome in ("landed", "missed")
    aids, on_ticks = counts["sim-stationary.yaml"]
    assert aids > 20 and on_ticks > 20
    assert counts["sim-moving-1ms.yaml"] == [0, 0]
