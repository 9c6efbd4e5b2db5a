# Harder than the thesis: a circle of 4 m radius at 2 m/s passing near the drone.
name: hard_circle_2mps
pad: pads/thesis.yaml
estimator:
  # the simulated autopilot's velocity error, observed from its position and corrected for: p95
  # 0.166 -> 0.091 m on 20 seeds (docs/results.md, 2026-12-17)
  autopilot_velocity_error:
    enabled: true
    natural_frequency_rad_s: 8.0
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
