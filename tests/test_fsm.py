from __future__ import annotations

from collections import deque

from lander.fsm import AIRBORNE, TERMINAL, TRANSITIONS, Event, Phase


def _reachable(start: Phase) -> set[Phase]:
    seen = {start}
    todo = deque([start])
    while todo:
        p = todo.popleft()
        for (src, _), dst in TRANSITIONS.items():
            if src is p and dst not in seen:
                seen.add(dst)
                todo.append(dst)
    return seen


def test_every_phase_is_reachable_from_takeoff() -> None:
    assert _reachable(Phase.TAKEOFF) == set(Phase)


def test_no_trap_phases_and_terminals_stay_terminal() -> None:
    for phase in Phase:
        if phase in TERMINAL:
            assert not [k for k in TRANSITIONS if k[0] is phase]
        else:
            assert _reachable(phase) & TERMINAL, f"{phase} cannot end"


def test_pilot_takeover_and_failsafes_everywhere_they_matter() -> None:
    for phase in Phase:
        if phase not in TERMINAL:
            assert TRANSITIONS[(phase, Event.PILOT_TAKEOVER)] is Phase.RELEASED
    for phase in AIRBORNE:
        for event in (Event.BATTERY_LOW, Event.GEOFENCE, Event.MISSION_TIMEOUT):
            assert TRANSITIONS[(phase, event)] is Phase.ABORT


def test_descent_only_through_tracking() -> None:
    # COMMIT is entered only from DESCEND, and DESCEND only from TRACK
    assert {src for (src, _), dst in TRANSITIONS.items() if dst is Phase.COMMIT} == {Phase.DESCEND}
    assert {src for (src, _), dst in TRANSITIONS.items() if dst is Phase.DESCEND} == {Phase.TRACK}
