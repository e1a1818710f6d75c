# Unitree Go1 as SEIKO runs it: 12 controlled joints (3 per leg), four feet as POINT
# contacts (no plane contact, no CoP box), wrenches from the joint torques (Go1 has no
# F/T sensors). The front-left foot has a second contact frame for a wall in front (a leg
# used as an arm, diagrams/quadruped/leg_push.yaml). Schema and choice: docs/robots.md.
#
# Sources: the URDF go1.urdf of the installed example-robot-data package (from
# unitree_ros, MPL-2.0), read and adapted in memory at run time; nothing of it is stored
# in this repository. Limits: the URDF's <limit> (every joint entry below reads them).
# K: derived as for G1 (docs/robots.md#stiffness-k), see the comment above `joints:`.
name: go1
urdf: {package: example-robot-data, path: robots/go1_description/urdf/go1.urdf}
licence: "URDF and meshes: Unitree Robotics (unitree_ros), MPL-2.0, read at run time"
expected_mass_kg: 13.1005           # the URDF's total (no link removed, massless frames added)
limits_source: "URDF <limit> of go1.urdf (position, velocity, effort)"
base_body: base                     # the URDF root (a massless link welded to the trunk)
imu_body: imu_link
torso_body: trunk                   # where model_errors.torso_extra_mass_kg is attached
wrench_source: joint_torques

servo_damping_s: 0.005              # as Talos and G1 (docs/robots.md#servo-stability-at-1-ms)
position_margin_rad: 0.2617993877991494   # 15 deg, as Talos

# K (N m/rad) = effort / 0.05 rad, rounded (hips and thighs 23.7 N m -> 470, calves
# 35.55 N m -> 710), as G1. default: the standing posture, feet under the thigh joints
# (calf = -2 x thigh, equal 0.213 m links): the soles of the balls 0.297 m below the
# thigh axes, the four feet level with the trunk level.
joints:
  - {name: FL_hip_joint,   K: 470, default: 0.0}
  - {name: FL_thigh_joint, K: 470, default: 0.8}
  - {name: FL_calf_joint,  K: 710, default: -1.6}
  - {name: FR_hip_joint,   K: 470, default: 0.0}
  - {name: FR_thigh_joint, K: 470, default: 0.8}
  - {name: FR_calf_joint,  K: 710, default: -1.6}
  - {name: RL_hip_joint,   K: 470, default: 0.0}
  - {name: RL_thigh_joint, K: 470, default: 0.8}
  - {name: RL_calf_joint,  K: 710, default: -1.6}
  - {name: RR_hip_joint,   K: 470, default: 0.0}
  - {name: RR_thigh_joint, K: 470, default: 0.8}
  - {name: RR_calf_joint,  K: 710, default: -1.6}

# Feet: point contacts, contact frame C = world (normal +z into the robot). role: foot
# (the Retargeting's foot limits and weights, the support) although they are points.
effectors:
  front_left_foot:
    frame: FL_foot_point
    type: point
    role: foot
    sensor_joint: FL_foot_point_joint
    contact_rpy: [0.0, 0.0, 0.0]
  front_right_foot:
    frame: FR_foot_point
    type: point
    role: foot
    sensor_joint: FR_foot_point_joint
    contact_rpy: [0.0, 0.0, 0.0]
  rear_left_foot:
    frame: RL_foot_point
    type: point
    role: foot
    sensor_joint: RL_foot_point_joint
    contact_rpy: [0.0, 0.0, 0.0]
  rear_right_foot:
    frame: RR_foot_point
    type: point
    role: foot
    sensor_joint: RR_foot_point_joint
    contact_rpy: [0.0, 0.0, 0.0]
  # The front-left foot's ball against a wall in front: C = Ry(-pi/2), normal -x world
  # (as G1's left hand). role: hand (the Retargeting's hand limits: a leg used as an arm).
  front_left_wall:
    frame: FL_foot_wall_point
    type: point
    role: hand
    sensor_joint: FL_foot_wall_joint
    contact_rpy: [0.0, -1.5707963267948966, 0.0]

added_links:
  # The foot balls: the URDF's FL_foot etc. carry a r = 2 cm collision sphere at their
  # origin (0.213 m along the calf), which the project's ball reproduces (the URDF's
  # collisions are dropped). Massless frames: each weld reaction is the ball's contact force.
  - {name: FL_foot_point, parent: FL_foot, joint: FL_foot_point_joint,
     xyz: [0.0, 0.0, 0.0], mass: 0.0}
  - {name: FL_foot_wall_point, parent: FL_foot_point, joint: FL_foot_wall_joint,
     xyz: [0.0, 0.0, 0.0], mass: 0.0, ball_radius: 0.02}
  - {name: FR_foot_point, parent: FR_foot, joint: FR_foot_point_joint,
     xyz: [0.0, 0.0, 0.0], mass: 0.0, ball_radius: 0.02}
  - {name: RL_foot_point, parent: RL_foot, joint: RL_foot_point_joint,
     xyz: [0.0, 0.0, 0.0], mass: 0.0, ball_radius: 0.02}
  - {name: RR_foot_point, parent: RR_foot, joint: RR_foot_point_joint,
     xyz: [0.0, 0.0, 0.0], mass: 0.0, ball_radius: 0.02}

contact:
  # No plane contact: no sole_size. The front-left ball is the one of front_left_wall
  # (on the chain FL_foot -> FL_foot_point -> FL_foot_wall_point), so both of its
  # effectors read its whole contact force.
  hydroelastic_modulus: 5.0e6          # Pa, as Talos (docs/decisions.md#contact-model)
  hunt_crossley_dissipation: 1.0
  hand_hydroelastic_modulus: 5.0e6     # the balls' (as Talos' and G1's balls)
  margin: 1.0e-4
  friction: 0.8
