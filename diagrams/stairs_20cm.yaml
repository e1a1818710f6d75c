# diagrams/stairs_handrail.yaml with 20 cm steps (paper Sec. VI: the robot fell on 20 cm
# stairs when the arm torque limits were exceeded during a contact switch). The same
# sequence; each foot is lifted 28 cm (8 cm above the next top) before it moves forward,
# and the free left hand is moved 20 cm up with the body. What it does, with and without
# the Controller:
# docs/results.md#stairs-slope-and-handrail-issue-20.
#   seiko-drake run diagrams/stairs_20cm.yaml [--no-controller]
name: stairs_20cm
description: Two 20 cm steps climbed, right hand on a handrail, ending with both feet on top.
duration_s: 200.0
station:
  props:
    # The toes are at x = 0.10: the first riser 10 cm in front of them.
    - !Stairs {x_start: 0.20, step_height: 0.20, step_depth: 0.30, num_steps: 2, width: 1.0}
    # At the default posture the right ball hand's centre is at (0.275, -0.372, 0.996),
    # r = 5 cm: a 2 cm rail under it with its top at 0.950 presses it 4 mm (as the side
    # wall of contact_switch.yaml does); level, as in stairs_handrail.yaml.
    - !Handrail {y: -0.372, height: 0.930, x_center: 0.55, length: 1.6, radius: 0.02}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot, right_hand]
  retargeting:
    # 45 N/s: the measured transfer reached 110 / 193 N/s (lagging lambda_d, then
    # catching up); docs/decisions.md#stairs-sequencing.
    foot_force_rate: 30.0
    # Without it the planned pelvis pitched back 18-21 deg and the robot fell backwards
    # at 50.95 s (docs/decisions.md#base-tilt-task).
    base_tilt_weight: 100.0
    # Without it each removal (the hand off the rail, a foot lifted) let the posture
    # cost pull the freed joints to the reset posture within ~0.5 s: +-190 N on the
    # feet at the hand's release, the stance leg straightened and the base raised 10 cm
    # in 2.5 s at the left foot's lift on step 2 (docs/decisions.md#posture-return).
    posture_return_rate: 0.05
    # Every axis of a switched contact ramps smoothly, not only its normal force
    # (docs/decisions.md#smooth-ramp-on-every-axis).
    switch_all_axes: true
timeline:
  # Each effector's conditional !Contact events fire in file order (each waits for the
  # previous one), and a when.near_target_m counts only a !MoveTo latched since then
  # (docs/scenarios.md#state-sequenced-contact-when). A MoveTo latches when its effector
  # is free (and, with after_previous_m, its previous MoveTo is done); the step-2 moves
  # have start_s after the step-1 enables (measured ~31 s and ~75 s) so that they cannot
  # latch while the foot waits to be enabled on step 1.
  # -- right foot onto step 1 (its centre at x = 0.35), after the 2 s start-up ramp
  - !Contact {effector: right_foot, time_s: 3.0, enable: false}
  - !MoveTo {effector: right_foot, start_s: 3.0, offset: [0.0, 0.0, 0.28], max_speed: 0.06}
  - !MoveTo {effector: right_foot, start_s: 3.0, pose: [0.35, -0.085, 0.08], onto_surface: true,
             max_speed: 0.06, after_previous_m: 0.005}
  - !MoveTo {effector: right_foot, start_s: 3.0, pose: [0.35, -0.085, -0.003], onto_surface: true,
             max_speed: 0.02, after_previous_m: 0.005}
  - !Contact {effector: right_foot, time_s: 3.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 15.0}}
  # -- left foot onto step 1, released once the right foot is there carrying 150 N
  - !Contact {effector: left_foot, time_s: 3.0, enable: false,
              when: {of: right_foot, near_target_m: 0.02, normal_force_n: 150.0}}
  - !MoveTo {effector: left_foot, start_s: 3.0, offset: [0.0, 0.0, 0.28], max_speed: 0.06}
  - !MoveTo {effector: left_foot, start_s: 3.0, pose: [0.35, 0.085, 0.08], onto_surface: true,
             max_speed: 0.06, after_previous_m: 0.005}
  - !MoveTo {effector: left_foot, start_s: 3.0, pose: [0.35, 0.085, -0.003], onto_surface: true,
             max_speed: 0.02, after_previous_m: 0.005}
  - !Contact {effector: left_foot, time_s: 3.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 15.0}}
  # -- the hand 30 cm further along the rail, once the left foot carries 250 N
  - !Contact {effector: right_hand, time_s: 3.0, enable: false,
              when: {of: left_foot, near_target_m: 0.02, normal_force_n: 250.0}}
  - !MoveTo {effector: right_hand, start_s: 3.0, offset: [0.0, 0.0, 0.03], max_speed: 0.05}
  - !MoveTo {effector: right_hand, start_s: 3.0, offset: [0.30, 0.0, 0.0], max_speed: 0.06,
             after_previous_m: 0.005}
  - !MoveTo {effector: right_hand, start_s: 3.0, offset: [0.0, 0.0, -0.035], max_speed: 0.02,
             after_previous_m: 0.005}
  - !Contact {effector: right_hand, time_s: 3.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 5.0}}
  # -- the free left hand along with the body once both feet are on step 1
  - !MoveTo {effector: left_hand, start_s: 75.0, offset: [0.30, 0.0, 0.20], max_speed: 0.03}
  # -- right foot onto step 2 (centre x = 0.65), once the hand is back on the rail
  - !Contact {effector: right_foot, time_s: 3.0, enable: false,
              when: {of: right_hand, near_target_m: 0.02, normal_force_n: 15.0}}
  - !MoveTo {effector: right_foot, start_s: 50.0, offset: [0.0, 0.0, 0.28], max_speed: 0.06}
  - !MoveTo {effector: right_foot, start_s: 50.0, pose: [0.65, -0.085, 0.08], onto_surface: true,
             max_speed: 0.06, after_previous_m: 0.005}
  - !MoveTo {effector: right_foot, start_s: 50.0, pose: [0.65, -0.085, -0.003], onto_surface: true,
             max_speed: 0.02, after_previous_m: 0.005}
  - !Contact {effector: right_foot, time_s: 3.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 15.0}}
  # -- left foot onto step 2, released once the right foot is there carrying 60 N (as in
  # stairs_handrail.yaml: its planned share there is ~95 N)
  - !Contact {effector: left_foot, time_s: 3.0, enable: false,
              when: {of: right_foot, near_target_m: 0.02, normal_force_n: 60.0}}
  - !MoveTo {effector: left_foot, start_s: 100.0, offset: [0.0, 0.0, 0.28], max_speed: 0.06}
  - !MoveTo {effector: left_foot, start_s: 100.0, pose: [0.65, 0.085, 0.08], onto_surface: true,
             max_speed: 0.06, after_previous_m: 0.005}
  - !MoveTo {effector: left_foot, start_s: 100.0, pose: [0.65, 0.085, -0.003], onto_surface: true,
             max_speed: 0.02, after_previous_m: 0.005}
  - !Contact {effector: left_foot, time_s: 3.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 15.0}}
  # -- on top: the hand leaves the rail, as in stairs_handrail.yaml
  - !Contact {effector: right_hand, time_s: 178.0, enable: false,
              when: {of: left_foot, normal_force_n: 300.0}}
  - !MoveTo {effector: right_hand, start_s: 178.0, offset: [0.0, 0.0, 0.05], max_speed: 0.05}
