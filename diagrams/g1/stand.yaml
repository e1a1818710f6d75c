# Unitree G1 (models/g1.yaml) standing at its default posture under SEIKO (Retargeting +
# Controller), its contact wrenches estimated from the joint torques (no F/T sensors).
# Retargeting limits scaled to G1 (docs/robots.md#scenario-settings): weight 327 N
# (Talos 886 N), sole 0.18 x 0.065 m (Talos 0.20 x 0.13).
name: g1_stand
description: G1 stands under SEIKO, wrenches from the joint torques.
duration_s: 3.0
station:
  robot_file: g1               # the packaged models/g1.yaml
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot]
  retargeting:
    cop_x: 0.04
    cop_y: 0.015
    foot_normal_min: 35.0
    foot_normal_max: 400.0
    hand_normal_min: 5.0
    hand_normal_max: 60.0
    foot_force_rate: 30.0
    foot_torque_rate: 1.2
