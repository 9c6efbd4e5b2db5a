"""Many seeds of one scenario, and their statistics (the shape Monte Carlo campaigns will reuse)."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from lander.config import MissionConfig
from lander.sim.lockstep import RunResult, run_landing


def _one(args: tuple[MissionConfig, int]) -> RunResult:
    import cv2

    cv2.setNumThreads(1)  # one core per run: runs are the parallel unit
    mission, seed = args
    return run_landing(mission, seed)


def run_seeds(
    mission: MissionConfig,
    seeds: list[int],
    jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> list[RunResult]:
    results: list[RunResult] = []
    if jobs <= 1:
        for i, seed in enumerate(seeds):
            results.append(_one((mission, seed)))
            if progress:
                progress(i + 1, len(seeds))
        return results
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for i, r in enumerate(pool.map(_one, [(mission, s) for s in seeds])):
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
