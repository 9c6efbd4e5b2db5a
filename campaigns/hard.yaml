# The shipped missions harder than the thesis, 20 seeds each.
name: hard
description: The shipped hard missions (circle, figure-eight, gusty crosswind, stop-and-go, 3 and 5 m/s), 20 seeds each.
missions:
  - ../missions/hard_circle_2mps.yaml
  - ../missions/hard_figure8_1mps.yaml
  - ../missions/hard_gusty_wind_1mps.yaml
  - ../missions/hard_stop_and_go_2mps.yaml
  - ../missions/hard_straight_3mps.yaml
  - ../missions/hard_straight_5mps.yaml
seeds: 20
