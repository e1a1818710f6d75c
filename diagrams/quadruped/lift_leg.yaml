# Go1 (models/go1.yaml) on three legs: the front-right foot is disabled (its load moves to
# the other three feet at the Retargeting's foot_force_rate, the CoM shifted over their
# support triangle), lifted 5 cm, held 5 s, lowered and re-enabled. Forces from the joint
# torques. Acceptance (tests/test_quadruped_scenarios.py): no fall, the measured transfer
# rate <= 60 N/s, the foot back within 1 cm of its start.
name: quadruped_lift_leg
description: Go1 lifts its front-right foot 5 cm on three legs, holds it 5 s, puts it back.
duration_s: 14.0
station:
  robot_file: go1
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
  # a foot in contact ignores motion commands, so the lift starts after it.
  - !Contact {effector: front_right_foot, time_s: 1.0, enable: false}
  - !Velocity {effector: front_right_foot, start_s: 4.0, end_s: 5.0, twist: [0, 0, 0, 0, 0, 0.05]}
  # 5 cm down: back to the start (the free foot's estimated force backs it off the
  # ground through its admittance if it touches early).
  - !Velocity {effector: front_right_foot, start_s: 10.0, end_s: 11.0, twist: [0, 0, 0, 0, 0, -0.05]}
  - !Contact {effector: front_right_foot, time_s: 11.5, enable: true}
