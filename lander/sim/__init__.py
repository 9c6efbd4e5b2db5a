"""The lockstep simulator: vehicle dynamics, the ground robot, a rendering camera, noisy telemetry."""
