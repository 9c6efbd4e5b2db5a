# PX4's own precision landing on a parked robot, navigating on the pad: px4-sitl-virtual-camera in
# delegate mode, with the camera's position given to EKF2 and GNSS position fusion off for the
# descent (docs/delegate.md, "Navigating on the pad"; measured in docs/results.md, 2026-12-24).
# PX4 must boot with sim.sitl_boot_params (lander.sim.sitl, make sitl-test and bench/ do; by hand:
# `param set` them and reboot), then: lander fly --config missions/px4-sitl-delegate-parked.yaml
# For a pad that never moves: over a moving robot the position aid would carry EKF2's estimate
# along with it (position_aid: standing, with the stationary model, stops it when the robot moves).
name: px4-sitl-delegate-parked
pad: pads/thesis.yaml
connection:
  url: udpin://0.0.0.0:14540
  ready_timeout_s: 90.0
camera:
  source: sim
estimator:
  # EKF2's velocity error on SIH, observed from its position and velocity and led by (lead_s);
  # with the pad as its reference EKF2's position follows the camera, which is what it is read from
  autopilot_velocity_error:
    enabled: true
    natural_frequency_rad_s: 3.0
controller:
  mode: delegate
  max_horizontal_speed_mps: 5.0
  delegate:
    # the vehicle's place over the pad from each fix, as external vision position (ODOMETRY,
    # LOCAL_NED) from the hand-over down; once 0.7 s of it has gone out, EKF2_GPS_CTRL loses its
    # position bit and EKF2 navigates on the camera; set back when the flight ends
    position_aid: always
    pad_reference_after_s: 0.7
    # PX4's approach through its trajectory generator at its quickest, a position loop at 1.8/s
    # (the lead is 1 / MPC_XY_P), its last metre at 0.7 m/s (the camera loses the pad 0.3-0.5 m
    # up: less of the descent blind); EKF2 told the aid's age and noise, and its output held close
    # to its delayed state.  lander sets them before take-off and sets them back after
    autopilot_params:
      MPC_XY_TRAJ_P: 1.0
      MPC_JERK_AUTO: 8.0
      MPC_XY_P: 1.8
      MPC_LAND_CRWL: 0.7
      EKF2_EV_CTRL: 1
      EKF2_EV_DELAY: 60.0
      EKF2_EVP_NOISE: 0.02
      EKF2_TAU_VEL: 0.1
      EKF2_TAU_POS: 0.1
    lead_s: 0.55
    trim_rate_per_s: 0.0
fsm:
  search_altitude_m: 6.0
  geofence_radius_m: 150.0
  geofence_max_altitude_m: 15.0
  battery_abort_fraction: 0.2
  mission_timeout_s: 90.0
  search_timeout_s: 60.0
  abort_action: land
sim:
  vehicle: external
  # read only at boot: EKF2's fusion horizon down from 200 ms to 70 (SIH's sensors have no delay,
  # and no airspeed sensor: its 100 ms would hold the horizon there), so its output predicts
  # 48 ms ahead on SIH's noisy IMU instead of 152 (measured in the ulogs)
  sitl_boot_params:
    EKF2_DELAY_MAX: 70
    EKF2_ASP_DELAY: 0
  ugv:
    path: stationary
    start_ned_m: [2.0, 1.0]
    roof_height_m: 0.0
