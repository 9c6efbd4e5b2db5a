"""How a landing is judged, the same everywhere: by the truth at first contact, never by the pipeline.

The lockstep simulator, the built-in fake autopilot and a real autopilot's SITL (with lander's
virtual robot) all call :func:`contact` when the feet first reach a surface and
:func:`touchdown_outcome` on what it recorded: on the roof within ``sim.landed_radius_m`` of the pad
centre, slower than the speed limits.  An autopilot's land detector decides only when to disarm.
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
