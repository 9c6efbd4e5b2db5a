# Thesis Table 5.4, position 2: stationary robot at (x, y) = (-2, 3), drone at (0, 0) at 6 m.
name: thesis_stationary_2
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: stationary
    start_ned_m: [-2.0, 3.0]
