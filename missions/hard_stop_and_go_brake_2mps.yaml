# Harder than the thesis: stop-and-go at 2 m/s that brakes and starts at 3 m/s² (a robot that
# stops hard), from (-5, 0).
name: hard_stop_and_go_brake_2mps
pad: pads/thesis.yaml
fsm:
  search_altitude_m: 6.0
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
