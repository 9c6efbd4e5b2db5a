"""The controller seam: what any landing controller is given each tick and what it returns.

The pipeline decides *what* to do in each phase (fly to a point, follow the pad while descending
this fast or holding that altitude, ask for a given velocity) as :class:`PhaseTargets`; a
:class:`Controller` decides *how*, and returns a NED velocity setpoint with a flat mapping of its
own diagnostics, which the recorder writes as they come.  Which controller flies is
``controller.type`` in the mission (:func:`lander.control.make_controller`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from lander.control.view import ViewLimit
from lander.estimation.target import TargetEstimate

Vec = NDArray[np.float64]
Diagnostic = float | bool | tuple[float, ...]


class TargetKind(StrEnum):
    GO_TO = "go_to"  # fly to a point at up to a speed (takeoff, search, holds)
    FOLLOW_PAD = "follow_pad"  # follow the estimated pad horizontally, vertical as given
    VELOCITY = "velocity"  # ask for exactly this velocity (on the roof, hovering blind)


@dataclass(frozen=True, slots=True)
class VehicleState:
    position_ned_m: Vec  # the autopilot's (absolute tasks: waypoints, altitude holds)
    nav_ned_m: Vec  # dead-reckoned, the frame the pad estimate lives in
    velocity_ned_mps: Vec
    dt_s: float


@dataclass(frozen=True, slots=True)
class PhaseTargets:
    kind: TargetKind
    point_ned_m: Vec | None = None  # GO_TO: the point (its down component: the altitude)
    max_speed_mps: float = 0.0  # GO_TO
    aim_ned_m: Vec | None = None  # FOLLOW_PAD: where the vehicle should be (pad, or ahead of it)
    down_mps: float | None = None  # FOLLOW_PAD: descend this fast …
    hold_down_m: float | None = None  # … or hold this altitude (NED down)
    feedforward_weight: float = 1.0  # FOLLOW_PAD: trust in the pad's estimated velocity, 0..1
    integrate: bool = False  # FOLLOW_PAD: integral action allowed
    view: ViewLimit | None = None  # FOLLOW_PAD: keep the pad in view
    velocity_ned_mps: tuple[float, float, float] | None = None  # VELOCITY
    slew: bool = True  # VELOCITY: through the setpoint's acceleration limit


@dataclass(frozen=True, slots=True)
class ControlOutput:
    velocity_ned_mps: tuple[float, float, float]
    diagnostics: Mapping[str, Diagnostic]


class Controller(Protocol):
    """A landing controller: pure, time and state come in."""

    @property
    def last_mps(self) -> tuple[float, float, float]:
        """The setpoint it returned last (the slew origin; the contact detector reads it)."""
        ...

    def observe(self, time_s: float, dt_s: float, vehicle_velocity_mps: Vec) -> None:
        """Once a tick, before :meth:`command`, with the vehicle's velocity."""
        ...

    def reset(self) -> None:
        """Bumpless restart of any internal state (integrators), keeping the last setpoint."""
        ...

    def command(
        self, vehicle: VehicleState, estimate: TargetEstimate | None, targets: PhaseTargets
    ) -> ControlOutput: ...
