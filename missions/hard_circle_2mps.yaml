# Harder than the thesis: a circle of 4 m radius at 2 m/s passing near the drone.
name: hard_circle_2mps
pad: pads/thesis.yaml
estimator:
  # the simulated autopilot's velocity error, observed from its position and corrected for: p95
  # 0.166 -> 0.091 m on 20 seeds (docs/results.md, 2026-12-17)
  autopilot_velocity_error:
    enabled: true
    natural_frequency_rad_s: 8.0
  # A circling robot's acceleration lasts: decaying over 1.5 s (the default) the estimate held it a
  # third short, and with the lead on where the pad will be the touchdown p95 was 0.156 m against
  # 0.083 at 4 s (seeds 0-39, 40/40 either way; docs/results.md, 2026-12-17)
  accel_time_constant_s: 4.0
fsm:
  search_altitude_m: 6.0
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: circle
    start_ned_m: [-2.0, -2.0]
    heading_deg: 45.0
    speed_mps: 2.0
    circle_radius_m: 4.0
