# seiko-reference §11.4 (paper Fig. 6): far reach with an unmodelled load.
# Double support; the right (ball) hand is driven forward further than the robot can
# reach, so the Retargeting stops it at its limits (balance, joint, torque); an
# unmodelled 9 kg load is attached to the right hand during the motion; the Controller's
# torque-limit law (12) triggers at |tau_read|/tau_max = 0.6.
name: far_reach
description: Right hand forward as far as possible, +9 kg unmodelled at t = 3 s.
duration_s: 22.0
station:
  model_errors:
    hand_loads:
      # Attached 1 s into the motion (hand ~4 cm forward). Measured: attached at t = 6 s
      # (hand 15 cm forward, base already pitched 4.8 deg) the robot fell forward at
      # t = 7.75 s with and without the Controller. Attached at t = 3 s: without the
      # Controller (--no-controller) it falls forward at t = 7.85 s; with it, it stays up
      # while the hand reaches 0.44 m forward (t = 14 s), the torque law (12) holding
      # arm_right_2 at ~0.65 of its effort, then topples forward at t ~ 20 s (open issue
      # of the physics tuning; a 48 cm request ending at t = 14 s stayed up to t = 16 s).
      - {effector: right_hand, mass_kg: 9.0, time_s: 3.0}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot]
  controller:
    torque_ratio: 0.6
timeline:
  # 4 cm/s forward for 15 s = 60 cm asked, more than the arm and balance allow (measured:
  # with 48 cm asked the desired hand still followed to the end).
  - !Velocity {effector: right_hand, start_s: 2.0, end_s: 17.0, twist: [0, 0, 0, 0.04, 0, 0]}
