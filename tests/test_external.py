"""The virtual robot around an external autopilot: contacts judged from sampled truth."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from lander.config import MissionConfig, load_mission
from lander.frames import Attitude
from lander.sim.external import ExternalWorld
from lander.sim.judge import touchdown_outcome
from lander.telemetry import FlightMode, LandedState, Telemetry
from lander.vehicle.base import VehicleTruth

ROOT = Path(__file__).resolve().parents[1]


class _Clock:
    def __init__(self) -> None:
        self.t_s = 100.0

    def now_s(self) -> float:
        return self.t_s


def _mission() -> MissionConfig:
    base = load_mission(ROOT / "missions/px4-sitl-virtual-camera.yaml")
    assert base.sim is not None
    ugv = base.sim.ugv.model_copy(update={"start_ned_m": (0.0, 0.0), "speed_mps": 1.0, "start_delay_s": 0.0})
    return base.model_copy(update={"sim": base.sim.model_copy(update={"ugv": ugv})})


Sample = Callable[[float, tuple[float, float, float]], None]


def _world(mission: MissionConfig) -> tuple[ExternalWorld, Sample]:
    """The world, and a function that hands it the next truth sample (30 Hz) just off the pad's
    centre, at a down position and velocity, armed after the first sample (at rest on the ground)."""
    clock = _Clock()
    truth: list[VehicleTruth] = []
    armed = [False]

    def telemetry() -> Telemetry:
        return Telemetry(
            clock.t_s, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), Attitude(0.0, 0.0, 0.0), armed[0],
            LandedState.IN_AIR, FlightMode.OFFBOARD, 1.0,
        )  # fmt: skip

    world = ExternalWorld(mission, clock, telemetry, lambda: truth[-1] if truth else None)
    period_s = 1.0 / 30.0

    def sample(d_m: float, velocity: tuple[float, float, float]) -> None:
        clock.t_s += period_s
        pad = world._robot.pad_center_ned_m() + np.array([*world._robot.velocity_ne_mps(), 0.0]) * period_s
        truth.append(VehicleTruth(clock.t_s, (float(pad[0]) + 0.03, float(pad[1]), d_m), velocity, np.eye(3)))
        world.camera_view()
        armed[0] = True

    return world, sample


def test_contact_between_truth_samples_is_judged_by_the_approach_not_the_stop() -> None:
    """PX4 SIH stops the vehicle on its ground, which knows no robot: the first truth sample at the
    surface can already be at rest while the virtual robot drives on under it."""
    mission = _mission()
    world, sample = _world(mission)
    sample(0.0, (0.0, 0.0, 0.0))  # disarmed at rest: where the ground is
    for _ in range(20):
        sample(-3.0, (1.0, 0.0, 0.0))  # riding along, 3 m up
    # the commit: 1.2 m/s down; the last sample above the surface is 4 cm up...
    sample(-0.04, (1.0, 0.0, 1.2))
    assert world.touchdown is None
    # ...and the next one is on SIH's ground, stopped, while the robot keeps driving
    sample(0.0, (0.0, 0.0, 0.0))
    td = world.touchdown
    assert td is not None and td.on_roof
    assert abs(td.vertical_speed_mps - 1.2) < 1e-9
    assert td.horizontal_speed_mps < 0.2  # relative to the robot it rode along with
    assert td.error_m < 0.05
    assert mission.sim is not None and touchdown_outcome(mission.sim, td) == "landed"


def test_a_contact_climbed_away_from_is_a_touch_and_go_and_the_next_contact_counts() -> None:
    """An autopilot's retry or a climb while lost lifts the vehicle off the pad it touched: that
    contact was no landing (the flight ends in the air: touch_and_go), and a later one is judged."""
    mission = _mission()
    assert mission.sim is not None
    world, sample = _world(mission)
    sample(0.0, (0.0, 0.0, 0.0))
    for _ in range(20):
        sample(-3.0, (1.0, 0.0, 0.0))
    sample(0.0, (1.0, 0.0, 0.5))  # a gentle contact, on the pad
    assert world.contacts.outcome(mission.sim) == "landed"
    sample(-0.2, (1.0, 0.0, -0.5))  # a hop, less than a lift-off
    assert world.contacts.outcome(mission.sim) == "landed"
    sample(-1.0, (1.0, 0.0, -0.5))  # climbing away
    assert world.touchdown is None and world.contacts.lift_offs == 1
    assert world.contacts.outcome(mission.sim) == "touch_and_go"
    sample(0.0, (1.0, 0.0, 2.0))  # down again, too fast this time
    assert world.touchdown is not None and world.contacts.outcome(mission.sim) == "crashed"
