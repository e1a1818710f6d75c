name: wall_push
description: Left hand pushes a wall in front up to 75 N (SEIKO Retargeting + Controller).
duration_s: 30.0
station:
  engine: mujoco
  time_step: 0.001
  discrete_contact_approximation: sap
  robot_file: ''
  props:
  - distance: 0.48
    height: 2.0
    width: 1.5
    y_center: 0.0
    thickness: 0.1
  model_errors:
    torso_extra_mass_kg: 0.0
    torso_mass_offset_m: [0.0, 0.0, 0.1]
    hand_loads: []
    stiffness_scale: 1.0
    friction: 0.8
  sensors:
    seed: 0
    ft_force:
      std: 0.0
      bias: 0.0
    ft_torque:
      std: 0.0
      bias: 0.0
    joint_position:
      std: 0.0
      bias: 0.0
    joint_velocity:
      std: 0.0
      bias: 0.0
    joint_torque:
      std: 0.0
      bias: 0.0
    gyro:
      std: 0.0
      bias: 0.0
  start_on_props: false
  faults: []
  mujoco:
    solref: [0.005, 1.0]
    solimp: [0.9, 0.95, 0.001, 0.5, 2.0]
    cone: elliptic
    impratio: 10.0
    noslip_iterations: 5
    integrator: implicitfast
pipeline:
  enabled: true
  period_s: 0.002
  lookahead_s: 0.006
  retargeting:
    solver: daqp
    derivative: closed_form
    momentum_weight: 1.0e-06
    joint_rate_weight: 1000.0
    posture_weight: 10.0
    posture_clamp_rad: 0.17453292519943295
    foot_position_weight: 100000.0
    foot_orientation_weight: 10000.0
    hand_position_weight: 5000.0
    hand_orientation_weight: 100.0
    pose_clamp_m: 0.04
    pose_clamp_rad: 0.17453292519943295
    arm_torque_weight: 0.005
    other_torque_weight: 2.0e-05
    plane_wrench_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 0.01]
    point_wrench_weights: [1.0, 1.0, 0.01]
    foot_enabled_scale: 0.002
    hand_enabled_scale: 0.005
    disabling_scale: 10000.0
    push_scale: 10000.0
    velocity_ratio: 0.2
    torque_limit_ratio: 0.65
    mu: 0.6
    cop_x: 0.04
    cop_y: 0.03
    foot_normal_min: 100.0
    foot_normal_max: 1000.0
    hand_normal_min: 10.0
    hand_normal_max: 150.0
    foot_force_rate: 60.0
    foot_torque_rate: 2.4
    hand_force_rate: 10.0
    foot_force_accel: 120.0
    hand_force_accel: 100.0
    startup_ramp_s: 2.0
    stall_rate_fraction: 0.25
    stall_time_s: 1.0
    command:
      max_linear_velocity: 0.2
      max_linear_acceleration: 2.0
      max_angular_velocity: 1.0
      max_angular_acceleration: 3.0
      lowpass_cutoff_hz: 2.0
      anchor_radius_position: 0.03
      anchor_radius_rotation: 0.2
    push:
      clamp: 5.0
      cutoff_hz: 2.0
      max_rate: 10.0
      max_rate_change: 100.0
  controller:
    solver: daqp
    derivative: closed_form
    enabled: false
    torque_limits: true
    Kp: 1.0
    Kd: 0.02
    damping_sign: 1.0
    base_weight: 1.0e-06
    foot_effort_weight: 0.1
    hand_effort_weight: 10.0
    command_rate_weight: 1000.0
    command_offset_weight: 100.0
    foot_position_weight: 200.0
    foot_orientation_weight: 20.0
    hand_position_weight: 20.0
    enabled_hand_orientation_weight: 100.0
    offset_max: 0.5
    torque_trigger_ratio: 0.75
    torque_eps1: 1.0
    torque_eps2_rate: 10.0
    torque_eps3_ratio: 0.1
    torque_filter_hz: 2.0
    run_init_iterations: 3
    run_init_elastic_weight: 1.0
    crossfade_s: 2.0
    start_time_s: 0.5
  wrench_filter:
    complementary_cutoff_hz: 0.2
    derivative_window: 0.05
    derivative_buffer_size: 100
    derivative_cutoff_hz: 2.0
  admittance:
    hand_force:
      deadband: 10.0
      gain: 0.003
      max_norm: 0.1
    foot_force:
      deadband: 50.0
      gain: 0.0005
      max_norm: 0.01
    foot_torque:
      deadband: 3.0
      gain: 0.05
      max_norm: 0.1
  use_admittance: true
  initial_contacts: [left_foot, right_foot]
timeline:
- effector: left_hand
  start_s: 2.0
  end_s: 4.0
  twist: [0.0, 0.0, 0.0, 0.025, 0.0, 0.0]
- !Contact
  effector: left_hand
  time_s: 5.0
  enable: true
- !PushTo
  effector: left_hand
  start_s: 6.0
  end_s: 20.0
  target_n: 75.0
  time_constant_s: 0.5
  max_rate_n_per_s: 10.0
- !PushTo
  effector: left_hand
  start_s: 20.0
  end_s: 28.0
  target_n: 15.0
  time_constant_s: 0.5
  max_rate_n_per_s: 10.0
fall:
  base_drop_m: 0.25
  base_tilt_deg: 45.0
log_period_s: 0.01
publish_period_s: 0.03125
