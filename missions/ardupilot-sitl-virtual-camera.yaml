# ArduCopter SITL (built-in quad physics) with lander's virtual robot and camera: docs/flying.md.
#   sim_vehicle.py -v ArduCopter --no-mavproxy   (in ArduPilot; or ../shared/sitl/ardupilot/run)
#   lander fly --config missions/ardupilot-sitl-virtual-camera.yaml
# Stock parameters: lander requests every message it needs.  ArduPilot flies (GUIDED); lander
# renders the camera from SITL's true state (SIM_STATE), and the
# pad lies on the ground (roof height 0) because SITL knows no robot to land on.  The geofence is
# wide: the robot drives on, and a 40 m fence aborted every moving mission that took a while.
name: ardupilot-sitl-virtual-camera
pad: pads/thesis.yaml
connection:
  url: tcpout://127.0.0.1:5760
  ready_timeout_s: 90.0
camera:
  source: sim
controller:
  max_horizontal_speed_mps: 5.0
  delegate:
    # AC_PrecLand acts on a target only 2 s after it first sees one (EKF_INIT_TIME_MS): fed while
    # lander still flies, its filter has settled when LAND takes over (docs/delegate.md)
    feed_before_hand_over_s: 2.5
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
