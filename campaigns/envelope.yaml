# Where does it stop landing?  Robot speed × path × frame drops × steady crosswind, 10 seeds a
# cell: 6 × 3 × 3 × 3 = 162 cells, 1620 runs (about 70 CPU-minutes; an hour on 2 cores, minutes
# on a Ray cluster).  The report's heat maps are success rate over speed × frame drops and
# speed × wind, other keys pooled.
#   lander campaign run campaigns/envelope.yaml --out runs/envelope [--executor ray --ray-address auto]
#   lander campaign report runs/envelope
name: envelope
description: Robot speed × path × frame drops × crosswind from the thesis's straight-line mission (start 5 m behind the search point), 10 seeds a cell.
missions:
  - ../missions/thesis_moving_1mps.yaml
seeds: 10
set:
  fsm.geofence_radius_m: 250.0     # a fast robot is chased far
  sim.timeout_s: 150.0
grid:
  sim.ugv.speed_mps: [0.0, 1.0, 2.0, 3.0, 5.0, 7.0]
  sim.ugv.path: [straight, circle, stop_and_go]
  sim.faults.frame_drop_prob: [0.0, 0.3, 0.6]
  sim.wind.mean_ned_mps: [[0.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 6.0, 0.0]]
