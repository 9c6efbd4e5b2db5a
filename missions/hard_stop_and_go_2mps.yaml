# Harder than the thesis: stop-and-go (3 s moving at 2 m/s, 3 s stopped) from (-5, 0).
name: hard_stop_and_go_2mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
# A robot that brakes and starts: the estimate must follow a change of acceleration within the
# 0.3 s of a brake the camera still sees (jerk 1.5 -> 5 m/s³), and then needs a shorter lead
# (1.2 -> 0.8 s): 12/20 -> 20/20 on seeds 0-19, 14/40 -> 34/40 on seeds 20-59 (docs/results.md)
estimator:
  process_jerk_std_mps3: 5.0
  # the simulated EKF's velocity error read against the receiver's velocity and flown out:
  # 18/20 -> 19/20 on seeds 0-19, p95 0.173 -> 0.130 m (docs/results.md)
  autopilot_velocity_error:
    enabled: true
    source: gnss
controller:
  accel_feedforward_s: 0.8
  # the slower descent of before: the quicker default (1.5 / 1.2 m/s) landed 17/20 here, against
  # 19/20 (docs/results.md)
  descent_speed_far_mps: 0.8
  descent_speed_near_mps: 1.1
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, -6.0]
  ugv:
    path: stop_and_go
    start_ned_m: [-5.0, 0.0]
    heading_deg: 0.0
    speed_mps: 2.0
    stop_go_period_s: 6.0
