# Paper Fig. 6: far reach with an unmodelled load (docs/decisions.md#far-reach-command).
# Double support; the right (ball) hand is driven forward, an unmodelled 9 kg load is
# attached to it during the motion, and the Controller's torque-limit law (12) triggers
# at |tau_read|/tau_max = 0.6. The operator drives the hand until the law engages on
# arm_right_2 (measured: |tau|/tau_max crosses 0.6 at t = 12.6 s with the hand 0.39 m
# forward, the 2 Hz-filtered law tightens at t = 12.96 s), then holds it for 11 s.
# Why not further (measured): with 60 cm asked (4 cm/s for 15 s) the Retargeting, blind
# to the 9 kg, keeps leaning the model (its CoP bound, 4 cm, is active from t = 9 s) while
# the real CoP sits 2-5 cm further forward; the Controller compensates with offsets up to
# 0.26 rad on the legs, the law caps the arm at 0.65 then the hips, and the robot topples
# forward at t = 20.2 s (without torque limits it stays up, but the right hip reaches
# 100 % of its effort). Kp 0.2 / 2.0 fell at 9.2 / 8.05 s. With 40 cm asked: no fall,
# max ratio 0.62; 44 cm (this file): no fall, max ratio 0.644 (arm_right_2), hand 0.42 m.
# Without the Controller (--no-controller) the robot falls forward at t = 7.85 s.
name: far_reach
description: Right hand 44 cm forward, +9 kg unmodelled at t = 3 s, then held.
duration_s: 24.0
station:
  model_errors:
    hand_loads:
      # Attached 1 s into the motion (hand ~4 cm forward). Measured: attached at t = 6 s
      # (hand 15 cm forward, base already pitched 4.8 deg) the robot fell forward at
      # t = 7.75 s with and without the Controller.
      - {effector: right_hand, mass_kg: 9.0, time_s: 3.0}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot]
  controller:
    torque_trigger_ratio: 0.6
timeline:
  - !Velocity {effector: right_hand, start_s: 2.0, end_s: 13.0, twist: [0, 0, 0, 0.04, 0, 0]}
