# Harder than the thesis: straight line from (-8, 0) at 5 m/s.
name: hard_straight_5mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
  geofence_radius_m: 150.0  # at 5 m/s the chase covers ~80 m before touchdown
# As the 7 m/s mission: the robot crosses the footprint quickly and the vehicle leans into the
# chase, so coast at the velocity reached, aim ahead by the lean and keep the pad in view.
# Seeds 0-59: 51/60 landed without (search time-outs after the robot passed), 59/60 with;
# touchdown p95 about 0.10 -> 0.06 m, time p50 10.6 -> 12.4 s (docs/results.md, 2026-12-18)
estimator:
  accel_horizon_s: 0.5
controller:
  view_keeping: true
  keep_in_view: true
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: straight
    start_ned_m: [-8.0, 0.0]
    heading_deg: 0.0
    speed_mps: 5.0
