# Paper Fig. 4 on the Unitree G1 (models/g1.yaml): feet + right hand on a side wall;
# the right foot is disabled (its load moves to the left foot and the hand), lifted 3 cm,
# lowered, and re-enabled. Wrenches from the joint torques. Acceptance: no fall, the
# MEASURED transfer rate <= 60 N/s (tests/test_g1_scenarios.py, on the true contact
# forces too).
name: g1_contact_switch
description: G1's right foot disabled, lifted 3 cm, lowered and re-enabled, right hand on a side wall.
duration_s: 22.0
station:
  robot_file: g1
  props:
    # At the default posture the right ball hand's centre is at y = -0.2475 (feet
    # midpoint at the origin; r = 2 cm, surface at -0.2675): the face at -0.2645 presses
    # it 3 mm.
    - !SideWall {y_face: -0.2645, height: 1.2, length: 0.6, x_center: 0.159}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot, right_hand]
  retargeting:       # G1 limits (diagrams/g1/stand.yaml, docs/robots.md#scenario-settings)
    cop_x: 0.04
    cop_y: 0.015
    foot_normal_min: 35.0
    foot_normal_max: 400.0
    hand_normal_min: 5.0
    hand_normal_max: 60.0
    foot_force_rate: 30.0
    foot_torque_rate: 1.2
    # The posture term (9c) pulls the joints back at w_p / ((w_p + 1000) dt) per second
    # (1000: joint_rate_weight): 4.95 /s (0.2 s) at the default 10, within one period of
    # G1's ~0.5 s sway. At the re-enable the CoM, 23 mm forward over the left sole in
    # single support, then came back at up to 38 mm/s in 0.5 s and the sway it excited
    # swung the reloaded foot +-30 N: 111 / 146 N/s measured (true, left / right; the
    # same 110 / 145 without the Controller). At 1 (0.5 /s, 2 s) the return is
    # quasi-static: 36 / 37 N/s, removal 42 / 50 N/s
    # (docs/decisions.md#g1-contact-switch-posture-weight).
    posture_weight: 1.0
timeline:
  - !Contact {effector: right_foot, time_s: 2.5, enable: false}
  - !Velocity {effector: right_foot, start_s: 10.0, end_s: 11.5, twist: [0, 0, 0, 0, 0, 0.02]}
  # 3.16 cm down: 1.6 mm below the start, so that the sole touches the ground.
  - !Velocity {effector: right_foot, start_s: 12.5, end_s: 14.08, twist: [0, 0, 0, 0, 0, -0.02]}
  - !Contact {effector: right_foot, time_s: 15.0, enable: true}
