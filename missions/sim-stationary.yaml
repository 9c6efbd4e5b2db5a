# The built-in fake PX4 from the ground; the pad stands still 2 m north-east of the take-off point.
name: sim-stationary
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
sim:
  seed: 1
  uav:
    start_ned_m: [0.0, 0.0, 0.0]
  ugv:
    path: stationary
    start_ned_m: [2.0, 1.5]
