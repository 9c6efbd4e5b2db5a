"""The vehicle protocol (connect, arm, take off, offboard velocity, land, telemetry) and its errors."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from lander.frames import Attitude
from lander.telemetry import LandingTarget, Setpoint, Telemetry


@dataclass(frozen=True, slots=True)
class PrecisionLandingParams:
    """What an autopilot's precision landing was found set to, before take-off."""

    values: dict[str, float]  # each parameter of its profile's list, as read
    # the gain (1/s) its precision landing flies to a target position with, where it has one:
    # a proportional approach settles a velocity v that far as v / gain beside its target
    target_gain_param: str | None = None

    @property
    def target_gain_per_s(self) -> float | None:
        gain = self.values.get(self.target_gain_param) if self.target_gain_param else None
        return gain if gain is not None and gain > 0.0 else None


class VehicleFailure(StrEnum):
    """Why the vehicle could not do what was asked; each maps to an exit code of `lander fly`."""

    CONNECT = "connect"  # no autopilot answered on the connection url
    NOT_READY = "not_ready"  # the autopilot never reported itself ready to arm
    ARMING_REFUSED = "arming_refused"
    TAKEOFF_FAILED = "takeoff_failed"
    OFFBOARD_REFUSED = "offboard_refused"
    LINK_LOST = "link_lost"
    COMMAND_FAILED = "command_failed"


@dataclass(frozen=True, slots=True)
class VehicleTruth:
    """A simulator's true state of the vehicle (not the autopilot's estimate), local NED."""

    received_s: float
    position_ned_m: tuple[float, float, float]
    velocity_ned_mps: tuple[float, float, float]
    rot_ned_frd: NDArray[np.float64]


class VehicleError(Exception):
    def __init__(self, failure: VehicleFailure, message: str) -> None:
        super().__init__(message)
        self.failure = failure
        self.message = message


class ParamsNotSet(VehicleError):
    """A parameter the autopilot does not have or did not take; ``previous`` holds what the ones
    set before it were, to be set back."""

    def __init__(self, message: str, previous: dict[str, float]) -> None:
        super().__init__(VehicleFailure.NOT_READY, f"autopilot parameters: {message}")
        self.previous = dict(previous)


class Vehicle(Protocol):
    """An autopilot flown by velocity setpoints.  All times are on the app's clock."""

    async def connect(self, timeout_s: float) -> None: ...
    async def run_telemetry(self) -> None:
        """Keep the telemetry snapshot current until cancelled."""
        ...

    async def wait_ready(self, timeout_s: float) -> None: ...
    async def arm(self) -> None: ...
    async def takeoff(self, altitude_m: float) -> None: ...
    async def start_offboard(self, first: Setpoint) -> None: ...
    async def send_setpoint(self, setpoint: Setpoint) -> bool:
        """Send one setpoint; False (and nothing sent) once a pilot has taken over."""
        ...

    async def stop_offboard(self) -> None: ...
    async def land(self) -> None: ...
    async def hold(self) -> None: ...
    async def disarm(self) -> None: ...
    async def force_disarm(self) -> None:
        """Disarm whatever the autopilot's land detector says (MAVLink's force flag); after the
        precision landing of an autopilot whose profile forbids it (PX4's), a plain disarm."""
        ...

    async def close(self) -> None: ...

    async def set_params(self, values: Mapping[str, float]) -> dict[str, float]:
        """Set autopilot parameters; what each was.  Raises :class:`ParamsNotSet`."""
        ...

    # delegate mode: the autopilot's own precision landing, fed with lander's target
    async def check_precision_landing(self) -> PrecisionLandingParams:
        """Its precision-landing parameters; a VehicleError names each that must change."""
        ...

    async def start_precision_landing(self) -> None: ...
    async def send_landing_target(self, target: LandingTarget) -> bool:
        """Send one LANDING_TARGET; False (and nothing sent) once a pilot has taken over."""
        ...

    async def stop_gnss_position(self) -> dict[str, float]:
        """Turn the estimator's GNSS position fusion off, to navigate on the position aid; what the
        parameters it changed were (set them back with :meth:`set_params`).  A VehicleError where
        it is not offered."""
        ...

    @property
    def landing_targets_sent(self) -> int: ...

    @property
    def velocity_aid_age_s(self) -> tuple[int, float | None]:
        """Velocity aids sent beside the targets, and how old they were when sent (median, s)."""
        ...

    @property
    def position_aid_age_s(self) -> tuple[int, float | None]:
        """Position aids sent beside the targets, and how old they were when sent (median, s)."""
        ...

    def telemetry(self) -> Telemetry | None:
        """The latest complete snapshot, or None before one has arrived."""
        ...

    def attitude_at(self, time_s: float) -> Attitude | None:
        """The attitude at an earlier instant (a frame's capture), from recent telemetry."""
        ...

    def last_message_s(self) -> float | None:
        """When anything was last heard from the autopilot."""
        ...

    @property
    def released(self) -> bool:
        """A pilot or ground station took the vehicle out of offboard: never command again."""
        ...

    @property
    def setpoints_sent(self) -> int: ...

    async def request_truth(self, rate_hz: float) -> bool:
        """Ask a simulator for the vehicle's true state; False where there is none."""
        ...

    def truth(self) -> VehicleTruth | None:
        """The latest true state from a simulator (None on a real vehicle)."""
        ...
