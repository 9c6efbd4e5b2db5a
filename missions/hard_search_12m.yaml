# Harder than the thesis: a stationary robot 12 m from the search point, out of the camera's
# view from there; the drone has to search for it.
name: hard_search_12m
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
  search_timeout_s: 60.0
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: stationary
    start_ned_m: [8.5, -8.5]
