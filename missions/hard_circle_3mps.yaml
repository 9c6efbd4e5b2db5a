# Harder than the thesis: a circle of 5 m radius at 3 m/s (0.18 g of turn) passing near the drone.
name: hard_circle_3mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
# Lost in the turn, the pad is predicted driving round its circle (a linear prediction speeds it
# up along a tangent, and the pursuit followed it 60-80 m out): docs/results.md
estimator:
  coast_turning_after_s: 0.25
  # A robot that drives where it heads: its acceleration across the track keeps its size and turns
  # with it (Singer's decays and trails a 0.6 rad/s turn a quarter short and 13 degrees behind).
  # Velocity RMS on the robot's true motion 0.188 -> 0.126 m/s (bench/estimator.py); with it the
  # acceleration's feed-forward is 0.8 s, not 1.2 (the acceleration is no longer short): seeds
  # 0-79 landed 76/80 (0-19: 20/20); with Singer 18/20 and 15/20 on seeds 0-39 (docs/results.md)
  models: [turning]
  accel_time_constant_s: 4.0  # along the track the turning model decays as Singer's: as flown there
controller:
  accel_feedforward_s: 0.8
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
