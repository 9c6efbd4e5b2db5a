"""What `lander fly` would refuse once connected, found before it connects: `lander config check`
and `lander fly` both run these checks, so "ok" means the mission can fly.

Checks the file (not empty), the camera (a simulated camera has a `sim:` section; a video file
exists and its frames are the calibration's size; a V4L2 device exists), beyond what the config
tree's validation already holds (types, ranges, the calibration and pad files loading).
"""

from __future__ import annotations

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
