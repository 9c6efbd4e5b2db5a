"""The landing state machine: one enum of phases, one enum of events, one transition table.

The guards (which events hold now, with every threshold, hysteresis band and dwell) live in
:class:`Guards`, in priority order; the table says where each (phase, event) leads, and every
transition is recorded with its reason.  Pairs missing from the table are ignored: an event only
matters in the phases that list it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from lander.config import ControllerConfig, FsmConfig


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
    # delegate mode: the autopilot's precision landing has the vehicle, lander sends it the target
    DELEGATED = "delegated"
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
    HAND_OVER = "hand_over"  # delegate mode: centred over the pad on a fresh fix
    # on the roof, yet climbing away from where it touched down: it is flying, not landed
    LIFTED_OFF = "lifted_off"
    # delegate mode, on the roof: the autopilot's landing lifted it again (its search, a retry)
    AUTOPILOT_RESUMED = "autopilot_resumed"


_FAILSAFES = (Event.BATTERY_LOW, Event.GEOFENCE, Event.MISSION_TIMEOUT)

TRANSITIONS: dict[tuple[Phase, Event], Phase] = {
    (Phase.TAKEOFF, Event.AT_ALTITUDE): Phase.GOTO_SEARCH,
    (Phase.GOTO_SEARCH, Event.AT_WAYPOINT): Phase.SEARCH,
    (Phase.GOTO_SEARCH, Event.PAD_TRACKED): Phase.TRACK,
    (Phase.SEARCH, Event.PAD_TRACKED): Phase.TRACK,
    (Phase.SEARCH, Event.SEARCH_TIMEOUT): Phase.ABORT,
    (Phase.TRACK, Event.ALIGNED): Phase.DESCEND,
    (Phase.TRACK, Event.HAND_OVER): Phase.DELEGATED,
    (Phase.DESCEND, Event.HAND_OVER): Phase.DELEGATED,  # with delegate.hand_over_height_m
    # the autopilot lands and disarms by itself (PX4 COM_DISARM_LAND, ArduPilot's LAND)
    (Phase.DELEGATED, Event.DISARMED): Phase.DONE,
    # on the roof and the autopilot has not disarmed (ArduPilot's LAND following a moving target
    # never did): lander disarms, as after its own landing
    (Phase.DELEGATED, Event.TOUCHED_DOWN): Phase.TOUCHDOWN,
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
    # a touchdown that was not one (a hover just above the roof): never disarm a flying vehicle
    (Phase.TOUCHDOWN, Event.LIFTED_OFF): Phase.GO_AROUND,
    (Phase.DISARM, Event.LIFTED_OFF): Phase.GO_AROUND,
    (Phase.TOUCHDOWN, Event.AUTOPILOT_RESUMED): Phase.DELEGATED,
    (Phase.DISARM, Event.AUTOPILOT_RESUMED): Phase.DELEGATED,
    (Phase.DISARM, Event.DISARMED): Phase.DONE,
    # the autopilot kept refusing to disarm: its own LAND disarms when its land detector agrees
    (Phase.DISARM, Event.DISARM_TIMEOUT): Phase.ABORT,
}
# Failsafes and a pilot's takeover apply in every phase that still flies.
for _phase in AIRBORNE | {Phase.DELEGATED}:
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
    """What the guards look at, measured by the pipeline each tick: quantities, not verdicts.

    Every threshold, hysteresis band and dwell is applied in :class:`Guards`, nowhere else.
    A quantity is ``None`` when it cannot be known (no pad estimate yet, not climbing).
    """

    time_s: float
    offboard_lost: bool  # the flight mode left offboard after lander had it
    landed: bool  # the autopilot's land detector
    contact: bool  # our own: commanded down near the pad, no longer descending
    armed: bool
    battery_fraction: float
    distance_from_home_m: float  # horizontal
    altitude_m: float  # above home
    mission_elapsed_s: float
    search_altitude_error_m: float  # |altitude - search altitude|
    waypoint_distance_m: float  # horizontal, to the search waypoint
    fix_age_s: float | None  # since the capture of the last accepted detection
    prediction_age_s: float | None  # age of the filter's prediction (None: no estimate)
    height_m: float | None = None  # over the pad
    lead_error_m: float | None = None  # horizontal pad - vehicle, both one lead time ahead
    error_now_m: float | None = None  # horizontal pad - vehicle, now
    predicted_miss_m: float | None = None  # at touchdown, on the final-descent profile
    touchdown_speed_mps: float | None = None  # horizontal, relative to the pad, at touchdown
    sink_speed_mps: float | None = None  # the vehicle's vertical speed, down positive (its estimate)
    climb_remaining_m: float | None = None  # to the climb's target (reacquire, go-around)
    risen_m: float | None = None  # on the roof: climbed since touching down (None: not there)
    fed_s: float | None = None  # delegate mode: targets sent without a break, before the hand-over


class Guards:
    """The one guard function: which events hold now, with hysteresis and dwell.

    It keeps, per condition, when the condition began to hold (reset at every phase change, since
    a condition means something only in the phase that tests it).  ``time_s`` comes in with the
    observations; nothing here reads a clock.
    """

    def __init__(self, fsm: FsmConfig, controller: ControllerConfig) -> None:
        self.fsm = fsm
        self.controller = controller
        self._since: dict[str, float] = {}
        self._pad_standing = False  # the pad's, not a phase's: kept across phase changes

    def reset(self) -> None:
        self._since.clear()

    def pad_standing(self, stationary_probability: float | None) -> bool:
        """The estimator's stationary model says the pad stands: from ``standing_probability``
        up, until it falls below ``standing_release_probability``; no such model, never."""
        c = self.controller
        if stationary_probability is None:
            self._pad_standing = False
        else:
            band = c.standing_release_probability if self._pad_standing else c.standing_probability
            self._pad_standing = stationary_probability >= band
        return self._pad_standing

    def _held(self, name: str, condition: bool, now_s: float, dwell_s: float) -> bool:
        """``condition`` has held continuously for ``dwell_s``."""
        if not condition:
            self._since.pop(name, None)
            return False
        began = self._since.setdefault(name, now_s)
        return now_s - began >= dwell_s - 1e-9

    def cone_m(self, height_m: float) -> float:
        """Horizontal error allowed for descending: the commit radius at the commit height,
        widening above."""
        c = self.controller
        above = max(height_m - c.commit_height_m, 0.0)
        return max(c.descent_cone_min_m, c.commit_radius_m + c.descent_cone_ratio * above)

    def roof_unavoidable(self, obs: Observations) -> bool:
        """Sinking too fast to stop before the feet meet the roof, braking at the final descent's
        deceleration: climbing now would only turn the contact into a touch-and-go."""
        c = self.controller
        if obs.height_m is None or obs.sink_speed_mps is None or obs.sink_speed_mps <= 0.0:
            return False
        stopping_m = obs.sink_speed_mps**2 / (2.0 * c.final_deceleration_mps2)
        return stopping_m >= obs.height_m - c.landing_gear_height_m

    def fix_fresh(self, fix_age_s: float | None) -> bool:
        """Descend only on a detection this recent."""
        return fix_age_s is not None and fix_age_s <= self.fsm.fresh_fix_max_age_s

    def events(
        self, phase: Phase, obs: Observations, time_in_phase_s: float, retries: int
    ) -> list[tuple[Event, str]]:
        """Every event that holds now, most urgent first, each with a human reason."""
        f, c, g = self.fsm, self.controller, self.fsm.guards
        now = obs.time_s
        out: list[tuple[Event, str]] = []
        if obs.offboard_lost:
            out.append((Event.PILOT_TAKEOVER, "flight mode left offboard: the pilot has control"))
        flying = phase in AIRBORNE or phase is Phase.DELEGATED
        if obs.landed and flying:
            out.append((Event.TOUCHED_DOWN, "vehicle reports it is on the ground"))
        elif obs.contact and flying:
            out.append((Event.TOUCHED_DOWN, "ground contact: commanded down, no longer descending"))
        if obs.battery_fraction < f.battery_abort_fraction:
            out.append((Event.BATTERY_LOW, "battery below the abort threshold"))
        if obs.distance_from_home_m > f.geofence_radius_m or obs.altitude_m > f.geofence_max_altitude_m:
            out.append((Event.GEOFENCE, "outside the geofence"))
        if obs.mission_elapsed_s > f.mission_timeout_s:
            out.append((Event.MISSION_TIMEOUT, "mission time limit reached"))
        on_roof = phase in (Phase.TOUCHDOWN, Phase.DISARM)
        if on_roof and obs.armed and obs.risen_m is not None and obs.risen_m > g.lift_off_m:
            # delegated, it is the autopilot's landing (a retry, its search) that lifted it
            lifted = f"climbed {obs.risen_m:.2f} m since touching down: flying, not on the roof"
            out.append((Event.AUTOPILOT_RESUMED if c.mode == "delegate" else Event.LIFTED_OFF, lifted))
        if not obs.armed and phase is Phase.DISARM:
            out.append((Event.DISARMED, "vehicle disarmed"))
        if not obs.armed and phase is Phase.DELEGATED:
            out.append((Event.DISARMED, "the autopilot landed and disarmed"))
        if phase is Phase.DISARM and time_in_phase_s >= f.disarm_timeout_s:
            out.append((Event.DISARM_TIMEOUT, "the autopilot refused to disarm: its own land takes over"))
        if phase is Phase.TOUCHDOWN and time_in_phase_s >= f.disarm_delay_s:
            out.append((Event.DISARM_DELAY_DONE, "settled on the pad"))

        fresh = self.fix_fresh(obs.fix_age_s)
        lost = obs.fix_age_s is None or obs.fix_age_s > g.lost_after_s
        prediction_valid = obs.prediction_age_s is not None and obs.prediction_age_s <= f.lost_timeout_s
        commit_ok = miss_predicted = aligned = misaligned = forced = False
        if obs.height_m is not None and obs.lead_error_m is not None:
            cone = self.cone_m(obs.height_m)
            aligned = self._held("aligned", fresh and obs.lead_error_m <= cone, now, g.aligned_dwell_s)
            misaligned = self._held(
                "misaligned", obs.lead_error_m > g.misaligned_cone_ratio * cone, now, g.misaligned_dwell_s
            )
            low = phase is Phase.DESCEND and obs.height_m <= c.commit_height_m
            on_the_pad = (
                obs.predicted_miss_m is not None
                and obs.predicted_miss_m <= c.pad_radius_m
                and obs.touchdown_speed_mps is not None
                and obs.touchdown_speed_mps <= c.max_touchdown_speed_mps
            )
            centred = obs.error_now_m is not None and obs.error_now_m <= c.commit_radius_m
            # the thesis's gate asks to be centred now; when the roof cannot be avoided any more
            # (a standing pad's quick descent, arriving faster than it can stop), the predicted
            # touchdown on the pad is enough: a climb would touch it anyway, and then lift off
            gate = low and fresh and on_the_pad
            forced = gate and not centred and self.roof_unavoidable(obs)
            can_commit = gate and (centred or forced)
            commit_ok = self._held("commit", can_commit, now, g.commit_dwell_s)
            miss_predicted = self._held("miss", low and not can_commit, now, g.go_around_after_s)
        out_of_retries = retries >= f.max_retries
        if out_of_retries and (
            (phase is Phase.LOST and not prediction_valid) or (phase is Phase.DESCEND and miss_predicted)
        ):
            out.append((Event.RETRIES_EXHAUSTED, "no retries left"))
        if commit_ok and forced:
            out.append((Event.COMMIT_OK, "too fast to stop above the roof: predicted touchdown on the pad"))
        elif commit_ok:
            out.append((Event.COMMIT_OK, "aligned below the commit height, predicted touchdown on the pad"))
        if miss_predicted:
            out.append((Event.MISS_PREDICTED, "below the commit height but would miss the pad"))
        if fresh:
            out.append((Event.PAD_TRACKED, "pad detected"))
            if c.mode == "delegate":
                d = c.delegate
                low_enough = d.hand_over_height_m is None or (
                    obs.height_m is not None and obs.height_m <= d.hand_over_height_m
                )
                centred = obs.error_now_m is not None and obs.error_now_m <= d.hand_over_radius_m
                fed = d.feed_before_hand_over_s <= 0.0 or (
                    obs.fed_s is not None and obs.fed_s >= d.feed_before_hand_over_s
                )
                if centred and low_enough and fed:
                    out.append((Event.HAND_OVER, "over the pad: the autopilot's precision landing takes it"))
                elif aligned and not low_enough:
                    out.append((Event.ALIGNED, "inside the descent cone"))  # down to the hand-over height
            elif aligned:
                out.append((Event.ALIGNED, "inside the descent cone"))
            if misaligned:
                out.append((Event.MISALIGNED, "outside the descent cone"))
        elif lost:
            out.append((Event.FIX_STALE, "no fresh detection"))
            if not prediction_valid:
                out.append((Event.PREDICTION_EXPIRED, "target prediction expired"))
        if obs.search_altitude_error_m <= f.takeoff_tolerance_m:
            out.append((Event.AT_ALTITUDE, "search altitude reached"))
        if obs.waypoint_distance_m <= f.waypoint_radius_m:
            out.append((Event.AT_WAYPOINT, "at the search waypoint"))
        if obs.climb_remaining_m is not None and obs.climb_remaining_m <= f.takeoff_tolerance_m:
            out.append((Event.CLIMB_DONE, "climb finished"))
        if phase is Phase.SEARCH and time_in_phase_s > f.search_timeout_s:
            out.append((Event.SEARCH_TIMEOUT, "no pad found within the search time"))
        return out


@dataclass
class StateMachine:
    """Current phase, when it began, and the retry count; :meth:`step` applies one transition."""

    guards: Guards
    phase: Phase = Phase.TAKEOFF
    entered_s: float = 0.0
    retries: int = 0
    history: list[Transition] = field(default_factory=list)

    def step(self, obs: Observations) -> Transition | None:
        events = self.guards.events(self.phase, obs, self.time_in_phase_s(obs.time_s), self.retries)
        for event, reason in events:
            target = TRANSITIONS.get((self.phase, event))
            if target is None:
                continue
            tr = Transition(obs.time_s, self.phase, target, event, reason)
            if target in (Phase.REACQUIRE, Phase.GO_AROUND):
                self.retries += 1
            self._enter(tr)
            return tr
        return None

    def _enter(self, tr: Transition) -> None:
        self.phase = tr.target
        self.entered_s = tr.time_s
        self.history.append(tr)
        self.guards.reset()

    def apply(self, event: Event, reason: str, time_s: float) -> Transition | None:
        """Take one event straight through the table (for events found outside the guards)."""
        target = TRANSITIONS.get((self.phase, event))
        if target is None:
            return None
        tr = Transition(time_s, self.phase, target, event, reason)
        self._enter(tr)
        return tr

    def time_in_phase_s(self, now_s: float) -> float:
        return now_s - self.entered_s
