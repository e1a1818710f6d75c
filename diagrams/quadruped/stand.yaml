# Unitree Go1 (models/go1.yaml) standing on its four point feet under SEIKO (Retargeting +
# Controller), its contact forces estimated from the joint torques (no F/T sensors).
# Retargeting limits scaled to Go1 (docs/robots.md#go1-scenario-settings): weight 128.5 N
# (32 N a foot), no CoP box (point feet).
name: quadruped_stand
description: Go1 stands on four point feet under SEIKO, forces from the joint torques.
duration_s: 3.0
station:
  robot_file: go1
pipeline:
  enabled: true
  initial_contacts: [front_left_foot, front_right_foot, rear_left_foot, rear_right_foot]
  retargeting:
    foot_normal_min: 10.0
    foot_normal_max: 120.0
    hand_normal_min: 2.0
    hand_normal_max: 30.0
    foot_force_rate: 20.0
