# Paper abstract / Fig. 1 / video: stair climbing with a handrail. Two 10 cm steps, 30 cm
# deep; the right ball hand rests on a handrail (a point contact whose frame comes from the
# rail's top, normal +z, docs/decisions.md#contact-frames-from-surfaces). Each foot in turn:
# released (its load ramps to the other foot and the hand at <= 45 N/s), lifted 13 cm,
# moved forward over the step (!MoveTo onto_surface: 3 cm above its top, sole level),
# lowered 3 mm into it, and enabled once its measured normal force reaches 30 N. Between
# the steps the hand is released and put back on the rail 30 cm further forward.
# Ends with both feet on the second step (t = 106 s). docs/results.md#stairs.
#   seiko-drake run diagrams/stairs_handrail.yaml [--no-controller]
name: stairs_handrail
description: Two 10 cm steps climbed, right hand on a handrail, ending with both feet on top.
duration_s: 106.0
station:
  props:
    # The toes are at x = 0.10: the first riser 10 cm in front of them.
    - !Stairs {x_start: 0.20, step_height: 0.10, step_depth: 0.30, num_steps: 2, width: 1.0}
    # At the default posture the right ball hand's centre is at (0.275, -0.372, 0.996),
    # r = 5 cm: a 2 cm rail under it with its top at 0.950 presses it 4 mm (as the side
    # wall of contact_switch.yaml does).
    - !Handrail {y: -0.372, height: 0.930, x_center: 0.55, length: 1.6, radius: 0.02}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot, right_hand]
  retargeting:
    foot_force_rate: 45.0     # measured transfer <= 60 N/s (diagrams/contact_switch.yaml)
timeline:
  # -- right foot onto step 1 (its centre at x = 0.35, top z = 0.10); released after the
  # Retargeting's 2 s start-up ramp (diagrams/slope_step.yaml)
  - !Contact {effector: right_foot, time_s: 3, enable: false}
  - !MoveTo {effector: right_foot, start_s: 3, offset: [0.0, 0.0, 0.13], max_speed: 0.06}
  - !MoveTo {effector: right_foot, start_s: 16, pose: [0.35, -0.085, 0.03],
             onto_surface: true, max_speed: 0.06}
  - !MoveTo {effector: right_foot, start_s: 23, pose: [0.35, -0.085, -0.003],
             onto_surface: true, max_speed: 0.02}
  - !Contact {effector: right_foot, time_s: 23, enable: true, when: {normal_force_n: 30.0}}
  # -- left foot onto step 1
  - !Contact {effector: left_foot, time_s: 26, enable: false}
  - !MoveTo {effector: left_foot, start_s: 26, offset: [0.0, 0.0, 0.13], max_speed: 0.06}
  - !MoveTo {effector: left_foot, start_s: 39, pose: [0.35, 0.085, 0.03],
             onto_surface: true, max_speed: 0.06}
  - !MoveTo {effector: left_foot, start_s: 46, pose: [0.35, 0.085, -0.003],
             onto_surface: true, max_speed: 0.02}
  - !Contact {effector: left_foot, time_s: 46, enable: true, when: {normal_force_n: 30.0}}
  # -- the hand 30 cm further along the rail
  - !Contact {effector: right_hand, time_s: 49, enable: false}
  - !MoveTo {effector: right_hand, start_s: 49, offset: [0.0, 0.0, 0.03], max_speed: 0.05}
  - !MoveTo {effector: right_hand, start_s: 51, offset: [0.30, 0.0, 0.0], max_speed: 0.06}
  - !MoveTo {effector: right_hand, start_s: 57, offset: [0.0, 0.0, -0.035], max_speed: 0.02}
  - !Contact {effector: right_hand, time_s: 57, enable: true, when: {normal_force_n: 5.0}}
  # -- right foot onto step 2 (centre x = 0.65, top z = 0.20)
  - !Contact {effector: right_foot, time_s: 60, enable: false}
  - !MoveTo {effector: right_foot, start_s: 60, offset: [0.0, 0.0, 0.13], max_speed: 0.06}
  - !MoveTo {effector: right_foot, start_s: 73, pose: [0.65, -0.085, 0.03],
             onto_surface: true, max_speed: 0.06}
  - !MoveTo {effector: right_foot, start_s: 79.5, pose: [0.65, -0.085, -0.003],
             onto_surface: true, max_speed: 0.02}
  - !Contact {effector: right_foot, time_s: 79.5, enable: true, when: {normal_force_n: 30.0}}
  # -- left foot onto step 2
  - !Contact {effector: left_foot, time_s: 82, enable: false}
  - !MoveTo {effector: left_foot, start_s: 82, offset: [0.0, 0.0, 0.13], max_speed: 0.06}
  - !MoveTo {effector: left_foot, start_s: 95, pose: [0.65, 0.085, 0.03],
             onto_surface: true, max_speed: 0.06}
  - !MoveTo {effector: left_foot, start_s: 101, pose: [0.65, 0.085, -0.003],
             onto_surface: true, max_speed: 0.02}
  - !Contact {effector: left_foot, time_s: 101, enable: true, when: {normal_force_n: 30.0}}
