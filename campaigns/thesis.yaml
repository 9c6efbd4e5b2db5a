# The thesis's experiments (5.1-5.3): nine stationary placements, straight and diagonal at 1 and
# 2 m/s, each as shipped in missions/, 20 seeds each.
#   lander campaign run campaigns/thesis.yaml --out runs/thesis
name: thesis
description: The thesis experiments (stationary 1-9, straight and diagonal at 1 and 2 m/s), 20 seeds each.
missions:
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
seeds: 20
