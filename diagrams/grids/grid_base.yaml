# The base scenario of the robustness grid (paper Fig. 7): double support, no
# model error; seiko_drake.grid replaces its name, duration, hand loads, controller
# variant and timeline per trial. What differs from the defaults, and why:
name: grid_base
description: Robustness-grid trial base (double support, left-hand reach and return).
duration_s: 10.0
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot]
  retargeting:
    command:
      # The grid's hand speeds go to 40 cm/s (Fig. 7). The reference's teleoperation
      # filters (eq. (8): bang-bang 0.2 m/s per component, anchor ball 0.03 m about X^d) cap
      # the hand at ~0.2 m/s: measured with the Retargeting alone, a 0.40 m/s command
      # moved the left hand at 0.19 m/s (0.5 m/s with the 0.03 m ball: 0.19 m/s; with a
      # 0.06 m ball: 0.32 m/s; with 0.1 m: 0.40 m/s). So a "40 cm/s" trial ran at 20 cm/s
      # and, its motion timed for 40, covered half the distance. Here: 0.5 m/s, 0.1 m
      # (below 0.2 m/s the ball is not reached, so the slower cells are unchanged).
      max_linear_velocity: 0.5       # m/s (reference 0.2)
      anchor_radius_position: 0.1    # m (reference 0.03)
  # controller.torque_trigger_ratio: the reference default 0.75 (RhIO;
  # docs/decisions.md#grid-trigger-ratio). Fig. 7 does not set it; the 0.6 of the
  # far-reach experiment (Fig. 6) would trigger law (12) on the unloaded model's own hip
  # torques at the edge of feasibility (0.6-0.65 of URDF effort, the Retargeting's limit
  # being 0.65), i.e. without any model error.
