# Harder than the thesis: a figure-eight of 4 m loops at 1 m/s.
name: hard_figure8_1mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: figure8
    start_ned_m: [-2.0, -2.0]
    heading_deg: 45.0
    speed_mps: 1.0
    circle_radius_m: 4.0
