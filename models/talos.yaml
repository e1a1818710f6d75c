# Talos as SEIKO runs it (n = 25 controlled joints), read by BOTH the simulated plant
# (seiko_drake.station) and the controller's own model (seiko_drake.model).
#
# Sources: the robot the paper ran (ranges, velocities, efforts, K, default posture, limit
# ratios; docs/algorithm.md#robot-model, docs/decisions.md#robot-limits-and-geometry).
# The URDF and meshes come from the installed example-robot-data package (CC BY-NC-ND)
# and are adapted in memory at run time; nothing of them is stored in this repository.
name: talos
urdf: {package: example-robot-data, path: robots/talos_data/robots/talos_reduced.urdf}
licence: "URDF and meshes: PAL Robotics, CC BY-NC-ND (read at run time, never copied)"
# Model mass of the adapted URDF (checked when a model is built; docs/robots.md).
expected_mass_kg: 90.27
# Every effector has an F/T sensor (the right ball hand too, docs/decisions.md#ft-sensing).
wrench_source: ft
limits_source: "the robot the paper ran (not the installed URDF where they differ)"
base_body: base_link
imu_body: imu_link
torso_body: torso_2_link

# PD servo damping d = servo_damping_s * K. The reference gives no damping; 0.005 s is
# inside the 0.002-0.01 K band that stood still in the standing check and is a 5 ms servo
# velocity-loop time constant, small against the whole-body sway period (~1 s), so joint
# flexibility stays visible (docs/decisions.md#servo-damping).
servo_damping_s: 0.005

# SEIKO Retargeting position margin: 15 deg from each URDF bound; torso_2 uses 0.7x
# (docs/algorithm.md#retargeting-constraints).
position_margin_rad: 0.2617993877991494

# Controlled joints, in the order used everywhere (state vectors, actuators, logs).
# lower/upper/velocity/effort: the URDF limits of the robot the paper ran.
# K: stiffness in N*m/rad. default: the default posture (rad).
joints:
  - {name: torso_1_joint,     lower: -1.2566, upper: 1.2566,  velocity: 5.4,  effort: 200, K: 10000, default: 0.0}
  - {name: torso_2_joint,     lower: -0.2269, upper: 0.7330,  velocity: 5.4,  effort: 200, K: 10000, default: 0.0, margin_scale: 0.7}
  - {name: arm_left_1_joint,  lower: -1.5708, upper: 0.7854,  velocity: 2.7,  effort: 100, K: 10000, default: 0.218615}
  - {name: arm_left_2_joint,  lower: 0.0087,  upper: 2.8711,  velocity: 3.66, effort: 100, K: 10000, default: 0.566335}
  - {name: arm_left_3_joint,  lower: -2.4260, upper: 2.4260,  velocity: 4.58, effort: 70,  K: 5000,  default: -0.582134}
  - {name: arm_left_4_joint,  lower: -2.2340, upper: -0.6,    velocity: 4.58, effort: 70,  K: 10000, default: -1.4169}
  - {name: arm_left_5_joint,  lower: -2.5133, upper: 2.5133,  velocity: 1.95, effort: 20,  K: 3000,  default: 0.315339}
  - {name: arm_left_6_joint,  lower: -1.3701, upper: 1.3701,  velocity: 1.76, effort: 8,   K: 3000,  default: 0.0615923}
  - {name: arm_left_7_joint,  lower: -0.6807, upper: 0.6807,  velocity: 1.76, effort: 8,   K: 3000,  default: -0.146577}
  - {name: arm_right_1_joint, lower: -0.7854, upper: 1.5708,  velocity: 2.7,  effort: 100, K: 10000, default: -0.218505}
  - {name: arm_right_2_joint, lower: -2.8711, upper: -0.0087, velocity: 3.66, effort: 100, K: 10000, default: -0.566321}
  - {name: arm_right_3_joint, lower: -2.4260, upper: 2.4260,  velocity: 4.58, effort: 70,  K: 5000,  default: 0.582227}
  - {name: arm_right_4_joint, lower: -2.2340, upper: -0.6,    velocity: 4.58, effort: 70,  K: 10000, default: -1.41689}
  - {name: leg_left_1_joint,  lower: -0.3491, upper: 1.5708,  velocity: 3.87, effort: 100, K: 5000,  default: 0.0}
  - {name: leg_left_2_joint,  lower: -0.5236, upper: 0.5236,  velocity: 5.8,  effort: 160, K: 5000,  default: 0.0}
  - {name: leg_left_3_joint,  lower: -2.095,  upper: 0.7,     velocity: 5.8,  effort: 160, K: 5000,  default: -0.317392}
  - {name: leg_left_4_joint,  lower: 0.0,     upper: 2.618,   velocity: 7.0,  effort: 400, K: 5000,  default: 0.610042}
  - {name: leg_left_5_joint,  lower: -1.27,   upper: 0.68,    velocity: 5.8,  effort: 160, K: 5000,  default: -0.29265}
  - {name: leg_left_6_joint,  lower: -0.5236, upper: 0.5236,  velocity: 4.8,  effort: 100, K: 5000,  default: 0.0}
  - {name: leg_right_1_joint, lower: -1.5708, upper: 0.3491,  velocity: 3.87, effort: 100, K: 5000,  default: 0.0}
  - {name: leg_right_2_joint, lower: -0.5236, upper: 0.5236,  velocity: 5.8,  effort: 160, K: 5000,  default: 0.0}
  - {name: leg_right_3_joint, lower: -2.095,  upper: 0.7,     velocity: 5.8,  effort: 160, K: 5000,  default: -0.317392}
  - {name: leg_right_4_joint, lower: 0.0,     upper: 2.618,   velocity: 7.0,  effort: 400, K: 5000,  default: 0.610042}
  - {name: leg_right_5_joint, lower: -1.27,   upper: 0.68,    velocity: 5.8,  effort: 160, K: 5000,  default: -0.29265}
  - {name: leg_right_6_joint, lower: -0.5236, upper: 0.5236,  velocity: 4.8,  effort: 100, K: 5000,  default: 0.0}

# Joints welded at a fixed angle (head and grippers locked, right wrist removed).
locked_joints:
  head_1_joint: 0.0
  head_2_joint: 0.0
  arm_right_5_joint: 0.0
  gripper_left_joint: 0.0

# Links removed with everything below them: the right forearm/wrist/gripper, replaced
# by the ball hand (docs/decisions.md#robot-limits-and-geometry).
removed_links: [arm_right_6_link]

# Effectors. frame = the effector frame (a link of the adapted model). Plane contacts carry
# a 6-D wrench [torque; force] in the frame; point contacts a 3-D force in a fixed contact
# frame (contact_rpy, world-fixed, z = surface normal into the robot,
# docs/algorithm.md#stacked-wrench-layout).
# sensor_joint = the weld whose reaction force is the F/T reading.
effectors:
  left_foot:
    frame: left_sole_link
    type: plane
    sensor_joint: leg_left_sole_fix_joint
  right_foot:
    frame: right_sole_link
    type: plane
    sensor_joint: leg_right_sole_fix_joint
  left_hand:
    frame: left_hand_frame
    type: point
    sensor_joint: left_hand_ft_joint
    contact_rpy: [0.0, -1.5707963267948966, 0.0]   # C = Ry(-pi/2), normal -x world
  right_hand:
    frame: right_hand_frame
    type: point
    sensor_joint: right_hand_ft_joint
    contact_rpy: [-1.5707963267948966, 0.0, 0.0]   # C = Rx(-pi/2), normal +y world

# Links added to the URDF in memory (they are the project's, not PAL's).
added_links:
  # left_hand_frame: 0.2425 m below arm_left_7_link = 0.15 m below the gripper base.
  - {name: left_hand_frame, parent: gripper_left_base_link, joint: left_hand_ft_joint,
     xyz: [0.0, 0.0, -0.15], mass: 0.0, ball_radius: 0.02}
  # right ball hand: 0.10 m below arm_right_5_link, 2.0 kg.
  - {name: right_hand_frame, parent: arm_right_5_link, joint: right_hand_ft_joint,
     xyz: [0.0, 0.0, -0.10], mass: 2.0, ball_radius: 0.05}

# Contact geometry owned by the project (docs/decisions.md#contact-model). Real foot 0.20 x 0.13 m.
contact:
  sole_size: [0.20, 0.13, 0.02]       # box, bottom face at the sole frame
  hydroelastic_modulus: 5.0e6          # Pa, well below 1e8
  hunt_crossley_dissipation: 1.0      # s/m, as in the standing check
  hand_hydroelastic_modulus: 5.0e6
  margin: 1.0e-4                      # m, damps flat-on-flat oscillation
  friction: 0.8                       # robot side; the world side sets the surface's own
