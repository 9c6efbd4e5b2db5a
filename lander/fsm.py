"""The landing state machine: one enum of phases, one enum of events, one transition table.

The guards (which events hold now) live in :func:`events_for`, in priority order; the table says
where each (phase, event) leads, and every transition is recorded with its reason.  Pairs missing
from the table are ignored: an event only matters in the phases that list it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum


class Phase(StrEnum):
    TAKEOFF = "takeoff"
    GOTO_SEARCH = "goto_search"
    SEARCH = "search"
    TRACK = "track"  # following the pad at altitude until aligned enough to descend
    DESCEND = "descend"
    COMMIT = "commit"  # final committed descent below the commit height
    LOST = "lost"  # no fresh fix: follow the prediction, hold altitude
    REACQUIRE = "reacquire"  # prediction expired: climb back to the search altitude
    GO_AROUND = "go_around"  # predicted miss or misaligned low: climb and realign
    TOUCHDOWN = "touchdown"
    DISARM = "disarm"
    DONE = "done"
    ABORT = "abort"  # hand over to the autopilot's land or hold
    RELEASED = "released"  # a pilot took over: lander commands nothing more


TERMINAL: frozenset[Phase] = frozenset({Phase.DONE, Phase.ABORT, Phase.RELEASED})
AIRBORNE: frozenset[Phase] = frozenset(
    {
        Phase.TAKEOFF,
        Phase.GOTO_SEARCH,
        Phase.SEARCH,
        Phase.TRACK,
        Phase.DESCEND,
        Phase.COMMIT,
        Phase.LOST,
        Phase.REACQUIRE,
        Phase.GO_AROUND,
    }
)
# Phases in which the pad counts as being followed (for retries and lost-target handling).
FOLLOWING: frozenset[Phase] = frozenset({Phase.TRACK, Phase.DESCEND, Phase.GO_AROUND})


class Event(StrEnum):
    PILOT_TAKEOVER = "pilot_takeover"
    BATTERY_LOW = "battery_low"
    GEOFENCE = "geofence"
    MISSION_TIMEOUT = "mission_timeout"
    RETRIES_EXHAUSTED = "retries_exhausted"
    SEARCH_TIMEOUT = "search_timeout"
    TOUCHED_DOWN = "touched_down"
    DISARMED = "disarmed"
    DISARM_DELAY_DONE = "disarm_delay_done"
    DISARM_TIMEOUT = "disarm_timeout"
    AT_ALTITUDE = "at_altitude"
    AT_WAYPOINT = "at_waypoint"
    PAD_TRACKED = "pad_tracked"
    ALIGNED = "aligned"
    MISALIGNED = "misaligned"
    COMMIT_OK = "commit_ok"
    MISS_PREDICTED = "miss_predicted"
    FIX_STALE = "fix_stale"
    PREDICTION_EXPIRED = "prediction_expired"
    CLIMB_DONE = "climb_done"


_FAILSAFES = (Event.BATTERY_LOW, Event.GEOFENCE, Event.MISSION_TIMEOUT)

TRANSITIONS: dict[tuple[Phase, Event], Phase] = {
    (Phase.TAKEOFF, Event.AT_ALTITUDE): Phase.GOTO_SEARCH,
    (Phase.GOTO_SEARCH, Event.AT_WAYPOINT): Phase.SEARCH,
    (Phase.GOTO_SEARCH, Event.PAD_TRACKED): Phase.TRACK,
    (Phase.SEARCH, Event.PAD_TRACKED): Phase.TRACK,
    (Phase.SEARCH, Event.SEARCH_TIMEOUT): Phase.ABORT,
    (Phase.TRACK, Event.ALIGNED): Phase.DESCEND,
    (Phase.TRACK, Event.FIX_STALE): Phase.LOST,
    (Phase.DESCEND, Event.MISALIGNED): Phase.TRACK,
    (Phase.DESCEND, Event.COMMIT_OK): Phase.COMMIT,
    (Phase.DESCEND, Event.MISS_PREDICTED): Phase.GO_AROUND,
    (Phase.DESCEND, Event.RETRIES_EXHAUSTED): Phase.ABORT,
    (Phase.DESCEND, Event.FIX_STALE): Phase.LOST,
    (Phase.COMMIT, Event.TOUCHED_DOWN): Phase.TOUCHDOWN,
    (Phase.LOST, Event.PAD_TRACKED): Phase.TRACK,
    (Phase.LOST, Event.PREDICTION_EXPIRED): Phase.REACQUIRE,
    (Phase.LOST, Event.RETRIES_EXHAUSTED): Phase.ABORT,
    (Phase.REACQUIRE, Event.PAD_TRACKED): Phase.TRACK,
    (Phase.REACQUIRE, Event.CLIMB_DONE): Phase.SEARCH,
    (Phase.GO_AROUND, Event.CLIMB_DONE): Phase.TRACK,
    (Phase.GO_AROUND, Event.FIX_STALE): Phase.LOST,
    (Phase.TOUCHDOWN, Event.DISARM_DELAY_DONE): Phase.DISARM,
    (Phase.DISARM, Event.DISARMED): Phase.DONE,
    # the autopilot kept refusing to disarm: its own LAND disarms when its land detector agrees
    (Phase.DISARM, Event.DISARM_TIMEOUT): Phase.ABORT,
}
# Failsafes and a pilot's takeover apply in every phase that still flies.
for _phase in AIRBORNE:
    for _event in _FAILSAFES:
        TRANSITIONS[(_phase, _event)] = Phase.ABORT
for _phase in Phase:
    if _phase not in TERMINAL:
        TRANSITIONS[(_phase, Event.PILOT_TAKEOVER)] = Phase.RELEASED
# Touchdown wins wherever it happens (an abort's landing, a descent that met the roof early).
# (Not in TAKEOFF: a vehicle that starts on the ground reports ON_GROUND until it lifts off.)
for _phase in AIRBORNE - {Phase.TAKEOFF}:
    TRANSITIONS.setdefault((_phase, Event.TOUCHED_DOWN), Phase.TOUCHDOWN)


@dataclass(frozen=True, slots=True)
class Transition:
    time_s: float
    source: Phase
    target: Phase
    event: Event
    reason: str


@dataclass(frozen=True, slots=True)
class Observations:
    """What the guards look at, computed by the pipeline each tick."""

    time_s: float
    offboard_lost: bool
    battery_low: bool
    outside_geofence: bool
    mission_timed_out: bool
    landed: bool  # the autopilot's land detector
    contact: bool  # our own: commanded down near the pad, no longer descending
    armed: bool
    altitude_reached: bool
    at_waypoint: bool
    fix_fresh: bool  # an accepted detection within fresh_fix_max_age_s
    prediction_valid: bool  # the filter still predicts (within lost_timeout_s)
    aligned: bool  # inside the descent cone
    misaligned: bool  # outside the cone with hysteresis
    commit_ok: bool  # below the commit height, inside the commit radius, predicted miss on the pad
    miss_predicted: bool  # below the commit height but not aligned for too long
    climb_done: bool
    retries_exhausted: bool
    search_timed_out: bool
    disarm_delay_done: bool
    disarm_timed_out: bool = False


def events_for(phase: Phase, obs: Observations) -> list[tuple[Event, str]]:
    """Every event that holds now, most urgent first, each with a human reason."""
    out: list[tuple[Event, str]] = []
    if obs.offboard_lost:
        out.append((Event.PILOT_TAKEOVER, "flight mode left offboard: the pilot has control"))
    if obs.landed and phase in AIRBORNE:
        out.append((Event.TOUCHED_DOWN, "vehicle reports it is on the ground"))
    elif obs.contact and phase in AIRBORNE:
        out.append((Event.TOUCHED_DOWN, "ground contact: commanded down, no longer descending"))
    if obs.battery_low:
        out.append((Event.BATTERY_LOW, "battery below the abort threshold"))
    if obs.outside_geofence:
        out.append((Event.GEOFENCE, "outside the geofence"))
    if obs.mission_timed_out:
        out.append((Event.MISSION_TIMEOUT, "mission time limit reached"))
    if not obs.armed and phase is Phase.DISARM:
        out.append((Event.DISARMED, "vehicle disarmed"))
    if obs.disarm_timed_out:
        out.append((Event.DISARM_TIMEOUT, "the autopilot refused to disarm: its own land takes over"))
    if obs.disarm_delay_done:
        out.append((Event.DISARM_DELAY_DONE, "settled on the pad"))
    if obs.retries_exhausted:
        out.append((Event.RETRIES_EXHAUSTED, "no retries left"))
    if obs.commit_ok:
        out.append((Event.COMMIT_OK, "aligned below the commit height, predicted touchdown on the pad"))
    if obs.miss_predicted:
        out.append((Event.MISS_PREDICTED, "below the commit height but would miss the pad"))
    if obs.fix_fresh:
        out.append((Event.PAD_TRACKED, "pad detected"))
        if obs.aligned:
            out.append((Event.ALIGNED, "inside the descent cone"))
        if obs.misaligned:
            out.append((Event.MISALIGNED, "outside the descent cone"))
    else:
        out.append((Event.FIX_STALE, "no fresh detection"))
        if not obs.prediction_valid:
            out.append((Event.PREDICTION_EXPIRED, "target prediction expired"))
    if obs.altitude_reached:
        out.append((Event.AT_ALTITUDE, "search altitude reached"))
    if obs.at_waypoint:
        out.append((Event.AT_WAYPOINT, "at the search waypoint"))
    if obs.climb_done:
        out.append((Event.CLIMB_DONE, "climb finished"))
    if obs.search_timed_out:
        out.append((Event.SEARCH_TIMEOUT, "no pad found within the search time"))
    return out


@dataclass
class StateMachine:
    """Current phase, when it began, and the retry count; :meth:`step` applies one transition."""

    phase: Phase = Phase.TAKEOFF
    entered_s: float = 0.0
    retries: int = 0
    history: list[Transition] = field(default_factory=list)

    def step(self, obs: Observations) -> Transition | None:
        for event, reason in events_for(self.phase, obs):
            target = TRANSITIONS.get((self.phase, event))
            if target is None:
                continue
            tr = Transition(obs.time_s, self.phase, target, event, reason)
            if target in (Phase.REACQUIRE, Phase.GO_AROUND):
                self.retries += 1
            self.phase = target
            self.entered_s = obs.time_s
            self.history.append(tr)
            return tr
        return None

    def apply(self, event: Event, reason: str, time_s: float) -> Transition | None:
        """Take one event straight through the table (for events found outside the guards)."""
        target = TRANSITIONS.get((self.phase, event))
        if target is None:
            return None
        tr = Transition(time_s, self.phase, target, event, reason)
        self.phase = target
        self.entered_s = time_s
        self.history.append(tr)
        return tr

    def time_in_phase_s(self, now_s: float) -> float:
        return now_s - self.entered_s
