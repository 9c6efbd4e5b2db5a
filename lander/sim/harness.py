"""The simulated world around a live flight, behind one small protocol the flight knows.

`lander fly` with a ``sim:`` section flies one of two harnesses:

* :class:`BuiltInAutopilot` (``sim.vehicle: internal``): the fake PX4 in this process, on a UDP port
  of its own, stepping the world on real time; the camera renders from the world's truth.
* :class:`VirtualRobot` (``sim.vehicle: external``): a real autopilot (PX4 or ArduPilot SITL, or a
  fake in another process) flies; lander drives the robot and renders the camera from the
  vehicle's truth message (:mod:`lander.sim.external`).

Either judges first contact from truth (:mod:`lander.sim.judge`), never from the pipeline.  The
flight owns neither: it asks for a URL, a camera, the truth to record and the touchdown.
"""

from __future__ import annotations

import asyncio
from typing import Protocol

import structlog

from lander.camera.base import FrameSource
from lander.clock import Clock
from lander.config import MissionConfig
from lander.sim.camera import CameraView
from lander.sim.external import ExternalWorld, TruthUse
from lander.sim.judge import Contacts, Touchdown
from lander.sim.sitl import free_port
from lander.vehicle.base import Vehicle

log = structlog.get_logger("lander.sim")


class SimHarness(Protocol):
    """What a flight needs of a simulated world."""

    def connection_url(self, mission_url: str) -> str:
        """Where the vehicle adapter connects (a built-in autopilot brings its own port)."""
        ...

    async def start(self) -> None:
        """Before the vehicle connects."""
        ...

    async def run(self) -> None:
        """The world's own task, until cancelled: returning means the world stopped."""
        ...

    async def attach(self, vehicle: Vehicle) -> None:
        """After the vehicle connected: ask it for what the world needs (its truth)."""
        ...

    def camera_source(self, vehicle: Vehicle, clock: Clock) -> FrameSource: ...

    def truth_view(self) -> CameraView | None:
        """The true state now, to record beside each tick (None when there is none)."""
        ...

    def touchdown(self) -> Touchdown | None:
        """The contact the outcome is judged by, from truth: the one the vehicle stays on, else the
        one it flew off from (None: it never touched)."""
        ...

    def touchdown_clock_s(self) -> float | None:
        """When that contact was, on the flight's clock (None: use the pipeline's touchdown)."""
        ...

    def judged(self, default: str) -> str:
        """The outcome of a run the pipeline calls ``default``, as the truth has it."""
        ...

    def camera_use(self) -> TruthUse | None: ...

    def close(self) -> None: ...


def _judge(mission: MissionConfig, default: str, contacts: Contacts) -> str:
    if default != "landed" or mission.sim is None:
        return default
    return contacts.outcome(mission.sim) or "timeout"


class BuiltInAutopilot:
    """The fake PX4 (a real MAVLink peer) and its world, in this process."""

    def __init__(self, mission: MissionConfig) -> None:
        from lander.sim.mavlink_vehicle import FakeVehicle

        assert mission.sim is not None
        self.mission = mission
        self.port = free_port()
        self.fake = FakeVehicle(mission, ("127.0.0.1", self.port))

    def connection_url(self, mission_url: str) -> str:
        return f"udpin://127.0.0.1:{self.port}"

    async def start(self) -> None:
        await self.fake.start()

    async def run(self) -> None:
        await self.fake.run()

    async def attach(self, vehicle: Vehicle) -> None:
        return None

    def camera_source(self, vehicle: Vehicle, clock: Clock) -> FrameSource:
        from lander.camera.sim_source import SimCameraSource

        m = self.mission
        assert m.sim is not None
        fake = self.fake
        return SimCameraSource(
            m, fake.camera_view, lambda: fake.sim_time_s, clock, m.sim.seed, fake.px4.faults
        )

    def truth_view(self) -> CameraView | None:
        return self.fake.camera_view()

    def touchdown(self) -> Touchdown | None:
        return self.fake.px4.world.contacts.judged

    def touchdown_clock_s(self) -> float | None:
        return None

    def judged(self, default: str) -> str:
        return _judge(self.mission, default, self.fake.px4.world.contacts)

    def camera_use(self) -> TruthUse | None:
        return None

    def close(self) -> None:
        self.fake.close()


class VirtualRobot:
    """lander's robot and camera around an autopilot flying elsewhere (SITL, or a fake process)."""

    def __init__(self, mission: MissionConfig) -> None:
        assert mission.sim is not None
        self.mission = mission
        self.world: ExternalWorld | None = None  # once the camera is built

    def connection_url(self, mission_url: str) -> str:
        return mission_url

    async def start(self) -> None:
        return None

    async def run(self) -> None:
        await asyncio.Event().wait()  # no task of its own: the robot moves on the flight's clock

    async def attach(self, vehicle: Vehicle) -> None:
        await vehicle.request_truth(self.mission.camera.frame_rate_hz * 2)

    def camera_source(self, vehicle: Vehicle, clock: Clock) -> FrameSource:
        from lander.camera.sim_source import SimCameraSource

        m = self.mission
        assert m.sim is not None
        self.world = world = ExternalWorld(m, clock, vehicle.telemetry, vehicle.truth)
        return SimCameraSource(m, world.camera_view, world.time_s, clock, m.sim.seed)

    def truth_view(self) -> CameraView | None:
        return None if self.world is None else self.world.last_view

    def touchdown(self) -> Touchdown | None:
        return None if self.world is None else self.world.contacts.judged

    def touchdown_clock_s(self) -> float | None:
        return None if self.world is None else self.world.touchdown_clock_s

    def judged(self, default: str) -> str:
        if self.world is None or self.world.use.truth_frames == 0:
            if default == "landed":
                log.warning("no simulator truth: the landing is not judged, only reported by the pipeline")
            return default
        return _judge(self.mission, default, self.world.contacts)

    def camera_use(self) -> TruthUse | None:
        return None if self.world is None else self.world.use

    def close(self) -> None:
        if self.world is not None:
            self.world.close()


def harness_for(mission: MissionConfig) -> SimHarness | None:
    """The harness a mission's ``sim:`` section asks for (None: no simulation, a real flight)."""
    if mission.sim is None:
        return None
    if mission.sim.vehicle == "internal":
        return BuiltInAutopilot(mission)
    return VirtualRobot(mission)
