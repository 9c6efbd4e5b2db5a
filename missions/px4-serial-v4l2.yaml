# A real PX4 multicopter over its USB/telemetry serial port, with a USB (V4L2) downward camera.
# First flights: keep a pilot on the sticks with a mode switch to Position — lander stops
# commanding the instant the mode leaves Offboard and never takes control back in that flight.
name: px4-serial-v4l2
pad: pads/thesis.yaml
connection:
  url: serial:///dev/ttyACM0:921600
  ready_timeout_s: 90.0
  link_timeout_s: 1.0
camera:
  source: /dev/video0
  frame_rate_hz: 30.0
  # Replace with your calibration (OpenCV YAML or ROS camera_info):
  #   calibration_file: calib/downward_848x480.yaml
  intrinsics: {width_px: 848, height_px: 480, fx_px: 615.0, fy_px: 615.0, cx_px: 424.0, cy_px: 240.0}
  mount:
    position_frd_m: [0.07, 0.0, 0.0]
controller:
  max_horizontal_speed_mps: 3.0   # first flights: slow
  max_climb_speed_mps: 1.0
  max_descent_speed_mps: 1.2
fsm:
  search_altitude_m: 5.0
  geofence_radius_m: 25.0
  geofence_max_altitude_m: 10.0
  battery_abort_fraction: 0.30
  mission_timeout_s: 120.0
  search_timeout_s: 45.0
  abort_action: land
recording:
  enabled: true
  directory: runs
