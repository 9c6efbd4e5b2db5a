# Harder than the thesis: a straight line from (-10, 0) at 7 m/s.
name: hard_straight_7mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
  geofence_radius_m: 300.0  # at 7 m/s the chase covers ~150 m before touchdown
  mission_timeout_s: 120.0
estimator:
  # the pad crosses the footprint in under half a second, and the chase that follows runs blind for
  # seconds: coast at the velocity reached instead of carrying the acceleration the last fixes, at
  # the image's edge, suggest (18/20 landed without, 19/20 with; docs/results.md)
  accel_horizon_s: 0.5
controller:
  # at this speed the vehicle leans ~20° into the drag and its camera looks 2 m behind it:
  # aim ahead of the pad by that, and hold back setpoint steps that would lean it out of view
  view_keeping: true
  keep_in_view: true
  max_horizontal_speed_mps: 12.0  # the robot's speed plus room to close on it
sim:
  seed: 0
  timeout_s: 90.0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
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
    start_ned_m: [-10.0, 0.0]
    heading_deg: 0.0
    speed_mps: 7.0
