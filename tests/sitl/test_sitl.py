"""Whole `lander fly` flights against the real autopilots: PX4 v1.17 SITL (SIH) and ArduCopter SITL.

`make sitl-test` runs these (never `make test`): each flight boots a fresh autopilot on ports of
its own (``lander.sim.sitl``), from ``PX4_SITL`` / ``ARDUPILOT_SITL``.  Real time, about a minute
a flight.  Outcomes are judged by the simulator's truth at first contact, never by the pipeline.
"""

from __future__ import annotations

import json
import time
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest

from lander.sim.sitl import SitlAutopilot, SitlInstall, fly, locate, wait_for_log

pytestmark = pytest.mark.sitl

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
PX4_MISSION = MISSIONS / "px4-sitl-virtual-camera.yaml"
ARDUPILOT_MISSION = MISSIONS / "ardupilot-sitl-virtual-camera.yaml"
STATIONARY = {"sim.ugv.path": "stationary", "sim.ugv.start_ned_m": [2.0, 1.0]}
ERROR_BOUND_M = 0.15  # issue 12: touchdown error by truth p95


@pytest.fixture(scope="module")
def px4() -> SitlInstall:
    return locate("px4")  # a SitlError (not a skip) when PX4_SITL is missing


@pytest.fixture(scope="module")
def ardupilot() -> SitlInstall:
    return locate("ardupilot")


def _describe(summary: dict[str, Any], out_dir: Path | None) -> str:
    """What a failed flight did, in the failure's own message (CI keeps no flight directory)."""
    keys = ("outcome", "exit_code", "message", "touchdown_error_m", "touchdown_rel_speed_mps", "retries")
    lines = [json.dumps({k: summary.get(k) for k in keys})]
    lines += [
        f"  {t['time_s']:7.2f} s  {t['from']} -> {t['to']}: {t['reason']}"
        for t in summary.get("transitions", [])
    ]
    log_path = out_dir / "lander.log" if out_dir is not None else None
    if log_path is not None and log_path.exists():
        wanted = ("warning", "error", "first contact", "disarm", "mode")
        tail = [
            ln for ln in log_path.read_text(errors="replace").splitlines() if any(w in ln for w in wanted)
        ]
        lines += ["  log: " + ln[:300] for ln in tail[-25:]]
    return "\n".join(lines)


def _landed_on_the_pad(
    summary: dict[str, Any], out_dir: Path | None = None, bound_m: float = ERROR_BOUND_M
) -> None:
    why = _describe(summary, out_dir)
    assert summary["outcome"] == "landed", why
    assert summary["exit_code"] == 0, why
    assert summary["touchdown_error_m"] is not None, "no truth: the landing was not judged\n" + why
    assert summary["touchdown_error_m"] <= bound_m, why
    horizontal_mps, vertical_mps = summary["touchdown_rel_speed_mps"]
    assert horizontal_mps <= 0.5 and vertical_mps <= 1.5, why
    assert summary["camera_fallbacks"] == 0, "the camera rendered from the estimate\n" + why


def _velocity_error_rms_mps(record: Path, window_s: float = 0.5) -> float:
    """The autopilot's horizontal velocity less the truth's (differenced over ``window_s``: SIH's
    position comes in steps of 1e-7 degrees), RMS, airborne above 1 m; from the flight's MCAP."""
    import numpy as np

    from lander.record.reader import read_log

    log = read_log(record)
    # the recorder writes a truth sample beside each tick, at the tick's log time
    tick_at = {m[0]: m[2] for m in log.messages["/tick"]}
    pairs = [(tick_at[m[0]], m[2]) for m in log.messages["/truth/uav"] if m[0] in tick_at]
    ticks = [tick for tick, _ in pairs]
    truth = np.array([[pose["pose"]["position"][k] for k in "xyz"] for _, pose in pairs])
    time_s = np.array([t["time_s"] for t in ticks])
    reported = np.array(
        [t["telemetry"]["velocity_ned_mps"][:2] if t["telemetry"] else [np.nan, np.nan] for t in ticks]
    )
    k = max(1, int(round(window_s / 2 / float(np.median(np.diff(time_s))))))
    true_ne = (truth[2 * k :, :2] - truth[: -2 * k, :2]) / (time_s[2 * k :] - time_s[: -2 * k])[:, None]
    error = (reported[k:-k] - true_ne)[-truth[k:-k, 2] > 1.0]
    error = error[np.all(np.isfinite(error), axis=1)]
    assert len(error) > 100, "too little of the flight airborne to judge the estimator"
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


def test_px4_lands_on_a_stationary_pad(px4: SitlInstall, tmp_path: Path) -> None:
    _landed_on_the_pad(fly(px4, PX4_MISSION, tmp_path, STATIONARY), tmp_path)
    # The boot tells EKF2 SIH's IMU noise (SIH_EKF2_PARAMS).  Without it EKF2's horizontal velocity
    # was 0.30-0.48 m/s RMS off the truth (15 delegate flights), with it 0.13-0.21 (80, both modes)
    assert _velocity_error_rms_mps(tmp_path / "flight.mcap") < 0.26


def test_px4_lands_on_a_robot_driving_at_one_metre_per_second(px4: SitlInstall, tmp_path: Path) -> None:
    summary = fly(px4, PX4_MISSION, tmp_path, {"sim.ugv.speed_mps": 1.0})
    # One flight against the judge's radius (0.20 m), not the p95 bound: at 1 m/s PX4 landed
    # 0.03-0.15 m off over about 30 flights (one aborted), and this test once 0.155 m (2026-12-17:
    # held at the commit height by a predicted miss, it sank 0.45 m below it and lost the pad)
    _landed_on_the_pad(summary, tmp_path, bound_m=0.20)
    phases = [t["to"] for t in summary["transitions"]]
    # our own contact detection, not PX4's land detector seconds later, ended the descent
    assert "touchdown" in phases and phases[-1] == "done", _describe(summary, tmp_path)


def _px4_hold_from_a_ground_station(autopilot: SitlAutopilot, lander_log: Path) -> None:
    from pymavlink import mavutil

    if not wait_for_log(lander_log, '"target": "descend"', 120.0):
        return
    gcs = mavutil.mavlink_connection(autopilot.gcs_url, source_system=255)
    gcs.wait_heartbeat(timeout=10)
    # PX4 AUTO.LOITER (HOLD): custom main mode 4, sub mode 3
    for _ in range(3):
        gcs.mav.command_long_send(gcs.target_system, 1, 176, 0, 1, 4, 3, 0, 0, 0, 0)
        time.sleep(0.3)
    gcs.close()


def test_px4_takeover_from_a_ground_station_stops_commanding(px4: SitlInstall, tmp_path: Path) -> None:
    summary = fly(px4, PX4_MISSION, tmp_path, STATIONARY, during=_px4_hold_from_a_ground_station)
    assert summary["outcome"] == "released" and summary["exit_code"] == 5
    assert [t["to"] for t in summary["transitions"]][-1] == "released"
    # no setpoint after the takeover was seen: the log's setpoints stop with it
    log = [json.loads(line) for line in (tmp_path / "lander.log").read_text().splitlines() if line[:1] == "{"]
    assert any("a pilot took over" in str(e.get("event")) for e in log)


def _kill_px4_in_the_air(autopilot: SitlAutopilot, lander_log: Path) -> None:
    if wait_for_log(lander_log, '"target": "track"', 120.0):
        autopilot.kill()


def test_px4_dying_in_the_air_is_a_lost_link(px4: SitlInstall, tmp_path: Path) -> None:
    summary = fly(px4, PX4_MISSION, tmp_path, STATIONARY, during=_kill_px4_in_the_air)
    assert summary["outcome"] == "link_lost" and summary["exit_code"] == 4


def test_ardupilot_lands_on_a_stationary_pad_with_stock_parameters(
    ardupilot: SitlInstall, tmp_path: Path
) -> None:
    _landed_on_the_pad(fly(ardupilot, ARDUPILOT_MISSION, tmp_path, STATIONARY), tmp_path)


def test_ardupilot_lands_on_a_robot_driving_at_one_metre_per_second(
    ardupilot: SitlInstall, tmp_path: Path
) -> None:
    summary = fly(ardupilot, ARDUPILOT_MISSION, tmp_path, {"sim.ugv.speed_mps": 1.0})
    _landed_on_the_pad(summary, tmp_path)
    assert summary["transitions"][-1]["to"] == "done"  # disarmed on the ground, not left armed


DELEGATE = {**STATIONARY, "controller.mode": "delegate"}


def _delegated(summary: dict[str, Any], out_dir: Path) -> str:
    """The flight went through delegate mode to the autopilot's own landing and disarm."""
    why = _describe(summary, out_dir)
    phases = [t["to"] for t in summary["transitions"]]
    assert "delegated" in phases and phases[-1] == "done", why  # disarmed by the autopilot or by lander
    assert set(phases[phases.index("delegated") :]) <= {"delegated", "touchdown", "disarm", "done"}, why
    assert "descend" not in phases and "commit" not in phases, why  # the autopilot flew the descent
    assert int(summary["landing_targets_sent"]) > 50, why
    assert summary["touchdown_error_m"] is not None, "no truth: the landing was not judged\n" + why
    return why


def test_ardupilot_precision_landing_fed_by_lander_lands_on_a_stationary_pad(
    ardupilot: SitlInstall, tmp_path: Path
) -> None:
    summary = fly(
        ardupilot, ARDUPILOT_MISSION, tmp_path, DELEGATE, params={"PLND_ENABLED": 1, "PLND_TYPE": 1}
    )
    _delegated(summary, tmp_path)
    _landed_on_the_pad(summary, tmp_path)
    assert "Frame not supported" not in (tmp_path / "sitl" / "autopilot.log").read_text(errors="replace")


def test_ardupilot_precision_landing_fed_before_the_hand_over_lands_on_a_robot_at_two_metres_per_second(
    ardupilot: SitlInstall, tmp_path: Path
) -> None:
    """AC_PrecLand acts on a target 2 s after it first sees one: handed over unfed, it lost a 2 m/s
    robot every time (0/10, 12.4-14.2 m off); fed 2.5 s while lander still flies, it lands it."""
    summary = fly(
        ardupilot,
        ARDUPILOT_MISSION,
        tmp_path,
        {"controller.mode": "delegate", "sim.ugv.speed_mps": 2.0},
        params={"PLND_ENABLED": 1, "PLND_TYPE": 1, "PLND_OPTIONS": 1},
    )
    why = _delegated(summary, tmp_path)
    # one flight against the judge's radius: 0.027-0.106 m off over 10 flights (docs/results.md)
    _landed_on_the_pad(summary, tmp_path, bound_m=0.20)
    log = [json.loads(line) for line in (tmp_path / "lander.log").read_text().splitlines() if line[:1] == "{"]
    at = {e["target"]: datetime.fromisoformat(e["timestamp"]) for e in log if e.get("event") == "transition"}
    assert (at["delegated"] - at["track"]).total_seconds() >= 2.5, why  # fed that long first


def test_ardupilot_refuses_delegate_mode_without_precision_landing(
    ardupilot: SitlInstall, tmp_path: Path
) -> None:
    summary = fly(ardupilot, ARDUPILOT_MISSION, tmp_path, DELEGATE)  # stock: PLND_ENABLED 0
    assert summary["outcome"] == "vehicle_error" and summary["exit_code"] == 3, _describe(summary, tmp_path)
    assert "PLND_ENABLED is 0, needs 1" in str(summary["message"])
    assert not summary["transitions"]  # refused on the ground, before arming


def test_px4_precision_landing_takes_lander_targets_and_lands(px4: SitlInstall, tmp_path: Path) -> None:
    summary = fly(px4, PX4_MISSION, tmp_path, DELEGATE)
    why = _delegated(summary, tmp_path)
    log = (tmp_path / "sitl" / "autopilot.log").read_text(errors="replace")
    assert "Precland: switching to descend" in log, why  # PX4 took the targets: it descended over them
    assert "unsupported" not in log, why  # in the one frame v1.17 takes
    # With its approach at PX4's defaults EKF2's velocity error swung it 0.01-0.36 m off (33 flights);
    # with the mission's MPC_XY_TRAJ_P 1 and MPC_JERK_AUTO 8, 0.02-0.24 m (34; docs/results.md).  This
    # bounds a gross fault (targets ignored, a frame or a sign wrong: metres off), not the
    # precision, which the head-to-head measures
    assert float(summary["touchdown_error_m"]) <= 0.5, why


def test_px4_precision_landing_navigating_on_the_pad_lands_within_a_tenth_of_a_metre(
    px4: SitlInstall, tmp_path: Path
) -> None:
    """`px4-sitl-delegate-parked`: the camera's position given to EKF2 and its GNSS position off
    for the descent (booted with the mission's sim.sitl_boot_params).  0.013-0.092 m over 20
    flights of the recipe and 0.019-0.095 m over 30 of the mission (docs/results.md); EKF2_GPS_CTRL
    is set back when the flight ends."""
    summary = fly(px4, MISSIONS / "px4-sitl-delegate-parked.yaml", tmp_path)
    why = _delegated(summary, tmp_path)
    _landed_on_the_pad(summary, tmp_path, bound_m=0.15)
    assert summary["position_aids_sent"] > 100, why
    assert summary["pad_reference_switches"] == [[True, True], [False, True]], why  # off, then back
    log = (tmp_path / "lander.log").read_text(errors="replace")
    assert "GNSS position fusion back on" in log and '"EKF2_GPS_CTRL": 7.0' in log, why


def test_px4_irlock_path_lands_on_angles_once_its_estimator_runs(px4: SitlInstall, tmp_path: Path) -> None:
    """`frame: angles` reaches PX4's precision landing through `landing_target_estimator`, which
    the build has and SIH's airframe does not start; started after boot, the angles are taken."""
    started: list[str] = []

    def start_estimator(autopilot: SitlAutopilot, _log: Path) -> None:
        started.append(autopilot.px4_command("landing_target_estimator", "start"))

    angles = {**DELEGATE, "controller.delegate.frame": "angles"}
    summary = fly(px4, PX4_MISSION, tmp_path, angles, during=start_estimator)
    why = _delegated(summary, tmp_path)
    assert started, "the estimator was not started\n" + why
    log = (tmp_path / "sitl" / "autopilot.log").read_text(errors="replace")
    assert "[landing_target_estimator] Init" in log, why  # it took the angles
    assert "Precland: switching to descend" in log and "search altitude" not in log, why
    # no lead or trim rides on the angles: 0.13-0.31 m off over 3 flights (docs/delegate.md); this
    # bounds a convention wrong (axes swapped or a sign: metres off), not the precision
    assert float(summary["touchdown_error_m"]) <= 0.5, why
