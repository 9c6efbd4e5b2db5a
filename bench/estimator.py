"""The target estimator on the robot's true motion: the motion models side by side.

Singer with its acceleration decaying over 1.5 s is the default; the circle missions set 4 s, and
``hard_circle_3mps`` flies the turning model and ``hard_stop_and_go_brake_2mps`` a stationary model
with Singer.  The three-model IMM bank estimates well here and landed less in closed loop
(docs/results.md).

The same noisy, delayed, partly dropped fixes of each path go to both filters (sim/estimator_eval.py);
printed are the RMS and p95 horizontal position and velocity errors over seeds, per path type.

    .venv/bin/python bench/estimator.py [--seeds N]
"""

from __future__ import annotations

import sys

import numpy as np

from lander.config import EstimatorConfig, MotionModel, SimUgvConfig, UgvPath
from lander.sim.estimator_eval import track_errors

PATHS = {
    "stationary": SimUgvConfig(path=UgvPath.STATIONARY),
    "straight 1 m/s": SimUgvConfig(path=UgvPath.STRAIGHT, speed_mps=1.0),
    "straight 7 m/s": SimUgvConfig(path=UgvPath.STRAIGHT, speed_mps=7.0),
    "circle 2 m/s r 4 m": SimUgvConfig(path=UgvPath.CIRCLE, speed_mps=2.0, circle_radius_m=4.0),
    "circle 3 m/s r 5 m": SimUgvConfig(path=UgvPath.CIRCLE, speed_mps=3.0, circle_radius_m=5.0),
    "figure-eight 2 m/s": SimUgvConfig(path=UgvPath.FIGURE8, speed_mps=2.0, circle_radius_m=4.0),
    "stop-and-go 1.5 m/s²": SimUgvConfig(path=UgvPath.STOP_AND_GO, speed_mps=2.0, accel_mps2=1.5),
    "stop-and-go 3 m/s²": SimUgvConfig(path=UgvPath.STOP_AND_GO, speed_mps=2.0, accel_mps2=3.0),
}
FILTERS = {
    "singer 1.5 s": EstimatorConfig(models=[MotionModel.SINGER]),
    "singer 4 s": EstimatorConfig(models=[MotionModel.SINGER], accel_time_constant_s=4.0),
    "turning 4 s": EstimatorConfig(models=[MotionModel.TURNING], accel_time_constant_s=4.0),
    "imm cv+ca+singer": EstimatorConfig(
        models=[MotionModel.CONSTANT_VELOCITY, MotionModel.CONSTANT_ACCELERATION, MotionModel.SINGER]
    ),
    # hard_stop_and_go_brake_2mps's bank
    "imm stat+singer": EstimatorConfig(
        models=[MotionModel.STATIONARY, MotionModel.SINGER],
        stationary_drift_std_mps=0.05,
        model_sojourn_s=2.0,
    ),
}


def main() -> None:
    seeds = int(sys.argv[sys.argv.index("--seeds") + 1]) if "--seeds" in sys.argv else 5
    print(f"estimator on the robot's true motion, {seeds} seeds × 30 s, 30 Hz fixes, 10% dropped")
    print(f"{'path':22s} {'filter':16s} {'pos RMS':>8s} {'pos p95':>8s} {'vel RMS':>8s} {'vel p95':>8s}")
    for name, ugv in PATHS.items():
        for fname, cfg in FILTERS.items():
            runs = [track_errors(cfg, ugv, s) for s in range(seeds)]
            pos = np.sqrt(np.mean([r.rms_position_m**2 for r in runs]))
            vel = np.sqrt(np.mean([r.rms_velocity_mps**2 for r in runs]))
            p95p = np.mean([r.p95_position_m for r in runs])
            p95v = np.mean([r.p95_velocity_mps for r in runs])
            print(f"{name:22s} {fname:16s} {pos:8.3f} {p95p:8.3f} {vel:8.3f} {p95v:8.3f}")


if __name__ == "__main__":
    main()
