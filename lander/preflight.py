"""What `lander fly` would refuse once connected, found before it connects: `lander config check`
and `lander fly` both run these checks, so "ok" means the mission can fly.

Checks the file (not empty), the camera (a simulated camera has a `sim:` section; a video file
exists and its frames are the calibration's size; a V4L2 device exists), beyond what the config
tree's validation already holds (types, ranges, the calibration and pad files loading).
"""

from __future__ import annotations

import math
from pathlib import Path

from lander.config import ConfigIssue, MissionConfig, line_of, read_yaml


def _is_device_or_pipeline(source: str) -> bool:
    return source.isdigit() or "!" in source or source.startswith("/dev/video")


def preflight_issues(mission: MissionConfig, mission_path: str | Path) -> list[ConfigIssue]:
    path = Path(mission_path)
    data, node = read_yaml(path, "mission file")
    out: list[ConfigIssue] = []

    def issue(loc: list[str], message: str) -> None:
        out.append(
            ConfigIssue(".".join(loc), line_of(node, loc) if node is not None else None, message, str(path))
        )

    if not data:
        issue([], "the file is empty: a mission needs at least its camera and, to simulate, a `sim:` section")
        return out
    fence = _robot_leaves_geofence(mission)
    if fence is not None:
        fsm = data.get("fsm") if isinstance(data.get("fsm"), dict) else {}
        issue(["fsm", "geofence_radius_m"] if "geofence_radius_m" in fsm else ["sim", "ugv"], fence)
    cam = mission.camera
    source = cam.source
    if source == "sim":
        if mission.sim is None:
            issue(
                ["camera", "source"],
                "'sim' needs a `sim:` section (a simulated world to see), or set a real camera source",
            )
        return out
    if source.startswith("/dev/video"):
        if not Path(source).exists():
            issue(
                ["camera", "source"], f"no such camera device {source} (is it plugged in? `ls /dev/video*`)"
            )
        return out
    if _is_device_or_pipeline(source):
        return out  # a device index or a GStreamer pipeline opens only when it is used
    video = Path(source)
    if not video.is_file():
        issue(
            ["camera", "source"],
            f"{source}: no such video file (relative to the working directory {Path.cwd()})",
        )
        return out
    size = _video_size(mission, source)
    if size is None:
        issue(["camera", "source"], f"{source}: OpenCV cannot decode a frame of this video")
    elif size != (cam.intrinsics.width_px, cam.intrinsics.height_px):
        where = "camera.calibration_file" if cam.calibration_file else "camera.intrinsics"
        issue(
            ["camera", "source"],
            f"{source} has {size[0]}x{size[1]} frames but {where} is for "
            f"{cam.intrinsics.width_px}x{cam.intrinsics.height_px}: calibrate at the video's resolution",
        )
    return out


def soonest_landing_s(mission: MissionConfig) -> float:
    """The soonest a simulated landing can end, in sim time: the fake autopilot's estimator, its
    take-off, the climb to the search altitude and a descent from there (no search, no chase)."""
    assert mission.sim is not None
    ap, c, f = mission.sim.autopilot, mission.controller, mission.fsm
    takeoff_m = mission.connection.autopilot_takeoff_altitude_m
    roof_m = mission.sim.ugv.roof_height_m
    return (
        ap.estimator_ready_after_s
        + takeoff_m / ap.takeoff_speed_mps
        + abs(f.search_altitude_m - takeoff_m) / c.max_climb_speed_mps
        + (f.search_altitude_m - roof_m) / max(c.descent_speed_far_mps, c.descent_speed_near_mps)
    )


def _robot_leaves_geofence(mission: MissionConfig) -> str | None:
    """Why a simulated robot cannot be landed on inside the geofence, if it cannot: it starts
    outside it, or drives out of it before the soonest landing could end."""
    if mission.sim is None:
        return None
    from lander.sim.robot import GroundRobot

    radius_m = mission.fsm.geofence_radius_m
    robot = GroundRobot(mission.sim.ugv)
    if math.hypot(*robot.position_ne_m) > radius_m:
        return f"the simulated robot starts outside the {radius_m:g} m geofence (sim.ugv.start_ned_m)"
    soonest_s = soonest_landing_s(mission)
    step_s = 0.05
    while robot.time_s < soonest_s:
        robot.step(step_s)
        if math.hypot(*robot.position_ne_m) > radius_m:
            exit_s = robot.time_s
            # the radius it would need by twice that time, leaving room for a search and a chase
            while robot.time_s < 2.0 * soonest_s:
                robot.step(step_s)
            wanted_m = math.ceil(math.hypot(*robot.position_ne_m) / 10.0) * 10.0
            return (
                f"the simulated robot drives out of the {radius_m:g} m geofence {exit_s:.1f} s into the "
                f"simulation, before the soonest landing could end (about {soonest_s:.0f} s): set "
                f"fsm.geofence_radius_m to {wanted_m:g} or more"
            )
    return None


def _video_size(mission: MissionConfig, source: str) -> tuple[int, int] | None:
    from lander.camera.base import CameraError
    from lander.camera.opencv_source import OpenCvSource
    from lander.clock import MonotonicClock

    src = OpenCvSource(mission.camera, MonotonicClock(), paced=False)
    try:
        src.open()
        frame = src.read()
    except CameraError:
        return None
    finally:
        src.close()
    if frame is None:
        return None
    h, w = frame.image.shape[:2]
    return w, h
