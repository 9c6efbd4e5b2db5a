# Every shipped simulated mission, 20 seeds each: what `make campaign` runs.
name: shipped
description: Every shipped mission with a `sim:` scenario (the thesis experiments, the hard missions, the quick-start and the SITL missions with the fake autopilot built in), 20 seeds each.
missions:
  - ../missions/sim-stationary.yaml
  - ../missions/sim-moving-1ms.yaml
  - ../missions/thesis_stationary_1.yaml
  - ../missions/thesis_stationary_2.yaml
  - ../missions/thesis_stationary_3.yaml
  - ../missions/thesis_stationary_4.yaml
  - ../missions/thesis_stationary_5.yaml
  - ../missions/thesis_stationary_6.yaml
  - ../missions/thesis_stationary_7.yaml
  - ../missions/thesis_stationary_8.yaml
  - ../missions/thesis_stationary_9.yaml
  - ../missions/thesis_moving_1mps.yaml
  - ../missions/thesis_moving_2mps.yaml
  - ../missions/thesis_diagonal_1mps.yaml
  - ../missions/thesis_diagonal_2mps.yaml
  - ../missions/hard_circle_2mps.yaml
  - ../missions/hard_figure8_1mps.yaml
  - ../missions/hard_gusty_wind_1mps.yaml
  - ../missions/hard_stop_and_go_2mps.yaml
  - ../missions/hard_straight_3mps.yaml
  - ../missions/hard_straight_5mps.yaml
  - ../missions/px4-sitl-virtual-camera.yaml        # its scenario with the fake built in
  - ../missions/ardupilot-sitl-virtual-camera.yaml
seeds: 20
