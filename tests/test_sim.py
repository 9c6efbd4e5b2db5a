from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lander.cli import main
from lander.config import MissionConfig, SimConfig, SimFaultsConfig, SimUgvConfig, UgvPath, load_mission
from lander.estimation.target import TargetEstimate
from lander.fsm import Phase
from lander.pipeline import LandingPipeline, TickInputs, TickOutput
from lander.sim.lockstep import run_landing
from lander.sim.world import World
from lander.telemetry import Command, FlightMode

ROOT = Path(__file__).resolve().parents[1]


def _phases(result) -> list[tuple[Phase, Phase]]:  # type: ignore[no-untyped-def]
    return [(t.source, t.target) for t in result.transitions]


@pytest.mark.parametrize("name", ["thesis_stationary_1", "thesis_moving_1mps", "thesis_diagonal_2mps"])
def test_thesis_scenarios_land_on_the_pad(name: str) -> None:
    mission = load_mission(ROOT / f"missions/{name}.yaml")
    result = run_landing(mission, seed=1)
    assert result.outcome == "landed"
    assert result.touchdown_error_m is not None and result.touchdown_error_m <= 0.10
    assert result.touchdown_rel_speed_mps is not None
    assert result.touchdown_rel_speed_mps[0] <= 0.5
    # the final descent's flare: the feet meet the roof near the contact speed, not the commit speed
    contact_mps = mission.controller.contact_speed_mps
    assert contact_mps - 0.05 <= result.touchdown_rel_speed_mps[1] <= 0.7
    assert result.final_phase is Phase.DONE
    assert (Phase.DESCEND, Phase.COMMIT) in _phases(result)
    assert (Phase.DISARM, Phase.DONE) in _phases(result)


def test_a_robot_braking_at_3mps2_is_landed_in_a_stop() -> None:
    """hard_stop_and_go_brake_2mps: the descent quickens only once the stationary model says the
    pad stands (and the recorded gate says so), and the vehicle touches down while it stands."""
    # seed 0 arrives at the commit height at 2.4 m/s, 0.13 m off-centre: it commits on the predicted
    # touchdown, as the roof can no longer be avoided (it used to climb, touch and lift off)
    mission = load_mission(ROOT / "missions/hard_stop_and_go_brake_2mps.yaml")
    standing: list[tuple[float, float]] = []  # (robot's true speed, chosen down speed) while standing
    moving_fast: list[float] = []  # down speeds chosen while the pad was not judged standing
    robot_at_touchdown_mps: list[float] = []

    def watch(inputs: TickInputs, out: TickOutput, world: World) -> None:
        if out.transition is not None and out.transition.target is Phase.TOUCHDOWN:
            robot_at_touchdown_mps.append(world.robot.speed_mps)
        gate = out.record.descent_gate
        if gate is None or gate.descend_speed_mps <= 0.0:
            return
        if gate.pad_standing:
            standing.append((world.robot.speed_mps, gate.descend_speed_mps))
        else:
            moving_fast.append(gate.descend_speed_mps)

    result = run_landing(mission, seed=0, on_tick=watch)
    assert result.outcome == "landed"
    assert result.touchdown_rel_speed_mps is not None and result.touchdown_rel_speed_mps[0] <= 0.5
    # contact is confirmed a few ticks after the feet meet the roof: by then it may be starting
    assert robot_at_touchdown_mps and robot_at_touchdown_mps[0] < 0.5
    assert standing and max(v for _, v in standing) >= 2.5
    # judged standing only while the robot stands or all but (the verdict lags a start by < 0.5 s)
    assert np.mean([speed < 0.1 for speed, _ in standing]) > 0.9
    assert max(moving_fast, default=0.0) <= mission.controller.descent_speed_near_mps + 0.3


def test_same_seed_same_flight_bit_for_bit() -> None:
    mission = load_mission(ROOT / "missions/thesis_moving_1mps.yaml")
    a: list[TickOutput] = []
    b: list[TickOutput] = []
    run_landing(mission, 4, on_tick=lambda i, o, w: a.append(o))
    run_landing(mission, 4, on_tick=lambda i, o, w: b.append(o))
    assert len(a) == len(b) > 100
    assert [(o.setpoint, o.phase, o.command) for o in a] == [(o.setpoint, o.phase, o.command) for o in b]


def test_never_descends_without_a_fresh_detection() -> None:
    mission = load_mission(ROOT / "missions/thesis_moving_2mps.yaml")
    fresh_s = mission.fsm.fresh_fix_max_age_s
    violations = []

    def check(inp: TickInputs, out: TickOutput, world: World) -> None:
        p = out.phase
        if out.setpoint is None or p in (Phase.COMMIT, Phase.TOUCHDOWN, Phase.DISARM):
            return
        est = out.record.estimate
        descending = out.setpoint.velocity_ned_mps[2] > 0.3
        if descending and (est is None or est.age_s > fresh_s):
            violations.append((inp.time_s, p, out.setpoint))

    result = run_landing(mission, 2, on_tick=check)
    assert result.outcome == "landed"
    assert not violations, violations[:5]


def test_lost_target_predicts_then_climbs_and_researches() -> None:
    base = load_mission(ROOT / "missions/thesis_moving_1mps.yaml")
    assert base.sim is not None
    sim = base.sim.model_copy(
        update={"faults": SimFaultsConfig(camera_freeze_at_s=4.0, camera_freeze_for_s=3.0)}
    )
    result = run_landing(base.model_copy(update={"sim": sim}), 0)
    pairs = _phases(result)
    assert (Phase.LOST, Phase.REACQUIRE) in pairs
    lost = next(t for t in result.transitions if t.target is Phase.LOST and t.time_s >= 4.0)
    expired = next(t for t in result.transitions if t.target is Phase.REACQUIRE)
    # lost once the last detection is guards.lost_after_s old; expired once it is lost_timeout_s old
    expected_s = base.fsm.lost_timeout_s - base.fsm.guards.lost_after_s
    assert expired.time_s - lost.time_s == pytest.approx(expected_s, abs=0.15)
    assert result.retries >= 1
    assert all(t.reason for t in result.transitions)


def test_retries_exhausted_aborts() -> None:
    base = load_mission(ROOT / "missions/thesis_moving_1mps.yaml")
    assert base.sim is not None
    sim = base.sim.model_copy(
        update={"faults": SimFaultsConfig(camera_freeze_at_s=4.0, camera_freeze_for_s=60.0)}
    )
    fsm = base.fsm.model_copy(update={"max_retries": 0})
    result = run_landing(base.model_copy(update={"sim": sim, "fsm": fsm}), 0)
    assert result.outcome == "aborted"
    assert result.transitions[-1].target is Phase.ABORT
    assert result.transitions[-1].reason == "no retries left"
    # the abort hands over to the fake autopilot's own land (the one model `lander fly` talks to),
    # which lands it and disarms
    modes = [mode for _, mode, _ in result.autopilot_modes]
    assert modes[0] == "OFFBOARD" and modes[-2:] == ["LAND", "READY"]
    assert result.disarmed


def test_search_timeout_and_battery_abort() -> None:
    far = MissionConfig(
        sim=SimConfig(timeout_s=40.0, ugv=SimUgvConfig(start_ned_m=(30.0, 30.0), path=UgvPath.STATIONARY))
    )
    far = far.model_copy(update={"fsm": far.fsm.model_copy(update={"search_timeout_s": 5.0})})
    result = run_landing(far, 0)
    assert result.outcome == "aborted"
    assert (Phase.SEARCH, Phase.ABORT) in _phases(result)
    assert result.transitions[-1].reason == "no pad found within the search time"

    drain = MissionConfig(sim=SimConfig(faults=SimFaultsConfig(battery_drain_per_s=0.2)))
    result = run_landing(drain, 0)
    assert result.outcome == "aborted"
    assert result.transitions[-1].reason == "battery below the abort threshold"


def test_pilot_takeover_stops_commanding_at_once() -> None:
    mission = load_mission(ROOT / "missions/thesis_stationary_9.yaml")
    outputs: list[TickOutput] = []

    def takeover(inp: TickInputs, out: TickOutput, world: World) -> None:
        outputs.append(out)
        if inp.time_s >= 3.0:
            world.flight_mode = FlightMode.POSCTL

    result = run_landing(mission, 0, on_tick=takeover)
    released = [o for o in outputs if o.phase is Phase.RELEASED]
    assert released, "the takeover was not noticed"
    # noticed on the next telemetry sample and tick: well within 0.1 s, and nothing sent after
    assert released[0].time_s - 3.0 <= 0.1
    assert all(o.setpoint is None and o.command is Command.RELEASE for o in released)
    assert all(o.setpoint is not None for o in outputs if o.time_s < 3.0)
    assert result.final_phase is Phase.RELEASED
    assert result.outcome == "aborted"


def test_cli_sim_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["sim", "--config", str(ROOT / "missions/thesis_stationary_9.yaml"), "--seeds", "2", "--json"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert [r["seed"] for r in out["runs"]] == [0, 1]
    assert set(out["runs"][0]) == {
        "seed",
        "outcome",
        "time_to_land_s",
        "touchdown_error_m",
        "touchdown_rel_speed_mps",
        "retries",
    }
    assert out["summary"]["runs"] == 2 and out["summary"]["landed"] == 2
    assert set(out["summary"]["time_to_land_s"]) == {"p50", "p95"}


def test_cli_sim_without_sim_section(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "live.yaml"
    p.write_text("name: live\n")
    assert main(["sim", "--config", str(p)]) == 2
    assert "no `sim:` section" in capsys.readouterr().err


def _with_faults(mission: MissionConfig, **faults: object) -> MissionConfig:
    assert mission.sim is not None
    sim = mission.sim.model_copy(update={"faults": mission.sim.faults.model_copy(update=faults)})
    return mission.model_copy(update={"sim": sim})


@pytest.mark.parametrize("bias", [(0.5, 0.0), (0.0, -0.5), (0.35, 0.35)])
def test_a_biased_velocity_estimate_still_lands_on_the_pad(bias: tuple[float, float]) -> None:
    """The vehicle flies setpoint − bias (as PX4's velocity loop closes on its estimate): the
    dead-reckoned pad frame feeds the bias forward away instead of hovering beside the pad."""
    mission = _with_faults(
        load_mission(ROOT / "missions/thesis_moving_1mps.yaml"), velocity_bias_ned_mps=bias
    )
    result = run_landing(mission, seed=2)
    assert result.outcome == "landed"
    assert result.touchdown_error_m is not None and result.touchdown_error_m <= 0.10
    assert result.retries == 0


def test_a_position_reset_mid_descent_still_lands_on_the_pad() -> None:
    base = load_mission(ROOT / "missions/thesis_moving_1mps.yaml")
    clean = run_landing(base, seed=3)
    descend = next(t.time_s for t in clean.transitions if t.target is Phase.DESCEND)
    commit = next(t.time_s for t in clean.transitions if t.target is Phase.COMMIT)
    mid = 0.5 * (descend + commit)
    mission = _with_faults(base, position_reset_at_s=mid, position_reset_ned_m=(1.0, -0.8, 0.0))
    seen: list[float] = []

    def watch(inputs: TickInputs, out: TickOutput, world: World) -> None:
        if abs(inputs.time_s - mid) < 0.05:
            seen.append(float(world.position_reset[0]))

    result = run_landing(mission, seed=3, on_tick=lambda i, o, w: watch(i, o, w))
    assert any(x == 1.0 for x in seen), "the reset did not happen mid-descent"
    assert result.outcome == "landed"
    assert result.touchdown_error_m is not None and result.touchdown_error_m <= 0.10


def test_a_pilot_takeover_in_lockstep_releases_control() -> None:
    """The lockstep simulator reads the same fault schedule as the fake autopilot."""
    base = load_mission(ROOT / "missions/thesis_moving_1mps.yaml")
    result = run_landing(_with_faults(base, pilot_takeover_at_s=3.0), seed=1)
    assert result.final_phase is Phase.RELEASED
    assert result.outcome == "aborted"
    released = next(t for t in result.transitions if t.target is Phase.RELEASED)
    assert 3.0 <= released.time_s <= 3.2


def test_a_link_drop_is_refused_by_the_lockstep_simulator(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (
        (ROOT / "missions/sim-stationary.yaml")
        .read_text()
        .replace("sim:\n", "sim:\n  faults:\n    link_drop_at_s: 5.0\n", 1)
    )
    path = tmp_path / "drop.yaml"
    path.write_text(text.replace("pad: pads/", f"pad: {ROOT}/missions/pads/"))
    assert main(["sim", "--config", str(path), "--seeds", "1"]) == 2
    assert "needs a MAVLink link" in capsys.readouterr().err


def test_losing_the_pad_low_climbs_to_the_floor_instead_of_holding() -> None:
    """With the pad out of view below fsm.lost_min_height_m, the hold is at the floor: an
    autopilot's altitude decimetres off (PX4 SITL) must not sink the vehicle onto the ground."""
    base = load_mission(ROOT / "missions/thesis_stationary_5.yaml")
    low: list[float] = []

    def find_low(inputs: TickInputs, out: TickOutput, world: World) -> None:
        h = out.record.height_over_pad_m
        if out.phase is Phase.DESCEND and h is not None and 0.85 < h < 0.95 and not low:
            low.append(inputs.time_s)

    run_landing(base, seed=1, on_tick=find_low)
    assert low, "the clean run never descended through 0.8 m"
    mission = _with_faults(base, camera_freeze_at_s=low[0], camera_freeze_for_s=1.5)
    heights: list[float] = []

    def watch(inputs: TickInputs, out: TickOutput, world: World) -> None:
        if out.phase is Phase.LOST:
            q = world.quad.state.position_ned_m
            roof = -world.sim.ugv.roof_height_m
            heights.append(roof - float(q[2]))

    result = run_landing(mission, seed=1, on_tick=watch)
    assert heights, "the freeze did not lose the pad"
    # entered low (~0.6 m), it climbs towards the 1 m floor while the pad is out of view
    assert heights[0] < 0.8 and max(heights) - heights[0] >= 0.2  # measured 0.24 m in the 1.5 s
    # and never sinks much below where it lost the pad: it comes in at up to 1.2 m/s, and the
    # vertical loop takes a quarter second to turn that round (measured: 0.07 m)
    assert min(heights) >= heights[0] - 0.1
    assert result.outcome == "landed"


def test_facing_across_the_path_lays_the_wide_field_of_view_along_it() -> None:
    """With `yaw_wide_axis_along_path`, a vehicle tracking the 2 m/s robot (driving along 45°)
    turns until its image's wide axis (body right, 69° against 43°) lies along the robot's path,
    and still lands; without it the yaw holds where it started."""
    base = load_mission(ROOT / "missions/thesis_diagonal_2mps.yaml")
    assert base.sim is not None
    course_deg = base.sim.ugv.heading_deg

    def flown(on: bool) -> tuple[str, list[float]]:
        ctl = base.controller.model_copy(update={"yaw_wide_axis_along_path": on})
        yaws: list[float] = []

        def watch(i: object, out: TickOutput, w: object) -> None:
            if out.phase in (Phase.DESCEND, Phase.COMMIT) and out.setpoint is not None:
                yaws.append(out.setpoint.yaw_deg)

        result = run_landing(base.model_copy(update={"controller": ctl}), seed=1, on_tick=watch)
        return result.outcome, yaws

    outcome, yaws = flown(True)
    assert outcome == "landed" and yaws
    off_path_deg = [abs((y + 90.0 - course_deg + 90.0) % 180.0 - 90.0) for y in yaws[len(yaws) // 2 :]]
    assert max(off_path_deg) < 10.0  # the wide axis (yaw + 90°) along the course, either way
    outcome, yaws = flown(False)
    assert outcome == "landed" and max(yaws) - min(yaws) < 1e-9


def test_a_non_finite_pad_velocity_never_turns_the_yaw_into_nan() -> None:
    """Facing across the path reads the pad's velocity: a non-finite one holds the yaw."""
    base = load_mission(ROOT / "missions/thesis_diagonal_2mps.yaml")
    ctl = base.controller.model_copy(update={"yaw_wide_axis_along_path": True})
    pipeline = LandingPipeline(base.model_copy(update={"controller": ctl}))
    pipeline.fsm.phase = Phase.DESCEND
    pipeline.yaw_sp_deg = 30.0
    for bad in (math.nan, math.inf):
        est = TargetEstimate(
            position_ned_m=np.zeros(3),
            velocity_ned_mps=np.array([bad, 1.0, 0.0]),
            position_std_m=0.05,
            velocity_std_mps=0.1,
            age_s=0.0,
            yaw_ned_deg=None,
            velocity_std_at_fix_mps=0.1,
        )
        assert pipeline._yaw(0.05, None, est) == 30.0  # type: ignore[arg-type]
    good = TargetEstimate(
        position_ned_m=np.zeros(3),
        velocity_ned_mps=np.array([0.0, 2.0, 0.0]),  # driving east: the wide axis along it is yaw 0 or 180
        position_std_m=0.05,
        velocity_std_mps=0.1,
        age_s=0.0,
        yaw_ned_deg=None,
        velocity_std_at_fix_mps=0.1,
    )
    assert 0.0 < pipeline._yaw(0.05, None, good) < 30.0  # type: ignore[arg-type]  # turning, rate-limited


def test_lockstep_judge_counts_the_contact_the_vehicle_stays_on() -> None:
    """A contact climbed away from (lander's climb while lost, an autopilot's retry) is no landing:
    the flight that ends in the air after it is a touch_and_go; a later contact is the one judged."""
    mission = load_mission(ROOT / "missions/sim-stationary.yaml")
    assert mission.sim is not None
    calm = {
        "wind": mission.sim.wind.model_copy(update={"gust_mps": 0.0, "mean_ned_mps": (0.0, 0.0, 0.0)}),
        "telemetry": mission.sim.telemetry.model_copy(update={"velocity_bias_std_mps": 0.0}),
    }
    sim = mission.sim.model_copy(update=calm)
    world = World(mission, sim, seed=0)
    pad = world.robot.pad_center_ned_m()
    world.quad.state.position_ned_m = np.array([pad[0], pad[1], pad[2] - 1.0])
    world.quad.state.on_ground = False
    dt = 1.0 / sim.physics_rate_hz

    def fly(velocity_ned_mps: tuple[float, float, float], seconds: float) -> None:
        for _ in range(int(seconds / dt)):
            world.step(dt, np.array(velocity_ned_mps), 0.0)

    fly((0.0, 0.0, 0.5), 4.0)  # down onto the pad, gently
    assert world.touchdown is not None and world.contacts.outcome(sim) == "landed"
    fly((0.0, 0.0, -1.0), 2.0)  # and off it again
    assert world.touchdown is None and world.contacts.lift_offs == 1
    assert world.contacts.outcome(sim) == "touch_and_go"
    left = world.contacts.judged  # what a touch-and-go reports: where it touched
    assert left is not None and left.on_roof and left.error_m < 0.05
    fly((0.0, 0.0, 0.5), 6.0)  # down again
    assert world.contacts.outcome(sim) == "landed" and world.contacts.lift_offs == 1
