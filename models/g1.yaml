# Unitree G1 (29-DoF URDF, rev 1.0) as SEIKO runs it: 23 controlled joints (the six wrist
# joints locked), feet as plane contacts, rubber hands as point contacts, wrenches from the
# joint torques (G1 has no F/T sensors). Schema: docs/robots.md.
#
# Sources: the URDF g1_29dof_rev_1_0.urdf of the installed example-robot-data package
# (from unitree_ros, BSD-3-Clause), read and adapted in memory at run time; nothing of it
# is stored in this repository. Limits: the URDF's (a joint entry without them reads them
# from the URDF). K: derived, see the comment above `joints:` and docs/robots.md#stiffness-k.
name: g1
urdf: {package: example-robot-data, path: robots/g1_description/urdf/g1_29dof_rev_1_0.urdf}
licence: "URDF and meshes: Unitree Robotics (unitree_ros), BSD-3-Clause, read at run time"
expected_mass_kg: 33.341            # the URDF's total (no link removed, massless frames added)
limits_source: "URDF <limit> of g1_29dof_rev_1_0.urdf (position, velocity, effort)"
base_body: pelvis
imu_body: imu_in_pelvis             # the pelvis IMU of the URDF
torso_body: torso_link
# G1 has no F/T sensor: every effector's wrench is estimated from the joint torques
# (seiko_drake.wrench_estimator). The station still computes the weld reactions of the
# sensor joints below, as ground truth for evaluation only.
wrench_source: joint_torques

# Servo damping d = servo_damping_s * K, as Talos (docs/decisions.md#servo-damping):
# a 5 ms velocity-loop time constant; see docs/robots.md#servo-stability-at-1-ms.
servo_damping_s: 0.005
position_margin_rad: 0.2617993877991494   # 15 deg, as Talos

# K (N m/rad): K = effort / 0.05 rad, rounded: a joint reaches its URDF effort at a
# deflection of 0.05 rad (2.9 deg), the Talos legs' order (their K/effort is 12-50 /rad).
# At the default posture the static deflection under gravity is then <= 0.004 rad
# (docs/robots.md#stiffness-k, measured with the static solve).
# default: knees bent 0.42 rad, feet flat (hip + knee + ankle pitch = 0), arms slightly
# out and forward, elbows bent.
joints:
  - {name: left_hip_pitch_joint,       K: 1800, default: -0.20}
  - {name: left_hip_roll_joint,        K: 2800, default: 0.0}
  - {name: left_hip_yaw_joint,         K: 1800, default: 0.0}
  - {name: left_knee_joint,            K: 2800, default: 0.42}
  - {name: left_ankle_pitch_joint,     K: 700,  default: -0.22}
  - {name: left_ankle_roll_joint,      K: 700,  default: 0.0}
  - {name: right_hip_pitch_joint,      K: 1800, default: -0.20}
  - {name: right_hip_roll_joint,       K: 2800, default: 0.0}
  - {name: right_hip_yaw_joint,        K: 1800, default: 0.0}
  - {name: right_knee_joint,           K: 2800, default: 0.42}
  - {name: right_ankle_pitch_joint,    K: 700,  default: -0.22}
  - {name: right_ankle_roll_joint,     K: 700,  default: 0.0}
  - {name: waist_yaw_joint,            K: 1800, default: 0.0}
  - {name: waist_roll_joint,           K: 700,  default: 0.0}
  - {name: waist_pitch_joint,          K: 700,  default: 0.0}
  - {name: left_shoulder_pitch_joint,  K: 500,  default: 0.2}
  - {name: left_shoulder_roll_joint,   K: 500,  default: 0.25}
  - {name: left_shoulder_yaw_joint,    K: 500,  default: 0.0}
  - {name: left_elbow_joint,           K: 500,  default: 0.6}
  - {name: right_shoulder_pitch_joint, K: 500,  default: 0.2}
  - {name: right_shoulder_roll_joint,  K: 500,  default: -0.25}
  - {name: right_shoulder_yaw_joint,   K: 500,  default: 0.0}
  - {name: right_elbow_joint,          K: 500,  default: 0.6}

# The wrists (5 N m pitch/yaw efforts) are locked straight: the hand is rigid on the
# forearm and the elbow and shoulder carry a hand force.
locked_joints:
  left_wrist_roll_joint: 0.0
  left_wrist_pitch_joint: 0.0
  left_wrist_yaw_joint: 0.0
  right_wrist_roll_joint: 0.0
  right_wrist_pitch_joint: 0.0
  right_wrist_yaw_joint: 0.0

effectors:
  left_foot:
    frame: left_sole_link
    type: plane
    sensor_joint: left_sole_joint
  right_foot:
    frame: right_sole_link
    type: plane
    sensor_joint: right_sole_joint
  left_hand:
    frame: left_hand_point
    type: point
    sensor_joint: left_hand_point_joint
    contact_rpy: [0.0, -1.5707963267948966, 0.0]   # C = Ry(-pi/2), normal -x world
  right_hand:
    frame: right_hand_point
    type: point
    sensor_joint: right_hand_point_joint
    contact_rpy: [-1.5707963267948966, 0.0, 0.0]   # C = Rx(-pi/2), normal +y world

added_links:
  # Sole frames: the four r = 5 mm collision spheres of each ankle_roll_link sit at
  # z = -0.03, x in {-0.05, 0.12}, y = +-0.025 (heel), +-0.03 (toe): the sole's bottom is
  # at z = -0.035, its centre at x = 0.035 (docs/robots.md#sole-and-hand-geometry).
  - {name: left_sole_link, parent: left_ankle_roll_link, joint: left_sole_joint,
     xyz: [0.035, 0.0, -0.035], mass: 0.0}
  - {name: right_sole_link, parent: right_ankle_roll_link, joint: right_sole_joint,
     xyz: [0.035, 0.0, -0.035], mass: 0.0}
  # Hand points: a 2 cm ball centred 0.10 m along the rubber hand (its mesh spans
  # x 0..0.132 m), at the fingers' mid-plane.
  - {name: left_hand_point, parent: left_rubber_hand, joint: left_hand_point_joint,
     xyz: [0.10, -0.01, 0.0], mass: 0.0, ball_radius: 0.02}
  - {name: right_hand_point, parent: right_rubber_hand, joint: right_hand_point_joint,
     xyz: [0.10, 0.01, 0.0], mass: 0.0, ball_radius: 0.02}

contact:
  # Sole box from the four spheres: x -0.055..0.125 (0.18 m), y +-0.0325 mean (0.065 m).
  sole_size: [0.18, 0.065, 0.02]
  hydroelastic_modulus: 5.0e6          # Pa, as Talos (docs/decisions.md#contact-model)
  hunt_crossley_dissipation: 1.0
  hand_hydroelastic_modulus: 5.0e6
  margin: 1.0e-4
  friction: 0.8
