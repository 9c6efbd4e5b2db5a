"""What `lander fly` and `lander sim` say to the person who flew: how it ended and why, and nothing
printed as "n/a"."""

from __future__ import annotations

from pathlib import Path

import pytest

from lander.campaign.command import run_line
from lander.cli import main
from lander.summary import FlightSummary


def _aborted() -> FlightSummary:
    return FlightSummary(
        mission="m",
        outcome="aborted",
        exit_code=1,
        message="no pad found within the search time",
        ticks=120,
        frames=130,
        detections=0,
        setpoints_sent=120,
        setpoint_rate_hz=30.0,
        transitions=[
            {
                "time_s": 1.0,
                "from": "goto_search",
                "to": "search",
                "event": "at",
                "reason": "at the waypoint",
            },
            {
                "time_s": 64.0,
                "from": "search",
                "to": "abort",
                "event": "search_timeout",
                "reason": "no pad found within the search time",
            },
        ],
        handed_over_to="land",
        final_position_ned_m=(-0.04, 2.0, -0.01),
        final_armed=False,
        touchdown_rel_speed_mps=(0.1, 0.7),  # the autopilot's own landing, not on the pad
    )


def test_an_aborted_flight_says_why_where_it_was_and_what_the_autopilot_has() -> None:
    lines = _aborted().lines()
    assert lines[0] == "m: NOT LANDED: aborted — no pad found within the search time"
    text = "\n".join(lines)
    assert "it was in search when it ended, 64.0 s after lander took control" in text
    assert "the autopilot's LAND (it lands where it is)" in text
    assert "last reported: 0.0 m north, 2.0 m east of home, 0.0 m up, disarmed" in text
    assert "the pad was never seen" in text
    assert "contact at" not in text  # the autopilot's touchdown, not lander's on the pad
    assert "n/a" not in text and "-0.0" not in text
    assert lines[-1] == "  exit code 1"


def test_a_landed_flight_says_where_and_how_fast_it_touched_down() -> None:
    s = FlightSummary(
        mission="m",
        outcome="landed",
        exit_code=0,
        time_to_land_s=7.46,
        touchdown_error_m=0.0134,
        touchdown_rel_speed_mps=(0.08, 0.52),
        retries=1,
        ticks=500,
        detections=200,
        frame_to_setpoint_p95_s=0.0112,
        processing_p95_s=0.0084,
        record_path="runs/x.mcap",
    )
    lines = s.lines()
    assert lines[0] == "m: LANDED on the pad, 0.01 m from its centre"
    assert lines[1] == (
        "  7.5 s from first seeing the pad to touchdown; contact at 0.52 m/s down and 0.08 m/s across the "
        "pad; 1 retry"
    )
    text = "\n".join(lines)
    assert "in 11.2 ms (p95; 8.4 ms of it lander's processing)" in text
    assert "lander plot runs/x.mcap" in text
    assert "ratio" not in text and "n/a" not in text


def test_a_flight_that_never_started_prints_no_empty_figures() -> None:
    s = FlightSummary(mission="m", outcome="vehicle_error", exit_code=3, message="no autopilot at udpin://x")
    assert s.lines() == [
        "m: NOT LANDED: the autopilot refused or failed — no autopilot at udpin://x",
        "  exit code 3",
    ]


def test_a_campaign_run_line_says_why_it_did_not_land() -> None:
    aborted = {
        "outcome": "aborted",
        "retries": 3,
        "last_transition": {"from": "lost", "to": "abort", "reason": "no retries left"},
    }
    assert run_line(aborted) == "aborted — no retries left (in lost), 3 retries"
    missed = {
        "outcome": "missed",
        "retries": 0,
        "touchdown_error_m": 0.612,
        "touchdown_rel_speed_mps": [2.13, 0.5],
        "time_to_land_s": 11.3,
        "last_transition": {"from": "disarm", "to": "done", "reason": "vehicle disarmed"},
    }
    assert run_line(missed) == (
        "missed — touched down off the pad, 0.612 m from the centre, contact 0.50 m/s down, 2.13 m/s across, "
        "11.3 s from first detection, no retries"
    )


def test_a_touch_and_go_reads_as_not_landed_wherever_it_is_printed() -> None:
    """The judge's touch_and_go (a contact the vehicle then flew off from) is no landing."""
    s = FlightSummary(
        mission="m", outcome="touch_and_go", exit_code=1, touchdown_error_m=0.04,
        touchdown_rel_speed_mps=(0.2, 1.1),
    )  # fmt: skip
    assert s.lines()[0].startswith("m: NOT LANDED: touched down, then flew off again")
    record = {"outcome": "touch_and_go", "retries": 1, "touchdown_error_m": 0.04}
    assert run_line(record).startswith("touch_and_go — touched down, then flew off again")


def test_lander_sim_says_why_each_run_that_did_not_land_ended(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(
        "name: far\nsim:\n  ugv: {start_ned_m: [20, 0]}\n"
        "fsm:\n  search_timeout_s: 3\n  search: {pattern: none}\n"
    )
    assert main(["sim", "--config", str(mission)]) == 0
    out = capsys.readouterr().out
    assert "seed 0: aborted — no pad found within the search time (in search)" in out
    assert "not landed, 1 of 1: aborted: no pad found within the search time (in search)" in out


def test_every_command_line_option_has_help_and_shows_its_default() -> None:
    import argparse

    from lander.cli import build_parser

    missing: list[str] = []

    def walk(parser: argparse.ArgumentParser, name: str) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub_name, sub in action.choices.items():
                    walk(sub, f"{name} {sub_name}")
                continue
            if isinstance(action, argparse._HelpAction | argparse._VersionAction):
                continue
            label = f"{name} {'/'.join(action.option_strings) or action.dest}"
            if not action.help:
                missing.append(f"{label}: no help")
                continue
            shown = action.default not in (None, False, argparse.SUPPRESS) and not action.required
            if shown and "%(default)" not in action.help and "default" not in action.help:
                missing.append(f"{label}: default {action.default!r} not shown")

    walk(build_parser(), "lander")
    assert not missing, "\n".join(missing)


def test_the_troubleshooting_table_quotes_messages_lander_really_prints() -> None:
    """docs/field.md tells a user what each message means: each one it quotes must exist."""
    import re

    root = Path(__file__).resolve().parents[1]
    doc = (root / "docs/field.md").read_text()
    table = doc.split("## Troubleshooting", 1)[1].split("\n## ", 1)[0]
    source = "\n".join(p.read_text() for p in (root / "lander").rglob("*.py"))
    quoted = [
        re.findall(r"`([^`]+)`", row.split("|")[1]) for row in table.splitlines() if row.startswith("| `")
    ]
    checked = 0
    for messages in quoted:
        for message in messages:
            # the fixed words: up to an ellipsis, a figure or a url the message fills in
            words = re.split(r"…|\d|udpin://|/dev/", message)[0].strip(" (:")
            if len(words) < 6:
                continue
            assert words in source, f"docs/field.md quotes {message!r}; lander prints no {words!r}"
            checked += 1
    assert checked >= 12


def test_output_cut_short_by_a_pipe_is_no_traceback() -> None:
    import subprocess
    import sys

    # the schema (70 kB) is more than a pipe holds, and `true` reads none of it: the write fails
    proc = subprocess.run(
        f"{sys.executable} -m lander config schema | true",
        shell=True,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr
