"""The recorder port: what the flight hands to the recorder, without ever waiting on it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from lander.camera.base import Frame
from lander.frames import Attitude
from lander.perception.frame import FrameResult
from lander.pipeline import TickInputs, TickOutput
from lander.sim.camera import CameraView
from lander.telemetry import Setpoint, Telemetry


@dataclass(frozen=True, slots=True)
class TickTimings:
    """Per-stage timestamps of one tick on the app clock (None where the tick had no frame)."""

    capture_s: float | None
    received_s: float | None
    detect_start_s: float | None
    detect_end_s: float | None
    tick_start_s: float
    tick_end_s: float
    sent_s: float | None


class Recorder(Protocol):
    """Every method returns at once; a recorder that cannot keep up drops frames, never ticks."""

    def run_started(self, start_time_s: float, kind: str, seed: int | None = None) -> None: ...
    def telemetry(self, telemetry: Telemetry) -> None: ...
    def frame(self, frame: Frame, result: FrameResult, attitude: Attitude | None = None) -> None:
        """A processed frame, with the attitude perception was given (replay from frames needs it)."""
        ...

    def tick(
        self,
        inputs: TickInputs,
        output: TickOutput,
        sent: Setpoint | None,
        timings: TickTimings,
        frame_sequence: int | None = None,
    ) -> None: ...
    def truth(self, time_s: float, view: CameraView) -> None: ...
    def note(self, time_s: float, level: str, text: str) -> None: ...
    def cpu_time_s(self) -> float:
        """CPU time the recorder's own work has taken so far (what recording costs the flight)."""
        ...


class NullRecorder:
    """Records nothing (``--no-record``)."""

    def run_started(self, start_time_s: float, kind: str, seed: int | None = None) -> None:
        pass

    def telemetry(self, telemetry: Telemetry) -> None:
        pass

    def frame(self, frame: Frame, result: FrameResult, attitude: Attitude | None = None) -> None:
        pass

    def tick(
        self,
        inputs: TickInputs,
        output: TickOutput,
        sent: Setpoint | None,
        timings: TickTimings,
        frame_sequence: int | None = None,
    ) -> None:
        pass

    def truth(self, time_s: float, view: CameraView) -> None:
        pass

    def note(self, time_s: float, level: str, text: str) -> None:
        pass

    def cpu_time_s(self) -> float:
        return 0.0
