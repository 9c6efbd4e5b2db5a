# Where does it stop landing?  Robot speed × path × frame drops × steady crosswind, 20 seeds a
# cell: 6 × 3 × 3 × 3 = 162 cells, 3240 runs (a few CPU-hours: the high speeds fly until their
# timeout; minutes on a Ray cluster).  Runs go seed-major: stopped early, every cell has about
# as many seeds as the others, and running it again resumes.  The report's heat maps are
# success rate over speed × frame drops and speed × wind, the other keys pooled.
#   lander campaign run campaigns/envelope.yaml --out runs/envelope [--executor ray --ray-address auto]
#   lander campaign report runs/envelope
name: envelope
description: >-
  Robot speed × path × frame drops × steady crosswind, from the thesis's straight-line mission
  (robot starting 5 m behind the search point; the circle from hard_circle_2mps), 20 seeds a cell.
missions:
  - ../missions/thesis_moving_1mps.yaml
seeds: 20
set:
  fsm.geofence_radius_m: 250.0     # a fast robot is chased far
  sim.timeout_s: 120.0
cases:
  - {name: straight, set: {sim.ugv.path: straight}}
  - name: circle                   # radius 4 m about a centre 2.8 m from the search point
    set: {sim.ugv.path: circle, sim.ugv.start_ned_m: [-2.0, -2.0], sim.ugv.heading_deg: 45.0, sim.ugv.circle_radius_m: 4.0}
  - {name: stop_and_go, set: {sim.ugv.path: stop_and_go, sim.ugv.stop_go_period_s: 6.0}}
grid:
  sim.ugv.speed_mps: [0.5, 1.0, 2.0, 3.0, 5.0, 7.0]
  sim.faults.frame_drop_prob: [0.0, 0.3, 0.6]
  sim.wind.mean_ned_mps: [[0.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 6.0, 0.0]]
