# Thesis 5.3: robot on a 45° diagonal from (-4, -4) at 1 m/s.
name: thesis_diagonal_1mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: straight
    start_ned_m: [-4.0, -4.0]
    heading_deg: 45.0
    speed_mps: 1.0
