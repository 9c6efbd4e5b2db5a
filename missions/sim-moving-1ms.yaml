# The embedded default (`make fly`): the built-in fake PX4 takes off from the ground, the robot
# drives north at 1 m/s from (-5, 0) after the drone is up; lander searches, tracks and lands.
name: sim-moving-1ms
pad: pads/thesis.yaml
recording:
  enabled: true
fsm:
  search_altitude_m: 6.0
sim:
  seed: 0
  uav:
    start_ned_m: [0.0, 0.0, 0.0]
  ugv:
    path: straight
    start_ned_m: [-5.0, 0.0]
    heading_deg: 0.0
    speed_mps: 1.0
    start_delay_s: 8.0
