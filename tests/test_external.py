"""The virtual robot around an external autopilot: first contact judged from sampled truth."""

from __future__ import annotations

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


def test_contact_between_truth_samples_is_judged_by_the_approach_not_the_stop() -> None:
    """PX4 SIH stops the vehicle on its ground, which knows no robot: the first truth sample at the
    surface can already be at rest while the virtual robot drives on under it."""
    mission = _mission()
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

    sample(0.0, (0.0, 0.0, 0.0))  # disarmed at rest: where the ground is
    armed[0] = True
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
