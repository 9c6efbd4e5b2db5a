# PX4 SITL on its API link, with a real camera (or a recorded video standing in for it).
name: px4-sitl
pad: pads/thesis.yaml
connection:
  url: udpin://0.0.0.0:14540
  ready_timeout_s: 90.0
camera:
  source: recordings/downward.mp4   # a video file plays at its own rate; or 0 / /dev/video0
controller:
  max_horizontal_speed_mps: 5.0
fsm:
  geofence_radius_m: 40.0
  geofence_max_altitude_m: 15.0
  battery_abort_fraction: 0.2
  mission_timeout_s: 180.0
  abort_action: land
