"""Navigating on the pad: the autopilot's GNSS position fusion switched off while its precision
landing comes down on the camera's position aid, and back on after (delegate mode,
``controller.delegate.pad_reference_after_s``, docs/delegate.md).

The pipeline decides each tick whether the pad is the reference; this follows that decision on
the vehicle, one parameter change at a time and off the tick (a PARAM_SET round trip must not
hold a control period), and keeps what the autopilot had so it can always be set back.
"""

from __future__ import annotations

import asyncio
import contextlib

import structlog

from lander.vehicle.base import Vehicle, VehicleError

log = structlog.get_logger(__name__)

_SET_TIMEOUT_S = 15.0


class PadReferenceSwitch:
    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.wanted = False
        self.restore: dict[str, float] = {}  # the autopilot's own values while the pad is the reference
        self.switches: list[tuple[bool, bool]] = []  # (on, whether the autopilot took it), in order
        self._task: asyncio.Task[None] | None = None
        self._refused = False  # an autopilot that does not offer it: said once

    def follow(self, wanted: bool) -> None:
        """The tick's decision; a change starts the switch, after any still under way."""
        if wanted == self.wanted or (wanted and self._refused):
            return
        self.wanted = wanted
        self._task = asyncio.create_task(self._switch(wanted, self._task))

    async def _switch(self, on: bool, before: asyncio.Task[None] | None) -> None:
        if before is not None:
            with contextlib.suppress(Exception):
                await before
        if on and self._refused:  # asked while the refusal was on its way
            return
        try:
            if on:
                was = await asyncio.wait_for(self.vehicle.stop_gnss_position(), _SET_TIMEOUT_S)
                self.restore = {**was, **self.restore}
                log.warning("navigating on the pad: the autopilot's GNSS position fusion is off", were=was)
            elif self.restore:
                restore = self.restore
                await asyncio.wait_for(self.vehicle.set_params(restore), _SET_TIMEOUT_S)
                self.restore = {}
                log.warning("GNSS position fusion back on", restored=restore)
            else:
                return
            self.switches.append((on, True))
        except (VehicleError, TimeoutError) as exc:
            message = exc.message if isinstance(exc, VehicleError) else "no answer"
            self.switches.append((on, False))
            if on:
                self._refused = True
                log.error(
                    "the pad cannot be the autopilot's reference: GNSS keeps its position", error=message
                )
            else:
                log.error(
                    "GNSS POSITION FUSION NOT SET BACK: set it by hand", restore=self.restore, error=message
                )

    async def close(self) -> dict[str, float]:
        """Wait for a switch under way; what must still be set back (the flight's own restore does)."""
        if self._task is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self._task, _SET_TIMEOUT_S + 1.0)
        restore, self.restore = self.restore, {}
        return restore
