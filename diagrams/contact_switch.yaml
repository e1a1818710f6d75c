# Paper Fig. 4: contact switch of the right foot (docs/results.md#what-the-contact-switch-needed).
# Initial contacts: both feet + the right ball hand on a wall at the robot's right (point
# contact, normal +y). The right foot is disabled (its load ramps down at <= 60 N/s to
# the left foot and the right hand), lifted ~5 cm, lowered until it touches the ground
# (the foot admittance lifts it back slightly), and re-enabled.
# Open-loop counterpart (paper: without Controller and admittance):
#   seiko-drake run diagrams/contact_switch.yaml --no-controller \
#     --set "pipeline: {use_admittance: false}"
name: contact_switch
description: Right foot disabled, lifted 5 cm, lowered and re-enabled, right hand on a side wall.
duration_s: 36.0
station:
  props:
    # Measured from the station: at the default posture the right ball hand's centre is
    # at y = -0.372 (ball r = 5 cm), so its surface is at y = -0.422. The wall face at
    # y = -0.418 presses it 4 mm: ~10 N measured at the start, the Retargeting's initial
    # lambda_d of the hand. (Was -0.421, a 1 mm touch: the hand then read ~0 N until
    # t = 3 s while lambda_d asked 10 N, the feet carried the difference, and the
    # 30 N foot error released at the start of the transfer at up to 94 N/s; with
    # -0.419 / -0.417 the hand read 7 / 13 N.)
    - !SideWall {y_face: -0.418, height: 2.0, length: 1.0, x_center: 0.275}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot, right_hand]
  retargeting:
    # The feet's wrench-rate limit, lowered from the reference's 60 N/s so that the
    # MEASURED transfer stays within 60 N/s: the measured force follows lambda_d with
    # transients of +10..+30 N/s above its rate (the Kp loop catching up, the hand
    # sliding on the wall). Measured (smooth switching ramp, noise-free): lambda_d at
    # 60 N/s -> measured max 82 N/s; 50 -> 63 N/s; 45 -> 55 N/s (removal 9.7 s).
    foot_force_rate: 45.0
timeline:
  - !Contact {effector: right_foot, time_s: 3.0, enable: false}
  # The removal takes >= 420 N / 45 N/s = 9.3 s; measured (closed loop): the right foot
  # leaves the contact set at t = 12.7 s (metrics contact_switches), still carrying
  # ~50 N measured until it is lifted.
  - !Velocity {effector: right_foot, start_s: 14.0, end_s: 16.0, twist: [0, 0, 0, 0, 0, 0.025]}
  # Lower 5.2 cm: 2 mm below the start so that the sole touches the ground. Measured:
  # touchdown at t ~ 20.2 s peaks at 270 N (390 N when lowered 5 mm below), then the
  # foot admittance backs it off to ~20 N until the contact is re-enabled.
  - !Velocity {effector: right_foot, start_s: 18.0, end_s: 20.08, twist: [0, 0, 0, 0, 0, -0.025]}
  - !Contact {effector: right_foot, time_s: 23.0, enable: true}
