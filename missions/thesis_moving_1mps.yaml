# Thesis 5.2.4/5.3: robot on a straight line from (-5, 0) at 1 m/s.
name: thesis_moving_1mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: straight
    start_ned_m: [-5.0, 0.0]
    heading_deg: 0.0
    speed_mps: 1.0
