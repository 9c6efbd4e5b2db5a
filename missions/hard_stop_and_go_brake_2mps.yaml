# Harder than the thesis: stop-and-go at 2 m/s that brakes and starts at 3 m/s² (a robot that
# stops hard: 3 s driving, 3 s standing), from (-5, 0).
#
# Landed in its stops. Each brake and each start at 3 m/s² swings the pad out of the camera's
# view and leaves the vehicle 0.3–0.5 m off for a second, so a landing that overlaps one fails.
# What fits into a 2.3 s stop (docs/results.md):
# - a stationary model in the estimator, so the bank says "it stands" about 0.5 s after the
#   stop, where a moving model's speed takes 1.5–2.4 s to decay. Its probability is only clear
#   with the autopilot's velocity error taken out of the pad's frame: without that, a standing
#   pad seems to drift at 0.1–0.4 m/s;
# - a quick descent while it stands (3 m/s: without it 6/60 landed).
# The final descent is the default one: quicker (commit at 2 m/s, 5 m/s², contact at 0.8 m/s)
# landed no more (55/60 both).
name: hard_stop_and_go_brake_2mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
estimator:
  models: [stationary, singer]
  stationary_drift_std_mps: 0.05  # the velocity error the observer leaves in the pad's frame
  model_sojourn_s: 2.0  # it changes what it does every 3 s
  autopilot_velocity_error:
    enabled: true
    source: gnss
controller:
  # while the pad stands (stationary model from 0.8, until it falls below 0.5), descend at
  # 3 m/s down to the commit height
  standing_descent_speed_mps: 3.0
  max_descent_speed_mps: 3.0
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
    accel_mps2: 3.0
