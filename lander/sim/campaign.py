"""Many seeds of one scenario, and their statistics (the shape Monte Carlo campaigns will reuse)."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from lander.config import MissionConfig
from lander.perception.frame import Perception
from lander.sim.lockstep import RunResult, run_landing


def _one(args: tuple[MissionConfig, int, str | None]) -> RunResult:
    import cv2

    cv2.setNumThreads(1)  # one core per run: runs are the parallel unit
    mission, seed, record_dir = args
    if record_dir is None:
        return run_landing(mission, seed)
    from pathlib import Path

    from lander.record.mcap_recorder import McapRecorder

    recorder = McapRecorder.open(
        Path(record_dir) / f"{mission.name}-seed{seed}.mcap", mission, drop_frames=False
    )
    recorder.start()
    try:
        return run_landing(mission, seed, recorder=recorder)
    finally:
        recorder.close_sync()


def run_seeds(
    mission: MissionConfig,
    seeds: list[int],
    jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
    record_dir: str | None = None,
) -> list[RunResult]:
    results: list[RunResult] = []
    if jobs <= 1:
        for i, seed in enumerate(seeds):
            results.append(_one((mission, seed, record_dir)))
            if progress:
                progress(i + 1, len(seeds))
        return results
    # Compile (or load) perception's kernels here once: forked workers inherit them, instead of
    # each compiling for ~12 s on a machine's first run and writing the same cache at once.
    Perception(mission)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for i, r in enumerate(pool.map(_one, [(mission, s, record_dir) for s in seeds])):
            results.append(r)
            if progress:
                progress(i + 1, len(seeds))
    return results


def _pct(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"p50": None, "p95": None}
    arr = np.asarray(values)
    return {"p50": float(np.percentile(arr, 50)), "p95": float(np.percentile(arr, 95))}


def summarize(results: list[RunResult]) -> dict[str, Any]:
    landed = [r for r in results if r.outcome == "landed"]
    return {
        "runs": len(results),
        "landed": len(landed),
        "success_rate": len(landed) / len(results) if results else 0.0,
        "time_to_land_s": _pct([r.time_to_land_s for r in landed if r.time_to_land_s is not None]),
        "touchdown_error_m": _pct([r.touchdown_error_m for r in landed if r.touchdown_error_m is not None]),
    }
