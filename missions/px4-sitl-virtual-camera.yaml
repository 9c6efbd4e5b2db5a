# PX4's own SITL (SIH, headless) with lander's virtual robot and camera: see docs/flying.md.
#   make px4_sitl sihsim_quadx        (in PX4-Autopilot; or ../shared/sitl/px4, see docs/flying.md)
#   lander fly --config missions/px4-sitl-virtual-camera.yaml
# PX4 flies; lander renders the camera from PX4 SIH's true state (HIL_STATE_QUATERNION), and the
# pad lies on the ground (roof height 0) because SIH knows no robot to land on.  The geofence is
# wide: the robot drives on, and a 40 m fence aborted every moving mission that took a while.
name: px4-sitl-virtual-camera
pad: pads/thesis.yaml
connection:
  url: udpin://0.0.0.0:14540
  ready_timeout_s: 90.0
camera:
  source: sim
estimator:
  # SIH's EKF2 velocity is off while GPS holds its position: 0.3-0.5 m/s RMS at EKF2's defaults,
  # 0.13-0.21 since lander.sim.sitl boots it told SIH's IMU (docs/results.md, 2026-12-18);
  # observed from the two and corrected for; 3 rad/s, as flown there
  autopilot_velocity_error:
    enabled: true
    natural_frequency_rad_s: 3.0
controller:
  max_horizontal_speed_mps: 5.0
  delegate:
    # PX4's precision landing flies to its target through its auto-mode trajectory generator, at
    # MPC_XY_TRAJ_P m/s per metre (0.5: the vehicle flew 0.48-0.60) behind a jerk limit
    # (MPC_JERK_AUTO 4 m/s³): too slow for EKF2's velocity error on SIH, which swings 0.3 m/s
    # within seconds.  lander sets both for the flight and sets them back after; the lead is then
    # 1 / MPC_XY_TRAJ_P and the trim integrates away what it leaves (docs/delegate.md)
    autopilot_params:
      MPC_XY_TRAJ_P: 1.0
      MPC_JERK_AUTO: 8.0
    lead_s: 1.0
    trim_rate_per_s: 0.5
fsm:
  search_altitude_m: 6.0
  geofence_radius_m: 150.0
  geofence_max_altitude_m: 15.0
  battery_abort_fraction: 0.2
  mission_timeout_s: 180.0
  search_timeout_s: 60.0
  abort_action: land
sim:
  vehicle: external
  ugv:
    path: straight
    start_ned_m: [-4.0, 0.0]
    speed_mps: 0.5
    start_delay_s: 10.0
    roof_height_m: 0.0
