"""Builds a flight from a mission: which vehicle adapter, which camera, which simulated world.

The one place that names concrete adapters; :class:`lander.app.Flight` only sees the protocols.
A second autopilot adapter or a new camera driver is added here, not inside the flight.
"""

from __future__ import annotations

from lander.app import Flight, FlightParts
from lander.camera.base import CameraError, FrameSource
from lander.clock import Clock, MonotonicClock
from lander.config import MissionConfig
from lander.record.base import Recorder
from lander.sim.harness import harness_for
from lander.vehicle.mavsdk_vehicle import MavsdkVehicle


def flight_parts(mission: MissionConfig, clock: Clock) -> FlightParts:
    sim = harness_for(mission)
    url = sim.connection_url(mission.connection.url) if sim is not None else mission.connection.url
    vehicle = MavsdkVehicle(mission.connection.model_copy(update={"url": url}), mission.controller, clock)

    def camera() -> FrameSource:
        if mission.camera.source == "sim":
            if sim is None:
                raise CameraError("camera.source is 'sim' but the mission has no `sim:` section")
            return sim.camera_source(vehicle, clock)
        from lander.camera.opencv_source import OpenCvSource

        return OpenCvSource(mission.camera, clock)

    return FlightParts(vehicle=vehicle, camera=camera, sim=sim)


def build_flight(
    mission: MissionConfig,
    recorder: Recorder | None = None,
    clock: Clock | None = None,
    record_path: str | None = None,
) -> Flight:
    """The flight `lander fly` flies for ``mission``."""
    clock = clock or MonotonicClock()
    return Flight(
        mission, flight_parts(mission, clock), recorder=recorder, clock=clock, record_path=record_path
    )
