# Harder than the thesis: straight line from (-8, 0) at 5 m/s.
name: hard_straight_5mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
  geofence_radius_m: 150.0  # at 5 m/s the chase covers ~80 m before touchdown
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: straight
    start_ned_m: [-8.0, 0.0]
    heading_deg: 0.0
    speed_mps: 5.0
