# Harder than the thesis: robot at 1 m/s in a 3 m/s crosswind gusting 1.5 m/s.
name: hard_gusty_wind_1mps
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
  wind:
    mean_ned_mps: [0.0, 3.0, 0.0]
    gust_mps: 1.5
