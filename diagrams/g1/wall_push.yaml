# Paper Fig. 3 on the Unitree G1 (models/g1.yaml): double support; the left hand moves to
# a wall in front, becomes a point contact (normal -x world) and pushing mode ramps the
# desired normal force to 40 N (12 % of G1's 327 N weight; Talos: 75 N, 8.5 %), holds
# it, and ramps it back. Every wrench comes from the joint torques (no F/T sensors);
# the acceptance is measured on the simulator's true contact force
# (tests/test_g1_scenarios.py). Open-loop counterpart: --no-controller.
name: g1_wall_push
description: G1's left hand pushes a wall in front up to 40 N, wrenches from joint torques.
duration_s: 17.0
station:
  robot_file: g1
  props:
    # At the default posture the left ball hand's centre (left_hand_point, r = 2 cm) is
    # 0.159 m in front of the feet midpoint, its surface at x = 0.179: the wall face at
    # x = 0.22 leaves a 4.1 cm gap.
    - !Wall {distance: 0.22, height: 1.2, width: 1.0}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot]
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
  # 4.2 cm in 2 s (the gap + 1 mm): a free hand reads no wrench (it is not estimated),
  # so its admittance cannot back it off a deeper touch.
  - !Velocity {effector: left_hand, start_s: 2.0, end_s: 4.0, twist: [0, 0, 0, 0.021, 0, 0]}
  - !Contact {effector: left_hand, time_s: 4.5, enable: true}
  - !PushTo {effector: left_hand, start_s: 5.0, end_s: 13.0, target_n: 40.0}
  - !PushTo {effector: left_hand, start_s: 13.0, end_s: 17.0, target_n: 5.0}
