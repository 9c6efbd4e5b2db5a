"""The `lander` command line: config check/schema, pad, detect, sim, campaign, calibrate, replay,
plot, fly, sim-vehicle."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from lander import __version__
from lander.config import ConfigError, MissionConfig, load_mission, load_pad, mission_schema

EXIT_BAD_INPUT = 2


def _err(msg: str) -> None:
    print(f"lander: {msg}", file=sys.stderr)


def _load(path: str) -> MissionConfig:
    return load_mission(path)


def cmd_config(args: argparse.Namespace) -> int:
    if args.action == "schema":
        print(json.dumps(mission_schema(), indent=2))
        return 0
    if not args.file:
        _err("config check needs a FILE")
        return EXIT_BAD_INPUT
    mission = _load(args.file)
    if not _preflight_ok(mission, args.file):
        return EXIT_BAD_INPUT
    print("ok")
    return 0


def _preflight_ok(mission: MissionConfig, path: str) -> bool:
    """Print what would stop the mission once connected; True when nothing would."""
    from lander.preflight import preflight_issues

    issues = sorted(preflight_issues(mission, path), key=lambda i: (i.line or 0, i.path))
    for issue in issues:
        print(str(issue), file=sys.stderr)
    return not issues


def cmd_pad(args: argparse.Namespace) -> int:
    from lander.perception.layout import PadLayout
    from lander.perception.verify import print_pad
    from lander.printout import Paper

    pad = load_pad(args.pad) if args.pad else MissionConfig().pad
    layout = PadLayout.from_config(pad)
    out = Path(args.out)
    try:
        sheet, report = print_pad(layout, out, args.dpi, Paper(args.paper))
    except (OSError, ValueError) as exc:
        _err(f"cannot write {out}: {exc}")
        return EXIT_BAD_INPUT
    tw, th = sheet.target_size_px
    page = sheet.pages[0]
    cols, rows = sheet.grid
    pages = (
        f"{len(sheet.pages)} pages ({rows} rows x {cols} columns, overlapping 15 mm)"
        if sheet.tiled
        else "1 page"
    )
    print(
        f"wrote {out}: the pad is {tw / sheet.px_per_m * 100:.1f} x {th / sheet.px_per_m * 100:.1f} cm, on "
        f"{pages} of {page.width_m * 1000:.0f} x {page.height_m * 1000:.0f} mm at {args.dpi:g} dpi"
    )
    print("print at 100 % (actual size), measure the 100 mm bar and a marker with a ruler")
    if sheet.tiled:
        print("cut each sheet at its crosses and lay it over its neighbour so the crosses meet")
    for line in report.lines:
        print(f"  read back: {line}")
    if not report.ok:
        _err("the written pad does not detect back to its layout")
        return 1
    return 0


def cmd_detect(args: argparse.Namespace) -> int:
    import cv2
    import numpy as np

    from lander.perception.frame import Perception

    mission = _load(args.config) if args.config else MissionConfig()
    if not Path(args.image).is_file():  # checked first: OpenCV would print its own warning
        _err(f"cannot read image {args.image!r}: no such file")
        return EXIT_BAD_INPUT
    raw = cv2.imread(args.image, cv2.IMREAD_GRAYSCALE)
    if raw is None:
        _err(f"cannot read image {args.image!r} (not an image OpenCV can decode)")
        return EXIT_BAD_INPUT
    h, w = raw.shape
    intr = mission.camera.intrinsics
    if (w, h) != (intr.width_px, intr.height_px):
        try:
            scaled = intr.scaled_to(w, h)
        except ValueError as exc:
            _err(str(exc))
            return EXIT_BAD_INPUT
        print(
            f"the image is {w}x{h}, the calibration {intr.width_px}x{intr.height_px}: intrinsics scaled "
            f"by {w / intr.width_px:.3g} (fx {scaled.fx_px:.1f} px)",
            file=sys.stderr,
        )
        camera = mission.camera.model_copy(update={"intrinsics": scaled})
        mission = mission.model_copy(update={"camera": camera})
    perception = Perception(mission)
    result = perception.process(np.asarray(raw, np.uint8), 0.0, None)
    out: dict[str, Any] = {
        "markers": [{"id": m.id, "corners": m.corners_px.round(3).tolist()} for m in result.markers],
        "pad": None,
    }
    if result.fix is not None:
        f = result.fix
        out["pad"] = {
            "position_camera_m": [round(float(v), 4) for v in f.position_cam_m],
            "yaw_deg": round(f.yaw_cam_deg, 2),
            "reprojection_error_px": round(f.reprojection_error_px, 3),
            "markers_used": f.markers_used,
        }
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{len(out['markers'])} pad marker(s): {[m['id'] for m in out['markers']]}")
        if out["pad"]:
            p = out["pad"]
            print(
                f"pad at {p['position_camera_m']} m (camera frame), yaw {p['yaw_deg']}°, "
                f"reprojection {p['reprojection_error_px']} px, {p['markers_used']} marker(s)"
            )
        else:
            print("no pad pose" + (f" ({result.rejection.reason})" if result.rejection else ""))
    return 0


def cmd_sim(args: argparse.Namespace) -> int:
    from lander.campaign.command import cmd_sim as run

    return run(args)


def cmd_fly(args: argparse.Namespace) -> int:
    import asyncio
    from datetime import UTC, datetime

    from lander.logs import configure_logging
    from lander.wiring import build_flight

    mission = _load(args.config)
    if not _preflight_ok(mission, args.config):
        _err("not flying: fix the mission first (nothing was connected)")
        return EXIT_BAD_INPUT
    if args.live is not None and args.no_record:
        _err("--live serves what is recorded: drop --no-record")
        return EXIT_BAD_INPUT
    configure_logging(json_lines=True if args.json_logs else None)
    record_path: str | None = None
    recorder = None
    live = None
    if args.live is not None:
        from lander.record.live import LiveError, LiveServer

        try:
            live = LiveServer(port=args.live)
        except LiveError as exc:
            _err(str(exc))
            return EXIT_BAD_INPUT
        print(
            f"Foxglove live on {live.url}: in Foxglove, Open connection > Foxglove WebSocket", file=sys.stderr
        )
    if args.live is not None or (not args.no_record and (args.record or mission.recording.enabled)):
        from lander.record.mcap_recorder import McapRecorder, RecorderError

        if args.record:
            record_path = args.record
        else:
            stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
            record_path = str(Path(mission.recording.directory) / f"{stamp}-{mission.name}.mcap")
        try:
            recorder = McapRecorder.open(record_path, mission, source_file=args.config, live=live)
        except RecorderError as exc:
            _err(str(exc))
            if live is not None:
                live.stop()
            return EXIT_BAD_INPUT

    async def run() -> int:
        flight = build_flight(mission, recorder=recorder, record_path=record_path)
        if recorder is not None:
            recorder.start()
        try:
            summary = await flight.run()
        finally:
            if recorder is not None:
                await recorder.close()
            if live is not None:
                await asyncio.sleep(0.5)  # the last messages on their way to the viewers
                live.stop()
        if recorder is not None:
            summary.record_path = record_path
            summary.message = summary.message or ""
            for line in recorder.report_lines():
                print(line, file=sys.stderr)
        if args.json:
            print(json.dumps(summary.as_json()))
        else:
            for line in summary.lines():
                print(line)
        return summary.exit_code

    return asyncio.run(run())


def cmd_sim_vehicle(args: argparse.Namespace) -> int:
    import asyncio
    import signal

    from lander.logs import configure_logging
    from lander.sim.mavlink_vehicle import serve_standalone

    mission = _load(args.config)
    if mission.sim is None:
        _err(f"{args.config} has no `sim:` section: there is no vehicle to simulate")
        return EXIT_BAD_INPUT
    if args.port is not None:
        autopilot = mission.sim.autopilot.model_copy(update={"api_port": args.port})
        mission = mission.model_copy(update={"sim": mission.sim.model_copy(update={"autopilot": autopilot})})
    configure_logging()

    async def run() -> int:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        await serve_standalone(mission, stop)
        return 0

    return asyncio.run(run())


def cmd_replay(args: argparse.Namespace) -> int:
    from lander.record.reader import LogError, read_log
    from lander.record.replay import replay

    try:
        log = read_log(args.log)
        mission = _load(args.config) if args.config else None
        report = replay(log, mission, source=args.source)
    except LogError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    if log.truncated:
        _err(f"{args.log} is truncated ({log.truncated}); replayed the {report.ticks} ticks it holds")
    if args.json:
        print(json.dumps(report.as_json()))
        return 0
    print(f"replayed {report.ticks} ticks from {report.source} at {report.replay_speed_x:.1f}x real time")
    if report.source == "frames":
        print(f"  {report.frames_reprocessed} frames re-detected, {report.frames_missing} without an image")
    verdict = report.verdict(args.tolerance_mps)
    if verdict == "exact":
        print("  exact: every setpoint, phase and transition is as recorded")
    elif verdict == "within tolerance":
        print(
            f"  within tolerance: every phase and transition as recorded; setpoints differ by at most "
            f"{report.max_setpoint_diff_mps:.2g} m/s (tolerance {args.tolerance_mps:g} m/s) on "
            f"{report.diverged_ticks} of {report.ticks} ticks"
            + (
                ": frames decoded again from JPEG differ in their last bits"
                if report.source == "frames"
                else ""
            )
        )
    else:
        print(
            f"  DIVERGED: {report.diverged_ticks} ticks differ ({report.decision_ticks} in phase, command or "
            f"transition), first at {report.first_divergence_s:.3f} s ({report.first_divergence}); largest "
            f"setpoint difference {report.max_setpoint_diff_mps:.4f} m/s"
        )
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from lander.record.plots import write_plots
    from lander.record.reader import LogError, read_log

    try:
        log = read_log(args.log)
    except LogError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    try:
        written = write_plots(log, Path(args.out))
    except OSError as exc:
        _err(f"cannot write plots to {args.out}: {exc.strerror or exc}")
        return EXIT_BAD_INPUT
    except (KeyError, TypeError, ValueError) as exc:  # a log whose records are not what lander wrote
        _err(f"cannot plot {args.log}: a record is not as lander writes it ({type(exc).__name__}: {exc})")
        return EXIT_BAD_INPUT
    if log.truncated:
        _err(f"{args.log} is truncated ({log.truncated}): plotted as far as it goes")
    for path in written:
        print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lander", description="Vision-based landing on a moving ground robot."
    )
    parser.add_argument("--version", action="version", version=f"lander {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("config", help="check a mission file or print the JSON Schema")
    p.add_argument(
        "action",
        choices=["check", "schema"],
        help="check: validate FILE and everything it needs to fly; schema: print the JSON Schema",
    )
    p.add_argument("file", nargs="?", help="the mission file (YAML) to check")
    p.set_defaults(func=cmd_config)

    p = sub.add_parser(
        "pad", help="write the pad to print at true scale (PDF or PNG), checked by reading it back"
    )
    p.add_argument("--pad", help="pad file (default: the thesis pad)")
    p.add_argument("--out", required=True, help="pad.pdf or pad.png")
    p.add_argument(
        "--paper",
        choices=["fit", "a4", "a3", "letter"],
        default="fit",
        help="paper size; a pad larger than it is tiled over several pages "
        "(default %(default)s: one page the pad's size)",
    )
    p.add_argument("--dpi", type=float, default=300.0, help="print resolution (default %(default)s)")
    p.set_defaults(func=cmd_pad)

    p = sub.add_parser("detect", help="detect the pad in one image")
    p.add_argument("image", help="an image file OpenCV reads (PNG, JPEG, ...)")
    p.add_argument(
        "--config", help="mission whose pad and camera to use (default: the thesis pad and camera)"
    )
    p.add_argument("--json", action="store_true", help="print the markers and pad pose as one JSON object")
    p.set_defaults(func=cmd_detect)

    p = sub.add_parser("sim", help="fly the mission's scenario in the lockstep simulator")
    p.add_argument("--config", required=True, help="the mission file; it needs a `sim:` section")
    p.add_argument(
        "--seeds",
        type=int,
        default=1,
        help="runs, one per seed from sim.seed up (default %(default)s)",
    )
    p.add_argument("--jobs", type=int, default=1, help="parallel processes (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print every run and the summary as one JSON object")
    p.add_argument(
        "--record", metavar="DIR", help="record each seed's run to DIR/<mission>-<cell>-seed<N>.mcap"
    )
    p.set_defaults(func=cmd_sim)

    from lander.campaign.command import add_parsers as add_campaign_parsers

    add_campaign_parsers(sub)

    from lander.calibration.command import add_parsers as add_calibration_parsers

    add_calibration_parsers(sub)

    p = sub.add_parser("replay", help="replay a flight log through the pipeline and report divergence")
    p.add_argument("log", help="a flight log (.mcap) written by lander fly or lander sim --record")
    p.add_argument("--config", help="replay with this mission config instead of the recorded one")
    p.add_argument(
        "--from",
        dest="source",
        choices=["detections", "frames"],
        default="detections",
        help="replay the recorded detections, or run perception again on the recorded frames "
        "(default %(default)s)",
    )
    p.add_argument(
        "--tolerance-mps",
        type=float,
        default=1e-3,
        help="setpoint difference still 'within tolerance' when every decision is the same "
        "(default %(default)s m/s)",
    )
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("plot", help="draw a flight log's figures (PNG) and a one-page summary (PNG and PDF)")
    p.add_argument("log", help="a flight log (.mcap) written by lander fly or lander sim --record")
    p.add_argument("--out", required=True, help="folder for the figures")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("fly", help="fly the mission (the built-in fake vehicle when it has a `sim:` section)")
    p.add_argument("--config", required=True, help="the mission file (YAML); `lander config check` it first")
    p.add_argument("--record", help="record to this MCAP file (default: runs/<UTC time>-<mission>.mcap)")
    p.add_argument("--no-record", action="store_true", help="record nothing")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--json-logs", action="store_true", help="log JSON lines even on a terminal")
    p.add_argument(
        "--live",
        nargs="?",
        type=int,
        const=8765,
        metavar="PORT",
        help="serve the flight's channels to Foxglove live over WebSocket while flying (default port 8765)",
    )
    p.set_defaults(func=cmd_fly)

    p = sub.add_parser(
        "sim-vehicle", help="run the fake PX4 alone, for any MAVLink client (udpin://0.0.0.0:14540)"
    )
    p.add_argument("--config", required=True, help="a mission file with a `sim:` section")
    p.add_argument("--port", type=int, help="API port to send to (default sim.autopilot.api_port, 14540)")
    p.set_defaults(func=cmd_sim_vehicle)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
        return code
    except ConfigError as exc:
        for issue in exc.issues:
            print(str(issue), file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _err("interrupted")
        return 130
    except BrokenPipeError:
        # whoever read our output stopped (`| head`): not an error, and nothing more to say
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
