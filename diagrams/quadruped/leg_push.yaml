# Go1 (models/go1.yaml): a leg used as an arm. The front-left foot is disabled (the other
# three carry the robot), lifted 4 cm, moved to a wall in front, and its wall contact
# (front_left_wall: the same ball, normal -x world) is enabled; pushing mode ramps the
# desired normal force to 10 N (7.8 % of Go1's 128.5 N weight; Talos 75 N, 8.5 %; the
# issue's 20 N for the 52 kg ANYmal would be 5 N), holds it and ramps it back. Forces from
# the joint torques; acceptance on the simulator's true contact force
# (tests/test_quadruped_scenarios.py). Open-loop counterpart: --no-controller.
name: quadruped_leg_push
description: Go1's front-left foot pushes a wall in front up to 10 N, on three legs.
duration_s: 12.0
station:
  robot_file: go1
  props:
    # The front-left ball (r = 2 cm) is centred 0.1881 m in front of the feet's
    # midpoint, its front at x = 0.2081: the wall face at x = 0.24 leaves 3.2 cm.
    - !Wall {distance: 0.24, height: 0.6, width: 1.0}
pipeline:
  enabled: true
  initial_contacts: [front_left_foot, front_right_foot, rear_left_foot, rear_right_foot]
  retargeting:       # Go1 limits (diagrams/quadruped/stand.yaml)
    foot_normal_min: 10.0
    foot_normal_max: 120.0
    hand_normal_min: 2.0
    hand_normal_max: 30.0
    foot_force_rate: 20.0
timeline:
  # The removal starts when the start-up ramp ends (t = 2 s) and takes ~1.6 s at 20 N/s;
  # a foot in contact ignores motion commands, so they start after it.
  - !Contact {effector: front_left_foot, time_s: 0.5, enable: false}
  # The foot's two effectors (one ball) get the same commands: 4 cm up, then 3.3 cm
  # forward (the gap + 1 mm).
  - !Velocity {effector: front_left_foot, start_s: 4.0, end_s: 5.0, twist: [0, 0, 0, 0, 0, 0.04]}
  - !Velocity {effector: front_left_wall, start_s: 4.0, end_s: 5.0, twist: [0, 0, 0, 0, 0, 0.04]}
  - !Velocity {effector: front_left_foot, start_s: 5.0, end_s: 6.0, twist: [0, 0, 0, 0.033, 0, 0]}
  - !Velocity {effector: front_left_wall, start_s: 5.0, end_s: 6.0, twist: [0, 0, 0, 0.033, 0, 0]}
  - !Contact {effector: front_left_wall, time_s: 6.5, enable: true}
  - !PushTo {effector: front_left_wall, start_s: 7.0, end_s: 11.5, target_n: 10.0}
  - !PushTo {effector: front_left_wall, start_s: 11.5, end_s: 12.0, target_n: 2.0}
