# diagrams/stairs_handrail.yaml with 20 cm steps (paper Sec. VI: the robot fell on 20 cm
# stairs when the arm torque limits were exceeded during a contact switch). The same
# sequence; each foot is lifted 28 cm at 0.1 m/s (8 cm above the next top) before it moves
# forward. Where it fails, with and without the Controller: docs/results.md#stairs-slope-and-handrail-issue-20.
#   seiko-drake run diagrams/stairs_20cm.yaml [--no-controller]
name: stairs_20cm
description: Two 20 cm steps climbed, right hand on a handrail, ending with both feet on top.
duration_s: 128.0
station:
  props:
    # The toes are at x = 0.10: the first riser 10 cm in front of them.
    - !Stairs {x_start: 0.20, step_height: 0.20, step_depth: 0.30, num_steps: 2, width: 1.0}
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
  # Each foot: released (time-based), then lift -> over the step -> down, each MoveTo
  # waiting for the previous one (after_previous_m), enabled when it is at its target
  # (2 cm) and pressing (30 N measured). The release takes ~9 s for ~420 N and ~18 s for
  # the whole weight at 45 N/s: the next foot's release is timed after that.
  # -- right foot onto step 1 (its centre at x = 0.35); released after the Retargeting's
  # 2 s start-up ramp (diagrams/slope_step.yaml)
  - !Contact {effector: right_foot, time_s: 3.0, enable: false}
  - !MoveTo {effector: right_foot, start_s: 3.0, offset: [0.0, 0.0, 0.28], max_speed: 0.1}
  - !MoveTo {effector: right_foot, start_s: 3.0, pose: [0.35, -0.085, 0.08], onto_surface: true,
             max_speed: 0.06, after_previous_m: 0.005}
  - !MoveTo {effector: right_foot, start_s: 3.0, pose: [0.35, -0.085, -0.003], onto_surface: true,
             max_speed: 0.02, after_previous_m: 0.005}
  - !Contact {effector: right_foot, time_s: 3.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 30.0}}
  # -- left foot onto step 1 (the right foot enabled at ~27 s)
  - !Contact {effector: left_foot, time_s: 30.0, enable: false}
  - !MoveTo {effector: left_foot, start_s: 30.0, offset: [0.0, 0.0, 0.28], max_speed: 0.1}
  - !MoveTo {effector: left_foot, start_s: 30.0, pose: [0.35, 0.085, 0.08], onto_surface: true,
             max_speed: 0.06, after_previous_m: 0.005}
  - !MoveTo {effector: left_foot, start_s: 30.0, pose: [0.35, 0.085, -0.003], onto_surface: true,
             max_speed: 0.02, after_previous_m: 0.005}
  - !Contact {effector: left_foot, time_s: 30.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 30.0}}
  # -- the hand 30 cm further along the rail (the left foot enabled at ~58 s)
  - !Contact {effector: right_hand, time_s: 61.0, enable: false}
  - !MoveTo {effector: right_hand, start_s: 61.0, offset: [0.0, 0.0, 0.03], max_speed: 0.05}
  - !MoveTo {effector: right_hand, start_s: 61.0, offset: [0.30, 0.0, 0.0], max_speed: 0.06,
             after_previous_m: 0.005}
  - !MoveTo {effector: right_hand, start_s: 61.0, offset: [0.0, 0.0, -0.035], max_speed: 0.02,
             after_previous_m: 0.005}
  - !Contact {effector: right_hand, time_s: 61.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 5.0}}
  # -- right foot onto step 2 (centre x = 0.65)
  - !Contact {effector: right_foot, time_s: 71.0, enable: false}
  - !MoveTo {effector: right_foot, start_s: 71.0, offset: [0.0, 0.0, 0.28], max_speed: 0.1}
  - !MoveTo {effector: right_foot, start_s: 71.0, pose: [0.65, -0.085, 0.08], onto_surface: true,
             max_speed: 0.06, after_previous_m: 0.005}
  - !MoveTo {effector: right_foot, start_s: 71.0, pose: [0.65, -0.085, -0.003], onto_surface: true,
             max_speed: 0.02, after_previous_m: 0.005}
  - !Contact {effector: right_foot, time_s: 71.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 30.0}}
  # -- left foot onto step 2
  - !Contact {effector: left_foot, time_s: 94.0, enable: false}
  - !MoveTo {effector: left_foot, start_s: 94.0, offset: [0.0, 0.0, 0.28], max_speed: 0.1}
  - !MoveTo {effector: left_foot, start_s: 94.0, pose: [0.65, 0.085, 0.08], onto_surface: true,
             max_speed: 0.06, after_previous_m: 0.005}
  - !MoveTo {effector: left_foot, start_s: 94.0, pose: [0.65, 0.085, -0.003], onto_surface: true,
             max_speed: 0.02, after_previous_m: 0.005}
  - !Contact {effector: left_foot, time_s: 94.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 30.0}}
