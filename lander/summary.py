"""What a flight's summary holds, and how it reads to the pilot who flew it.

`lander fly` prints :meth:`FlightSummary.lines` (or :meth:`FlightSummary.as_json` with ``--json``):
first whether it landed and, if not, why and what the autopilot was left doing; then where and how
it touched down; then the figures a developer sizes a computer by.  Values that a flight did not
produce are left out, never printed as "n/a".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

# what each outcome means, for the first line
_OUTCOME_WORDS = {
    "landed": "LANDED",
    "missed": "NOT LANDED: touched down off the pad",
    "crashed": "NOT LANDED: touched down too fast",
    "touch_and_go": "NOT LANDED: touched down, then flew off again",
    "aborted": "NOT LANDED: aborted",
    "left_armed": "NOT LANDED: aborted, and the vehicle is still armed",
    "released": "NOT LANDED: a pilot took over",
    "link_lost": "NOT LANDED: the MAVLink link was lost",
    "vehicle_error": "NOT LANDED: the autopilot refused or failed",
    "camera_error": "NOT LANDED: the camera failed",
    "task_died": "NOT LANDED: lander failed (a bug: please report it with the log)",
    "interrupted": "NOT LANDED: stopped by a signal",
}

# outcomes whose touchdown was lander's own, on the pad or near it (else the autopilot's, anywhere)
ON_THE_PAD = ("landed", "missed", "crashed", "touch_and_go")

# what lander handed the vehicle to, by outcome, when it was not landed by lander
_AFTERWARDS = {
    "released": "lander stopped commanding at once; the pilot has the vehicle",
    "link_lost": "the autopilot's own failsafe has the vehicle",
}


def retries_words(retries: int) -> str:
    return {0: "no retries", 1: "1 retry"}.get(retries, f"{retries} retries")


@dataclass
class FlightSummary:
    mission: str
    outcome: str  # landed | missed | crashed | touch_and_go | aborted | released | link_lost | ...
    exit_code: int
    message: str = ""
    time_to_land_s: float | None = None  # first accepted detection to first contact (truth when known)
    touchdown_error_m: float | None = None  # by the simulator's truth, when there is one
    touchdown_rel_speed_mps: tuple[float, float] | None = None  # horizontal, vertical
    retries: int = 0
    ticks: int = 0
    frames: int = 0
    detections: int = 0
    setpoints_sent: int = 0
    setpoint_rate_hz: float | None = None
    max_setpoint_gap_s: float | None = None
    loop_lag_max_s: float = 0.0
    loop_lag_p99_s: float = 0.0
    # this process's CPU (every thread: MAVSDK, camera, perception, recorder) from the first tick to
    # the last, per tick: set-up and connecting are left out, so it sizes a companion computer
    cpu_per_tick_s: float | None = None
    recorder_cpu_per_tick_s: float | None = None  # the recorder's part of it, same ticks
    frame_to_setpoint_p95_s: float | None = None
    processing_p95_s: float | None = None
    latency_ratio_p95: float | None = None
    record_path: str | None = None
    # a virtual camera around an external autopilot: frames rendered from its estimate, not truth
    camera_estimate_frames: int | None = None
    camera_fallbacks: int | None = None
    camera_fallback_s: float | None = None
    transitions: list[dict[str, Any]] = field(default_factory=list)
    # how it ended (the last phase is the last transition's): the autopilot mode lander handed over
    # to (land | hold), and the vehicle's last reported state
    handed_over_to: str | None = None
    final_position_ned_m: tuple[float, float, float] | None = None
    final_armed: bool | None = None
    judged_by_truth: bool = False  # a simulator's truth judged the touchdown
    landing_targets_sent: int = 0  # delegate mode: LANDING_TARGET messages to the autopilot
    velocity_aids_sent: int = 0  # delegate mode: ODOMETRY beside them (controller.delegate.velocity_aid)
    velocity_aid_age_s: float | None = None  # their median age when sent: PX4's EKF2_EV_DELAY
    position_aids_sent: int = 0  # delegate mode: ODOMETRY positions (controller.delegate.position_aid)
    position_aid_age_s: float | None = None  # their median age when sent: PX4's EKF2_EV_DELAY
    # delegate mode: the autopilot's GNSS position fusion switched off (the pad its reference) and
    # back on, each (on, taken) (controller.delegate.pad_reference_after_s)
    pad_reference_switches: list[tuple[bool, bool]] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items()}

    def headline(self) -> str:
        words = _OUTCOME_WORDS.get(self.outcome, f"NOT LANDED: {self.outcome}")
        if self.outcome == "landed":
            if self.touchdown_error_m is not None:
                words += f" on the pad, {self.touchdown_error_m:.2f} m from its centre"
            else:
                words += " (lander felt the contact; nothing here can see where on the pad)"
        elif self.message and self.message not in words:
            words += f" — {self.message}"
        return f"{self.mission}: {words}"

    def lines(self) -> list[str]:
        out = [self.headline()]
        out += self._landing_lines()
        out += self._ending_lines()
        out += self._system_lines()
        if self.record_path:
            out.append(f"  recorded to {self.record_path}")
            out.append(f"    see it: lander plot {self.record_path} --out plots/ (or open it in Foxglove)")
        out.append(f"  exit code {self.exit_code}")
        return out

    def _landing_lines(self) -> list[str]:
        parts = []
        if self.time_to_land_s is not None:
            parts.append(f"{self.time_to_land_s:.1f} s from first seeing the pad to touchdown")
        if self.touchdown_rel_speed_mps is not None and self.outcome in ON_THE_PAD:
            across, down = self.touchdown_rel_speed_mps
            parts.append(f"contact at {down:.2f} m/s down and {across:.2f} m/s across the pad")
        if self.detections == 0 and self.ticks:
            parts.append("the pad was never seen")
        if self.ticks:
            parts.append(retries_words(self.retries))
        return [f"  {'; '.join(parts)}"] if parts else []

    def _ending_lines(self) -> list[str]:
        if self.outcome == "landed":
            return []
        out = []
        last = self.transitions[-1] if self.transitions else None
        if last is not None:
            why = "" if last["reason"] == self.message else f" ({last['reason']})"
            when = f"{last['time_s']:.1f} s after lander took control"
            out.append(f"  it was in {last['from']} when it ended{why}, {when}")
        after = _AFTERWARDS.get(self.outcome)
        if after is None and self.handed_over_to is not None:
            modes = {"land": "LAND (it lands where it is)", "hold": "HOLD (it hovers)"}
            mode = modes.get(self.handed_over_to, self.handed_over_to)
            after = f"lander handed the vehicle to the autopilot's {mode}"
        if after:
            out.append(f"  {after}")
        if self.final_position_ned_m is not None:
            north, east, down = self.final_position_ned_m
            n, e, up = (round(v, 1) + 0.0 for v in (north, east, -down))  # + 0.0: no "-0.0"
            armed = {True: "armed", False: "disarmed", None: "armed state unknown"}[self.final_armed]
            out.append(f"  last reported: {n:.1f} m north, {e:.1f} m east of home, {up:.1f} m up, {armed}")
        return out

    def _system_lines(self) -> list[str]:
        out = []
        if self.ticks:
            link = f"  {self.setpoints_sent} setpoints at {self.setpoint_rate_hz or 0.0:.1f} Hz"
            if self.max_setpoint_gap_s is not None:
                link += f" (longest gap {self.max_setpoint_gap_s:.3f} s)"
            link += f"; {self.frames} frames, the pad seen in {self.detections}"
            if self.landing_targets_sent:
                link += f"; {self.landing_targets_sent} landing targets to the autopilot's precision landing"
            if self.velocity_aids_sent and self.velocity_aid_age_s is not None:
                age_s = self.velocity_aid_age_s
                link += (
                    f", {self.velocity_aids_sent} velocity aids {age_s:.3f} s old when sent "
                    f"(PX4 stamps them on arrival: EKF2_EV_DELAY {age_s * 1e3:.0f})"
                )
            if self.position_aids_sent and self.position_aid_age_s is not None:
                age_s = self.position_aid_age_s
                link += (
                    f", {self.position_aids_sent} position aids {age_s:.3f} s old when sent "
                    f"(EKF2_EV_DELAY {age_s * 1e3:.0f})"
                )
            out.append(link)
        for on, taken in self.pad_reference_switches:
            what = "off: navigating on the pad" if on else "back on"
            out.append(f"  the autopilot's GNSS position {what}" + ("" if taken else " REFUSED"))
        if self.frame_to_setpoint_p95_s is not None:
            latency_ms = self.frame_to_setpoint_p95_s * 1e3
            line = f"  a frame reached the autopilot as a setpoint in {latency_ms:.1f} ms (p95"
            if self.processing_p95_s is not None:
                line += f"; {self.processing_p95_s * 1e3:.1f} ms of it lander's processing"
            out.append(line + ")")
        if self.camera_fallbacks:
            out.append(
                f"  camera fell back to the autopilot's estimate {self.camera_fallbacks} times, "
                f"{self.camera_fallback_s or 0.0:.1f} s in all ({self.camera_estimate_frames} frames)"
            )
        if self.cpu_per_tick_s is not None:
            line = f"  CPU {self.cpu_per_tick_s * 1e3:.2f} ms per control tick"
            if self.recorder_cpu_per_tick_s:
                line += f" (recording {self.recorder_cpu_per_tick_s * 1e3:.2f} ms of it)"
            line += f"; event loop late by {self.loop_lag_max_s * 1e3:.1f} ms at most"
            out.append(line)
        return out
