# The manoeuvring robot and the pad out of view (issue 14's scenarios), 20 seeds each.
name: manoeuvres
description: Robots that brake, turn and drive fast, and a pad out of view at the search point.
missions:
  - ../missions/hard_stop_and_go_2mps.yaml
  - ../missions/hard_stop_and_go_brake_2mps.yaml
  - ../missions/hard_straight_7mps.yaml
  - ../missions/hard_straight_10mps.yaml
  - ../missions/hard_circle_3mps.yaml
  - ../missions/hard_circle_2mps.yaml
  - ../missions/hard_search_12m.yaml
seeds: 20
