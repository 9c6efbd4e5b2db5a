# Harder than the thesis: a circle of 5 m radius at 3 m/s (0.18 g of turn) passing near the drone.
name: hard_circle_3mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
# Lost in the turn, the pad is predicted driving round its circle (a linear prediction speeds it
# up along a tangent, and the pursuit followed it 60-80 m out): docs/results.md
estimator:
  coast_turning_after_s: 0.25
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: circle
    start_ned_m: [-2.5, -2.5]
    heading_deg: 45.0
    speed_mps: 3.0
    circle_radius_m: 5.0
