# Harder than the thesis: a straight line from (-12, 0) at 10 m/s (36 km/h).
name: hard_straight_10mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
  geofence_radius_m: 400.0  # at 10 m/s the chase covers ~200 m before touchdown
  mission_timeout_s: 120.0
controller:
  max_horizontal_speed_mps: 14.0  # the robot's speed plus room to close on it
sim:
  seed: 0
  timeout_s: 90.0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: straight
    start_ned_m: [-12.0, 0.0]
    heading_deg: 0.0
    speed_mps: 10.0
