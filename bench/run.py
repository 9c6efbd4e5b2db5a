"""`make bench`: ratios measured side by side in one run (this machine is noisy: read ratios, not times)."""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lander.config import IntrinsicsConfig, MissionConfig, load_mission
from lander.perception.frame import Perception
from lander.sim.lockstep import run_landing
from tests.perception_scenes import make_scenes

LIVE_PAIRS = int(
    os.environ.get("LIVE_PAIRS", "3")
)  # interleaved plain/recorded flights per camera kind (~20 s each)


def _best_of(fn, repeats: int = 5) -> float:  # type: ignore[no-untyped-def]
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_pose_overhead() -> None:
    for w, h, f in ((848, 480, 615.0), (1280, 720, 928.0)):
        intr = IntrinsicsConfig(width_px=w, height_px=h, fx_px=f, fy_px=f, cx_px=w / 2, cy_px=h / 2)
        mission = MissionConfig().model_copy(
            update={"camera": MissionConfig().camera.model_copy(update={"intrinsics": intr})}
        )
        perception = Perception(mission)
        scenes = make_scenes(mission, perception, [1.0, 2.0, 4.0, 6.0], 10, seed=5)
        raw = perception.detector._detector  # the bare cv2.aruco.ArucoDetector

        def detect_only(scenes=scenes, raw=raw) -> None:  # type: ignore[no-untyped-def]
            for s in scenes:
                raw.detectMarkers(s.image)

        def full(scenes=scenes, perception=perception) -> None:  # type: ignore[no-untyped-def]
            for s in scenes:
                perception.process(s.image, 0.0, s.attitude)

        def detect_refined(scenes=scenes, perception=perception) -> None:  # type: ignore[no-untyped-def]
            for s in scenes:
                perception.detector.detect(s.image)

        t_raw = _best_of(detect_only)
        t_refined = _best_of(detect_refined)
        t_full = _best_of(full)
        print(
            f"{w}x{h}: pad pose per frame / raw detectMarkers {t_full / t_raw:.3f}; "
            f"of which edge-fit corner refinement {t_refined / t_raw:.3f}, "
            f"PnP + flip + covariance alone {t_full / t_refined:.3f} of refined detection"
        )


def bench_sim_speed() -> None:
    mission = load_mission(Path(__file__).resolve().parents[1] / "missions/thesis_moving_1mps.yaml")
    run_landing(mission, 99)  # builds the shared scenery once, as every campaign process does
    sims, walls = 0.0, 0.0
    for seed in range(3):
        t0 = time.perf_counter()
        r = run_landing(mission, seed)
        walls += time.perf_counter() - t0
        sims += r.sim_time_s
    print(f"lockstep simulator, full landing at 848x480 30 fps, one core: {sims / walls:.1f}x real time")


def _with(mission: MissionConfig, lossless: bool = False, mjpeg: bool = False) -> MissionConfig:
    return mission.model_copy(
        update={
            "recording": mission.recording.model_copy(update={"lossless_frames": lossless}),
            "camera": mission.camera.model_copy(update={"pixel_format": "mjpeg" if mjpeg else "grey"}),
        }
    )


def _jpeg_encode_s(mission: MissionConfig) -> float:
    """One frame's JPEG encoding: what recording adds per frame, or an MJPEG camera does itself."""
    from lander.sim.world import World

    assert mission.sim is not None
    image = World(mission, mission.sim, 0).render()
    params = [int(cv2.IMWRITE_JPEG_QUALITY), mission.recording.jpeg_quality]
    return _best_of(lambda: [cv2.imencode(".jpg", image, params) for _ in range(20)]) / 20


def _report(
    name: str, plain: list[float], recorded: list[float], writer: list[float], camera_s: float
) -> str:
    """Best CPU per tick recorded ÷ best plain, and median ÷ median (interleaved runs: noise hits
    both alike), the writer's own CPU as a share of a plain tick, and — for an MJPEG camera, whose
    plain tick here includes the simulated camera's own JPEG encoding (``camera_s`` per tick,
    hardware in a real camera) — the ratio with that taken out of the plain tick."""
    p, r, w = min(plain), min(recorded), min(writer)
    median = statistics.median(recorded) / statistics.median(plain)
    out = f"{name} {r / p:.3f}x, medians {median:.3f}x "
    out += f"(writer alone {w / p:.2f} of a {1e3 * p:.2f} ms plain tick"
    if camera_s > 0.0:
        out += f"; {1 + (r - p) / (p - camera_s):.3f}x without the simulated camera's own encoding"
    return out + ")"


def bench_recording() -> None:
    import tempfile

    from lander.record.mcap_recorder import McapRecorder
    from lander.record.reader import read_log
    from lander.record.replay import replay

    mission = load_mission(Path(__file__).resolve().parents[1] / "missions/thesis_moving_1mps.yaml")
    t_jpeg = _jpeg_encode_s(mission)
    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        for name, m in (
            ("JPEG", _with(mission)),
            ("raw frames", _with(mission, lossless=True)),
            ("MJPEG camera", _with(mission, mjpeg=True)),
        ):
            plain, recorded, writer = [], [], []
            frames_per_tick = 1.0
            for _ in range(3):
                t0 = time.process_time()
                r = run_landing(m, 0)
                plain.append((time.process_time() - t0) / r.ticks)
                rec = McapRecorder.open(path, m, drop_frames=False)
                rec.start()
                t0 = time.process_time()
                r = run_landing(m, 0, recorder=rec)
                rec.close_sync()
                recorded.append((time.process_time() - t0) / r.ticks)
                writer.append(rec.writer_cpu_s / r.ticks)
                frames_per_tick = r.frames / r.ticks
            camera_s = t_jpeg * frames_per_tick if m.camera.pixel_format == "mjpeg" else 0.0
            lines.append(_report(name, plain, recorded, writer, camera_s))
            if name == "JPEG":
                lines[-1] += f", JPEG encoding alone {t_jpeg / min(plain):.2f} of it"
                log = read_log(path)
    print("lockstep recording, every frame, CPU per tick with / without: " + "; ".join(lines))
    speeds = [replay(log).replay_speed_x for _ in range(3)]
    frames = replay(log, source="frames")
    print(
        f"replay of a landing: from detections {max(speeds):.0f}x real time, "
        f"from frames {frames.replay_speed_x:.1f}x real time"
    )


def bench_live_recording() -> None:
    """The same comparison on `lander fly` in real time, against the fake PX4 run as its own process
    (`lander sim-vehicle`), as a real autopilot would be: the CPU is lander's alone — MAVSDK,
    camera (rendered in-process, standing in for capture), perception, control, and the recorder."""
    import asyncio
    import signal
    import subprocess
    import tempfile

    from lander.record.mcap_recorder import McapRecorder
    from lander.wiring import build_flight

    root = Path(__file__).resolve().parents[1]
    source = root / "missions/sim-stationary.yaml"
    base = load_mission(source)
    assert base.sim is not None
    base = base.model_copy(update={"sim": base.sim.model_copy(update={"vehicle": "external"})})
    t_jpeg = _jpeg_encode_s(base)

    async def flight(mission: MissionConfig, record: Path | None) -> tuple[float, float, float, str]:
        recorder = None
        if record is not None:
            recorder = McapRecorder.open(record, mission)
            recorder.start()
        summary = await build_flight(mission, recorder=recorder).run()
        if recorder is not None:
            await recorder.close()
        # CPU from the flight's first tick to its last (set-up — loading, connecting, ~1 s of CPU —
        # would dilute both sides), and the recorder's own part of it over the same ticks
        assert summary.cpu_per_tick_s is not None, summary.outcome
        frames_per_tick = summary.frames / max(summary.ticks, 1)
        recorder_s = summary.recorder_cpu_per_tick_s or 0.0
        return summary.cpu_per_tick_s, recorder_s, frames_per_tick, summary.outcome

    def fly(mission: MissionConfig, record: Path | None) -> tuple[float, float, float, str]:
        vehicle = subprocess.Popen(
            [sys.executable, "-m", "lander.cli", "sim-vehicle", "--config", str(source)],
            cwd=root,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            return asyncio.run(flight(mission, record))
        finally:
            vehicle.send_signal(signal.SIGINT)
            vehicle.wait()

    lines, outcomes = [], set()
    with tempfile.TemporaryDirectory() as tmp:
        for name, m in (("JPEG", _with(base)), ("MJPEG camera", _with(base, mjpeg=True))):
            plain, recorded, within, shares = [], [], [], []
            camera_s = 0.0
            for _ in range(LIVE_PAIRS):
                p, _, _, out_p = fly(m, None)
                r, rec_s, frames_per_tick, out_r = fly(m, Path(tmp) / "live.mcap")
                plain.append(p)
                recorded.append(r)
                if name == "MJPEG camera":  # the simulated camera's own encoding: hardware in a real one
                    camera_s = t_jpeg * frames_per_tick
                within.append((r - camera_s) / (r - rec_s - camera_s))
                shares.append(rec_s / r)
                outcomes |= {out_p, out_r}
            direct = statistics.median(recorded) / statistics.median(plain)
            lines.append(
                f"{name}: the recorded flight / itself without the recorder's CPU "
                f"{min(within):.3f}-{max(within):.3f}x (median {statistics.median(within):.3f}x"
                + (", the simulated camera's own encoding left out" if camera_s else "")
                + f"; the recorder {statistics.median(shares):.2f} of a "
                f"{1e3 * statistics.median(recorded):.2f} ms tick), recorded / plain flights "
                f"{direct:.3f}x (medians)"
            )
    print(
        f"live flight against the fake PX4 in its own process, every frame, {LIVE_PAIRS} pairs of "
        f"flights: {'; '.join(lines)}; outcomes {sorted(outcomes)}"
    )


def bench_live_foxglove() -> None:
    """`lander fly --live` against the same flight without it, both recorded, interleaved pairs
    against the fake PX4 in its own process, with a Foxglove WebSocket client subscribed to every
    channel (images included) while it flies: what serving live costs the control loop."""
    import asyncio
    import signal
    import subprocess
    import tempfile

    from lander.record.live import LiveServer
    from lander.record.mcap_recorder import McapRecorder
    from lander.wiring import build_flight

    root = Path(__file__).resolve().parents[1]
    source = root / "missions/sim-stationary.yaml"
    base = load_mission(source)
    assert base.sim is not None
    mission = _with(base.model_copy(update={"sim": base.sim.model_copy(update={"vehicle": "external"})}))

    def fly(record: Path, live: bool) -> tuple[dict[str, float], int]:
        vehicle = subprocess.Popen(
            [sys.executable, "-m", "lander.cli", "sim-vehicle", "--config", str(source)],
            cwd=root,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        server = LiveServer(port=0, host="127.0.0.1") if live else None
        # the viewer in a process of its own, as Foxglove is: not competing for this one's GIL
        client = (
            subprocess.Popen(
                [sys.executable, "-m", "tests.foxglove_client", server.url, os.environ.get("LIVE_SKIP", "")],
                cwd=root,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )
            if server is not None and os.environ.get("LIVE_CLIENT", "1") == "1"
            else None
        )
        try:
            recorder = McapRecorder.open(record, mission, live=server)

            async def go():  # type: ignore[no-untyped-def]
                recorder.start()
                try:
                    return await build_flight(mission, recorder=recorder).run()
                finally:
                    await recorder.close()

            summary = asyncio.run(go())
        finally:
            served = 0
            if client is not None:
                client.send_signal(signal.SIGTERM)
                out, _ = client.communicate(timeout=30)
                served = sum(json.loads(out or "{}").values())
            if server is not None:
                server.stop()
            vehicle.send_signal(signal.SIGINT)
            vehicle.wait()
        assert summary.cpu_per_tick_s is not None and summary.frame_to_setpoint_p95_s is not None
        return {
            "cpu per tick": summary.cpu_per_tick_s,
            "frame→setpoint p95": summary.frame_to_setpoint_p95_s,
            "setpoint period": 1.0 / (summary.setpoint_rate_hz or 1.0),
            "event-loop lag p99": summary.loop_lag_p99_s,
        }, served

    plain: list[dict[str, float]] = []
    live: list[dict[str, float]] = []
    served = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(LIVE_PAIRS):
            plain.append(fly(Path(tmp) / "plain.mcap", False)[0])
            figures, n = fly(Path(tmp) / "live.mcap", True)
            live.append(figures)
            served.append(n)
    parts = []
    for key in plain[0]:
        ratio = statistics.median(x[key] for x in live) / max(statistics.median(x[key] for x in plain), 1e-9)
        parts.append(f"{key} {ratio:.3f}x")
    print(
        f"Foxglove live (a client subscribed to every channel, {statistics.median(served):.0f} messages "
        f"served a flight), {LIVE_PAIRS} pairs of recorded flights, live / not (medians): " + ", ".join(parts)
    )


def bench_campaign_executors(runs: int = 12) -> None:
    """Runs per minute of each executor on this machine's cores, and each one's cost per run
    against the same runs in a plain loop: start-up (pool, Ray, shipping the cells, loading the
    kernels) apart, and steady state (first result to last) per run and worker."""
    import tempfile

    from lander.campaign.executors import LocalExecutor, RayExecutor
    from lander.campaign.runs import CellRef
    from lander.campaign.spec import load_campaign

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench.yaml"
        mission_file = root / "missions/thesis_stationary_9.yaml"
        spec.write_text(f"name: bench\nmissions: [{mission_file}]\nseeds: {runs}\n")
        campaign = load_campaign(spec)
        mission = campaign.cells[0].mission
        cells = [CellRef.of(c) for c in campaign.cells]
        tasks = [(0, seed) for seed in campaign.seeds]
        run_landing(mission, 99)  # scenery and kernels, as every worker has them before its first run

        def plain() -> float:
            t0 = time.perf_counter()
            for seed in campaign.seeds:
                run_landing(mission, seed)
            return (time.perf_counter() - t0) / runs

        executors = [("local, 1 process", lambda: LocalExecutor(jobs=1), 1)]
        executors.append(("local, 2 processes", lambda: LocalExecutor(jobs=2), 2))
        try:
            import ray  # noqa: F401

            executors.append(("ray, 1 CPU", lambda: RayExecutor("local", jobs=1), 1))
            executors.append(("ray, 2 CPUs", lambda: RayExecutor("local", jobs=2), 2))
        except ImportError:
            print("campaign: ray not installed (pip install 'lander[ray]'): no Ray figures")
        for name, make, workers in executors:
            plain_s = plain()  # measured beside each executor: the machine drifts
            t0 = time.perf_counter()
            stamps = [time.perf_counter() for _ in make().run(cells, tasks)]
            total_s = stamps[-1] - t0
            steady_s = (stamps[-1] - stamps[0]) / (len(stamps) - 1)  # per result, all workers busy
            first_s = stamps[0] - t0
            print(
                f"campaign: {name}: {60 * runs / total_s:.1f} runs/min with start-up, "
                f"{60 / steady_s:.1f} steady (plain loop {60 / plain_s:.1f} on one core); "
                f"per run and worker {steady_s * workers / plain_s:.3f}x the plain loop; "
                f"first result after {first_s:.1f} s (one run {plain_s:.1f} s)"
            )


def main() -> int:
    import logging

    from lander.logs import configure_logging

    # the flights' own logs (info: every transition) would bury the figures: warnings and errors only
    configure_logging(level=logging.WARNING)
    cv2.setNumThreads(1)
    if "campaign" in sys.argv:
        bench_campaign_executors()
        return 0
    bench_pose_overhead()
    bench_sim_speed()
    bench_recording()
    bench_campaign_executors()
    if "live" in sys.argv:
        bench_live_foxglove()
        return 0
    if "--quick" not in sys.argv:
        bench_live_recording()
        bench_live_foxglove()
    return 0


if __name__ == "__main__":
    sys.exit(main())
