# Paper Fig. 6 on the Unitree G1 (models/g1.yaml): the right hand reaches 15 cm forward
# at 2 cm/s with an unmodelled 1 kg load attached at t = 3 s (3 % of G1's mass; Talos:
# 9 kg, 10 %, on 100 N m shoulders against G1's 25 N m), then holds. Trigger ratio 0.6.
# Acceptance: no fall (tests/test_g1_scenarios.py).
name: g1_far_reach
description: G1's right hand 15 cm forward, +1 kg unmodelled at t = 3 s, then held.
duration_s: 12.0
station:
  robot_file: g1
  model_errors:
    hand_loads:
      - {effector: right_hand, mass_kg: 1.0, time_s: 3.0}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot]
  controller:
    torque_trigger_ratio: 0.6
  retargeting:       # G1 limits (diagrams/g1/stand.yaml, docs/robots.md#scenario-settings)
    cop_x: 0.04
    cop_y: 0.015
    foot_normal_min: 35.0
    foot_normal_max: 400.0
    hand_normal_min: 5.0
    hand_normal_max: 60.0
    foot_force_rate: 30.0
    foot_torque_rate: 1.2
timeline:
  - !Velocity {effector: right_hand, start_s: 2.0, end_s: 9.5, twist: [0, 0, 0, 0.02, 0, 0]}
