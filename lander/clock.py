"""The clock port: the only place the live app reads time.  The pure core takes time as an argument."""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    def now_s(self) -> float: ...


class MonotonicClock:
    """Seconds on the host's monotonic clock: every live timestamp (frames, telemetry) uses it."""

    def now_s(self) -> float:
        return time.monotonic()
