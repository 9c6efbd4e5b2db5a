"""How a landing is judged, the same everywhere: by the truth at the contact the vehicle stays on, never
by the pipeline.

The lockstep simulator, the built-in fake autopilot and a real autopilot's SITL (with lander's
virtual robot) all call :func:`contact` when the feet reach a surface, keep what it returns in
:class:`Contacts`, and judge it by :func:`touchdown_outcome`: on the roof within
``sim.landed_radius_m`` of the pad centre, slower than the speed limits.  A contact the vehicle then
climbs away from (a bounce, a climb while lost, an autopilot's retry) is no landing: the contact
that counts is the last one, and a flight that ends in the air after one is a ``touch_and_go``.
An autopilot's land detector decides only when to disarm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lander.config import SimConfig
from lander.sim.robot import GroundRobot

Vec = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Touchdown:
    time_s: float
    on_roof: bool
    error_m: float
    horizontal_speed_mps: float  # relative to what the feet met (the roof, or the ground)
    vertical_speed_mps: float


def contact(time_s: float, robot: GroundRobot, position_ned_m: Vec, velocity_ned_mps: Vec) -> Touchdown:
    """The first contact of the feet with the roof or the ground, as the truth has it."""
    on_roof = robot.roof_contains(position_ned_m[:2])
    pad = robot.pad_center_ned_m()
    surface_v = robot.velocity_ne_mps() if on_roof else np.zeros(2)
    rel_h = velocity_ned_mps[:2] - surface_v
    return Touchdown(
        time_s=time_s,
        on_roof=on_roof,
        error_m=float(math.hypot(*(position_ned_m[:2] - pad[:2]))),
        horizontal_speed_mps=float(math.hypot(*rel_h)),
        vertical_speed_mps=float(velocity_ned_mps[2]),
    )


# feet this far above the surface they touched (or above the ground, off the roof): flying again
LIFT_OFF_M = 0.3


class Contacts:
    """A flight's contacts as the judge counts them: the one the vehicle stays on, and the one it
    last climbed away from."""

    def __init__(self) -> None:
        self.touchdown: Touchdown | None = None  # the latest contact, the vehicle still on it
        self.left: Touchdown | None = None  # the contact it lifted off from, while flying again
        self.lift_offs = 0

    @property
    def judged(self) -> Touchdown | None:
        """The contact the outcome is judged by: the one stayed on, else the one flown off from."""
        return self.touchdown or self.left

    def touched(self, td: Touchdown) -> None:
        """A contact at ``td``, when the vehicle is not already on one."""
        if self.touchdown is None:
            self.touchdown, self.left = td, None

    def clearance(self, above_surface_m: float) -> bool:
        """The feet are this high above what is under them: True when that is a lift-off."""
        if self.touchdown is None or above_surface_m <= LIFT_OFF_M:
            return False
        self.left, self.touchdown = self.touchdown, None
        self.lift_offs += 1
        return True

    def outcome(self, sim: SimConfig) -> str | None:
        """landed, crashed, missed, touch_and_go (a crash stays one), or None: never touched."""
        if self.touchdown is not None:
            return touchdown_outcome(sim, self.touchdown)
        if self.left is None:
            return None
        return "crashed" if touchdown_outcome(sim, self.left) == "crashed" else "touch_and_go"


def touchdown_outcome(sim: SimConfig, td: Touchdown) -> str:
    """landed (on the roof, near the centre, gently), crashed (too fast) or missed."""
    too_fast = td.vertical_speed_mps > sim.landed_max_vertical_speed_mps or (
        td.on_roof and td.horizontal_speed_mps > sim.landed_max_horizontal_speed_mps
    )
    if too_fast:
        return "crashed"
    if td.on_roof and td.error_m <= sim.landed_radius_m:
        return "landed"
    return "missed"
