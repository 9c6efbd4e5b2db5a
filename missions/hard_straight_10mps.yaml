# Harder than the thesis: a straight line from (-12, 0) at 10 m/s (36 km/h).
name: hard_straight_10mps
pad: pads/thesis.yaml
fsm:
  # at 6 m the 10 m/s pad's motion blur (4 ms exposure) leaves 1-2 detections as it crosses the
  # footprint, too few for a velocity to chase; at 9 m it gives 11-14 (at 12 m the markers are
  # too small again: 1)
  search_altitude_m: 9.0
  geofence_radius_m: 400.0  # at 10 m/s the chase covers ~200 m before touchdown
  mission_timeout_s: 120.0
estimator:
  accel_horizon_s: 0.5  # coast through the blind chase (as hard_straight_7mps)
controller:
  # at this speed the vehicle leans ~20° into the drag and its camera looks 2 m behind it:
  # aim ahead of the pad by that, and hold back setpoint steps that would lean it out of view
  view_keeping: true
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
