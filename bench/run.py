"""`make bench`: ratios measured side by side in one run (this machine is noisy: read ratios, not times)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lander.config import IntrinsicsConfig, MissionConfig, load_mission
from lander.perception.frame import Perception
from lander.sim.lockstep import run_landing
from tests.perception_scenes import make_scenes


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


def _recorded_ratio(mission: MissionConfig, path: Path) -> tuple[float, float, float]:
    """CPU per tick recorded ÷ plain (best of three interleaved pairs: noise hits both alike), the
    writer thread's own CPU as a share of a plain tick, and the plain tick's CPU in seconds."""
    from lander.record.mcap_recorder import McapRecorder

    plain, recorded, writer = [], [], []
    for _ in range(3):
        t0 = time.process_time()
        r = run_landing(mission, 0)
        plain.append((time.process_time() - t0) / r.ticks)
        rec = McapRecorder.open(path, mission, drop_frames=False)
        rec.start()
        t0 = time.process_time()
        r = run_landing(mission, 0, recorder=rec)
        rec.close_sync()
        recorded.append((time.process_time() - t0) / r.ticks)
        writer.append(rec.writer_cpu_s / r.ticks)
    return min(recorded) / min(plain), min(writer) / min(plain), min(plain)


def bench_recording() -> None:
    import tempfile

    from lander.record.reader import read_log
    from lander.record.replay import replay

    mission = load_mission(Path(__file__).resolve().parents[1] / "missions/thesis_moving_1mps.yaml")
    raw = mission.model_copy(
        update={"recording": mission.recording.model_copy(update={"lossless_frames": True})}
    )
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        raw_ratio, raw_writer, _ = _recorded_ratio(raw, path)
        ratio, writer, plain_s = _recorded_ratio(mission, path)
        # The floor under that ratio: encoding one frame, against the same plain tick.
        from lander.sim.lockstep import World

        assert mission.sim is not None
        image = World(mission, mission.sim, 0).render()
        params = [int(cv2.IMWRITE_JPEG_QUALITY), mission.recording.jpeg_quality]
        t_jpeg = _best_of(lambda: [cv2.imencode(".jpg", image, params) for _ in range(20)]) / 20
        print(
            "lockstep recording, every frame, CPU per tick with / without: "
            f"JPEG q{mission.recording.jpeg_quality} {ratio:.3f}x (the writer thread alone {writer:.2f} "
            f"of a plain tick; JPEG encoding alone {t_jpeg / plain_s:.2f}); "
            f"raw frames {raw_ratio:.3f}x (writer {raw_writer:.2f})"
        )
        log = read_log(path)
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

    from lander.app import Flight
    from lander.record.mcap_recorder import McapRecorder

    root = Path(__file__).resolve().parents[1]
    source = root / "missions/sim-stationary.yaml"
    mission = load_mission(source)
    assert mission.sim is not None
    mission = mission.model_copy(update={"sim": mission.sim.model_copy(update={"vehicle": "external"})})

    async def flight(record: Path | None) -> tuple[float, float, str]:
        recorder = None
        if record is not None:
            recorder = McapRecorder.open(record, mission)
            recorder.start()
        t0 = time.process_time()
        summary = await Flight(mission, recorder=recorder).run()
        cpu = time.process_time() - t0
        writer = 0.0
        if recorder is not None:
            await recorder.close()
            writer = recorder.writer_cpu_s
        ticks = max(summary.ticks, 1)
        return cpu / ticks, writer / ticks, summary.outcome

    def fly(record: Path | None) -> tuple[float, float, str]:
        vehicle = subprocess.Popen(
            [sys.executable, "-m", "lander.cli", "sim-vehicle", "--config", str(source)],
            cwd=root,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            return asyncio.run(flight(record))
        finally:
            vehicle.send_signal(signal.SIGINT)
            vehicle.wait()

    plain, recorded, writer, outcomes = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(3):
            p, _, out_p = fly(None)
            r, w, out_r = fly(Path(tmp) / "live.mcap")
            plain.append(p)
            recorded.append(r)
            writer.append(w)
            outcomes += [out_p, out_r]
    print(
        f"live flight against the fake PX4 in its own process, every frame as JPEG, CPU per tick with / "
        f"without recording: {min(recorded) / min(plain):.3f}x (the writer thread alone "
        f"{min(writer) / min(plain):.2f} of a plain tick of {1e3 * min(plain):.1f} ms; "
        f"outcomes {sorted(set(outcomes))})"
    )


def main() -> int:
    cv2.setNumThreads(1)
    bench_pose_overhead()
    bench_sim_speed()
    bench_recording()
    if "--quick" not in sys.argv:
        bench_live_recording()
    return 0


if __name__ == "__main__":
    sys.exit(main())
