"""``lander calibrate board`` (print the board) and ``lander calibrate camera`` (capture, judge,
calibrate, check, write).

Frames come from a video file, a folder of images, or the mission's camera (live: move the board
in front of it; the guidance is printed, nothing is drawn on screen).  A calibration that fails
the quality gate is refused with its reasons and nothing is written.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.calibration.board import BoardSpec, write_board
from lander.calibration.files import write_opencv, write_ros
from lander.calibration.solve import CalibrationError, Limits, calibrate, problems
from lander.calibration.views import ViewCollector
from lander.config import CameraConfig
from lander.printout import Paper, check_dpi

EXIT_BAD_INPUT = 2
EXIT_REFUSED = 1
IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm"}


def _err(msg: str) -> None:
    print(f"lander calibrate: {msg}", file=sys.stderr)


def _spec(args: argparse.Namespace) -> BoardSpec:
    return BoardSpec(
        args.squares_x, args.squares_y, args.square_mm / 1000.0, args.marker_mm / 1000.0, args.dictionary
    )


def cmd_board(args: argparse.Namespace) -> int:
    try:
        spec = _spec(args)
        check_dpi(args.dpi)
        sheet, check = write_board(spec, Path(args.out), args.dpi, Paper(args.paper))
    except (ValueError, OSError) as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    page = sheet.pages[0]
    print(
        f"wrote {args.out}: {spec.describe()}, on {len(sheet.pages)} page(s) of "
        f"{page.width_m * 1000:.0f} x {page.height_m * 1000:.0f} mm at {args.dpi:g} dpi"
    )
    print("print it at 100 % (actual size), measure the 100 mm bar, and glue it flat to something stiff")
    for line in check.lines:
        print(f"  read back: {line}")
    if not check.ok:
        _err("the written board does not detect back to its geometry")
        return EXIT_REFUSED
    return 0


Frames = Iterator[tuple[int, NDArray[np.uint8]]]


def _grey(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    return np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image, np.uint8)


def _folder_frames(folder: Path) -> Frames:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise FileNotFoundError(f"no images ({', '.join(sorted(IMAGE_SUFFIXES))}) in {folder}")
    for i, path in enumerate(files):
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            _err(f"skipped {path.name}: not an image OpenCV can decode")
            continue
        yield i, np.asarray(img, np.uint8)


def _camera_frames(camera: CameraConfig, source: str, every: int, duration_s: float) -> Frames:
    """Frames of a video file (as fast as they decode) or a live camera (for ``duration_s``)."""
    from lander.camera.opencv_source import OpenCvSource
    from lander.clock import MonotonicClock

    camera = camera.model_copy(update={"source": source})
    clock = MonotonicClock()
    live = not Path(source).is_file()
    src = OpenCvSource(camera, clock, paced=False)
    src.open()  # CameraError on a source that does not open
    try:
        start_s = clock.now_s()
        n = 0
        while not live or clock.now_s() - start_s < duration_s:
            frame = src.read()
            if frame is None:
                return
            n += 1
            if (n - 1) % every == 0:
                yield n, _grey(frame.image)
    finally:
        src.close()


def cmd_camera(args: argparse.Namespace) -> int:
    from lander.camera.base import CameraError
    from lander.config import ConfigError, load_mission

    try:
        spec = _spec(args)
    except ValueError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    out = Path(args.out)
    guess = None
    camera = CameraConfig()
    if args.config:
        try:
            mission = load_mission(args.config)
        except ConfigError as exc:
            for issue in exc.issues:
                print(str(issue), file=sys.stderr)
            return EXIT_BAD_INPUT
        camera = mission.camera
        intr = camera.intrinsics
        guess = np.array([[intr.fx_px, 0.0, intr.cx_px], [0.0, intr.fy_px, intr.cy_px], [0.0, 0.0, 1.0]])
    if args.images:
        folder = Path(args.images)
        if not folder.is_dir():
            _err(f"{folder} is not a folder of images")
            return EXIT_BAD_INPUT
        frames: Frames = _folder_frames(folder)
    else:
        source = args.video or (camera.source if args.config else None)
        if source is None:
            _err("give --video FILE, --images DIR, or --config MISSION (its camera)")
            return EXIT_BAD_INPUT
        if source == "sim":
            _err("the mission's camera is simulated: calibrate from --video or --images")
            return EXIT_BAD_INPUT
        if args.video and not Path(args.video).is_file():
            _err(f"{args.video}: no such video file")
            return EXIT_BAD_INPUT
        frames = _camera_frames(camera, source, args.every, args.duration)
    collector: ViewCollector | None = None
    last_report_s = time.monotonic()
    try:
        for index, image in frames:
            if collector is None:
                collector = ViewCollector(spec, (image.shape[1], image.shape[0]), camera_matrix=guess)
                print(f"frames {image.shape[1]}x{image.shape[0]}; looking for the {spec.describe()}")
            verdict = collector.offer(index, image)
            if args.verbose or verdict.kept:
                print(f"  frame {index}: {verdict.reason}")
            if time.monotonic() - last_report_s >= 2.0:
                print(collector.progress())
                last_report_s = time.monotonic()
            if args.views and collector.enough(args.views):
                print(f"enough views ({args.views}, covering the image, tilted both ways): stopping")
                break
    except (CameraError, FileNotFoundError, OSError) as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    if collector is None:
        _err("no frames to calibrate from")
        return EXIT_BAD_INPUT
    print(collector.progress())
    rejected: dict[str, int] = {}
    for v in collector.verdicts:
        if not v.kept:
            rejected[v.kind] = rejected.get(v.kind, 0) + 1
    if rejected:
        print(
            "rejected: "
            + ", ".join(f"{n} × {why}" for why, n in sorted(rejected.items(), key=lambda kv: -kv[1]))
        )
    try:
        cal = calibrate(collector, fix_k3=not args.free_k3)
    except CalibrationError as exc:
        _err(f"refused: {exc}")
        return EXIT_REFUSED
    for line in cal.lines():
        print(line)
    limits = Limits(max_rms_px=args.max_rms, min_views=args.min_views)
    why_not = problems(cal, limits)
    if why_not:
        for reason in why_not:
            _err(f"refused: {reason}")
        _err("nothing written")
        return EXIT_REFUSED
    try:
        out.mkdir(parents=True, exist_ok=True)
        opencv_path, ros_path = out / "camera.yaml", out / "camera_info.yaml"
        write_opencv(opencv_path, cal, spec)
        write_ros(ros_path, cal, args.name)
    except OSError as exc:
        _err(f"cannot write to {out}: {exc.strerror or exc}")
        return EXIT_BAD_INPUT
    print(f"wrote {opencv_path} (OpenCV) and {ros_path} (ROS camera_info)")
    print(f"use it: camera: {{calibration_file: {opencv_path}}}  (a path relative to the mission file)")
    return 0


def _board_options(p: argparse.ArgumentParser) -> None:
    d = BoardSpec()
    p.add_argument("--squares-x", type=int, default=d.squares_x, help="squares across (default %(default)s)")
    p.add_argument("--squares-y", type=int, default=d.squares_y, help="squares down (default %(default)s)")
    p.add_argument(
        "--square-mm",
        type=float,
        default=d.square_m * 1000,
        help="square side as printed, mm (default %(default)s)",
    )
    p.add_argument(
        "--marker-mm",
        type=float,
        default=d.marker_m * 1000,
        help="marker side as printed, mm (default %(default)s)",
    )
    p.add_argument("--dictionary", default=d.dictionary, help="ArUco dictionary (default %(default)s)")


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "calibrate", help="calibrate the camera with a ChArUco board (print it, then calibrate)"
    )
    steps = p.add_subparsers(dest="step", required=True)

    b = steps.add_parser("board", help="write the board to print, at true scale, checked by reading it back")
    b.add_argument("--out", required=True, help="board.pdf or board.png")
    b.add_argument(
        "--paper", choices=[x.value for x in Paper], default="a4", help="paper size (default %(default)s)"
    )
    b.add_argument("--dpi", type=float, default=300.0, help="print resolution (default %(default)s)")
    _board_options(b)
    b.set_defaults(func=cmd_board)

    c = steps.add_parser("camera", help="calibrate from a video, a folder of images, or the mission's camera")
    src = c.add_mutually_exclusive_group()
    src.add_argument("--video", help="a video file of the board moved in front of the camera")
    src.add_argument("--images", help="a folder of images of the board")
    c.add_argument("--config", help="mission file: its camera is the source unless --video/--images is given")
    c.add_argument("--out", required=True, help="folder for camera.yaml (OpenCV) and camera_info.yaml (ROS)")
    c.add_argument("--name", default="downward", help="camera_name in camera_info.yaml (default %(default)s)")
    c.add_argument("--every", type=int, default=3, help="look at every Nth video frame (default %(default)s)")
    c.add_argument(
        "--duration",
        type=float,
        default=120.0,
        help="live camera: capture for at most this long, s (default %(default)s)",
    )
    c.add_argument(
        "--views",
        type=int,
        default=25,
        help="stop once this many views cover the image (0: use every frame; default %(default)s)",
    )
    c.add_argument(
        "--max-rms",
        type=float,
        default=Limits.max_rms_px,
        help="refuse above this RMS reprojection error, px (default %(default)s)",
    )
    c.add_argument(
        "--min-views",
        type=int,
        default=Limits.min_views,
        help="refuse with fewer views (default %(default)s)",
    )
    c.add_argument(
        "--free-k3", action="store_true", help="also fit k3 (wide-angle lenses); it is held at 0 by default"
    )
    c.add_argument(
        "--verbose", action="store_true", help="print every frame's verdict, not only the kept ones"
    )
    _board_options(c)
    c.set_defaults(func=cmd_camera)
