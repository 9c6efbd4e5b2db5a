# Harder than the thesis: a straight line from (-12, 0) at 10 m/s (36 km/h).
name: hard_straight_10mps
pad: pads/thesis.yaml
fsm:
  # at 6 m the 10 m/s pad's motion blur (4 ms exposure) leaves 1-2 detections as it crosses the
  # footprint, too few for a velocity to chase; at 9 m it gives 11-14 (at 12 m the markers are
  # too small again: 1)
  search_altitude_m: 9.0
  # the robot drives 900 m in the simulation's 90 s, and the chase, from the first pass through a
  # pursuit climb and back down, lands 40-60 s in: 400-600 m out (at 400 m the geofence ended
  # 14 of 20 flights; docs/results.md)
  geofence_radius_m: 1000.0
  mission_timeout_s: 120.0
  # a pad lost on the first pass is chased from 15 m behind at about 1 m/s of closing speed: 15 s
  # of pursuit end before the vehicle is over it again
  search_pursuit_s: 25.0
  search:
    # the first pass's few fixes leave the pad's velocity ~0.3 m/s (1σ) unsure across its path:
    # 7 m to the side after 20 s, past the footprint at 15 m; sweep across the predicted track
    pursuit_sweep_period_s: 8.0
estimator:
  accel_horizon_s: 0.5  # coast through the blind chase (as hard_straight_7mps)
controller:
  # at this speed the vehicle leans ~27° into the model's drag and its camera looks behind it:
  # aim ahead of the pad by that, and hold back setpoint steps that would lean it out of view
  view_keeping: true
  # the lean into drag at 10 m/s (about 27°) is past the image's narrow half-angle (21°) but within
  # its wide one (35°): face across the path (25/40 against 20/40 facing along, p = 0.27; no
  # flight ran out of retries losing the pad low)
  yaw_wide_axis_along_path: true
  keep_in_view: true
  max_horizontal_speed_mps: 14.0  # the robot's speed plus room to close on it
sim:
  seed: 0
  timeout_s: 90.0
  uav:
    start_ned_m: [0.0, 0.0, -9.0]
    # A vehicle sized for the chase: with the default 5 m/s² and the model's drag of 0.5/s it
    # tops out at 10 m/s and cannot close on the robot; PX4's MPC_TILTMAX_AIR is 45°.
    max_tilt_deg: 45.0
    max_accel_horizontal_mps2: 9.0
  autopilot:
    # MPC_XY_VEL_MAX: PX4's default 12 m/s, with its velocity loop's shortfall against drag,
    # holds the vehicle under 9.5 m/s
    max_speed_mps: 16.0
  ugv:
    path: straight
    start_ned_m: [-12.0, 0.0]
    heading_deg: 0.0
    speed_mps: 10.0
