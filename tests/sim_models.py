"""Simulated-world settings that tests pin, so that what they measure does not move when a default
is recalibrated."""

from __future__ import annotations

from lander.config import MissionConfig

# The simulated estimator's velocity error as fitted on PX4 SIH's EKF2 at its defaults, before
# lander.sim.sitl told EKF2 SIH's IMU (0.2 m/s per axis; docs/results.md): the tests written
# against an error that size, or against a flight it shaped, keep it.
UNTUNED_EKF: dict[str, float] = {
    "velocity_bias_std_mps": 0.2,
    "velocity_bias_time_constant_s": 2.0,
    "velocity_bias_in_position": 0.41,
    "position_correction_time_constant_s": 1.8,
}


def with_untuned_ekf(mission: MissionConfig) -> MissionConfig:
    """``mission`` with the simulated autopilot's estimator erring as SIH's untuned EKF2 did."""
    assert mission.sim is not None, "only a simulated mission has a simulated estimator"
    telemetry = mission.sim.telemetry.model_copy(update=UNTUNED_EKF)
    return mission.model_copy(update={"sim": mission.sim.model_copy(update={"telemetry": telemetry})})
