# Paper Fig. 3: wall pushing, wrench-distribution tracking.
# Double support; the left hand moves forward to a wall, becomes a point contact (its
# fixed contact frame has its normal along -x world), then pushing mode ramps the
# desired normal force to 75 N at the 10 N/s limit, holds it, and ramps it back.
# Compare with the open-loop counterpart: seiko-drake run diagrams/wall_push.yaml
# --no-controller (paper: 5 trials with the Controller vs 5 without).
name: wall_push
description: Left hand pushes a wall in front up to 75 N (SEIKO Retargeting + Controller).
duration_s: 30.0
station:
  props:
    # Measured from the station: at the default posture the left ball hand's centre
    # (left_hand_frame, ball r = 2 cm) is 0.416 m in front of the feet midpoint, so its
    # surface is at x = 0.436; the wall face at x = 0.48 leaves a 4.4 cm gap.
    - !Wall {distance: 0.48, height: 2.0, width: 1.5}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot]
timeline:
  # After the 2 s start-up ramp of the Retargeting: 5 cm forward in 2 s (the gap + 6 mm).
  # Measured (closed loop): the ball touches at t ~ 3.9 s, the free hand's admittance
  # (10 N deadband) then backs it off to a light ~10 N touch before the contact is enabled.
  - !Velocity {effector: left_hand, start_s: 2.0, end_s: 4.0, twist: [0, 0, 0, 0.025, 0, 0]}
  - !Contact {effector: left_hand, time_s: 5.0, enable: true}
  # Ramp up to 75 N (rate = clamp((75 - lambda_d)/0.5 s, +-10 N/s); the push filter's
  # 10 N/s bang-bang sets the actual slope), hold, then back down to a 15 N touch.
  - !PushTo {effector: left_hand, start_s: 6.0, end_s: 20.0, target_n: 75.0}
  - !PushTo {effector: left_hand, start_s: 20.0, end_s: 28.0, target_n: 15.0}
