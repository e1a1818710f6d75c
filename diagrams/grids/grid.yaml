# Paper Fig. 7: robustness grid, `seiko-drake grid diagrams/grids/grid.yaml`.
# Double support; each trial drives the LEFT hand by a !Velocity at v toward a target at
# the edge of feasibility (direction drawn per trial from `seed`; trial i has the same
# target in every cell), holds it hold_s, and drives it back at v for the same time (to
# the initial posture). Duration = start_s + 2 d/v + hold_s + settle_s.
# The edge of feasibility (reach: edge): d = how far the Retargeting alone (the planner,
# blind to the load, with its own limits) gets the hand along the trial's direction,
# minus edge_margin_m (seiko_drake.grid.edge_reach; written to OUT/targets.csv).
# Measured: 0.64-0.74 m, where the hip pitch joints reach the Retargeting's 0.65 torque
# bound with the arm stretched. (Until commit 654b457 the grid drew d uniform in
# [0.35, 0.45] m: 55-70 % of the edge, the model's hips at ~0.3 of their effort.)
# Unmodelled left-hand mass: a station HandLoad on left_hand attached at load_time_s
# (at the wrist flange, load_at).
# Success = no fall (base drop > 0.25 m or tilt > 45 deg, FallCriteria), the sequence
# completed (the simulation reached its end without an error) and, at the end, the base
# within standing_drop_m of its initial height (no fall under way).
# The text of the paper gives only the end points of the axes: levels chosen here are
# {2, 5, 10, 20, 40} cm/s x {0, 3, 6, 9, 12} kg.
base_scenario: grid_base.yaml    # relative to this file; see it for the hand-speed filters
protocol:
  effector: left_hand
  start_s: 2.5                    # the Controller starts at 0.5 s, then a 2 s crossfade
  direction: [1.0, 0.0, 0.0]      # nominal: forward
  yaw_spread_deg: 20.0            # per trial: yaw, pitch uniform in +- spread
  pitch_spread_deg: 10.0
  reach: edge                     # the edge of feasibility (above)
  edge_margin_m: 0.02             # so the hand arrives, and its return ends at the start
  edge_probe_speed_cm_s: 10.0
  edge_probe_max_m: 1.0
  hold_s: 0.5
  # After the return: long enough for the heel-toe rocking (~3 s period) of a loaded,
  # marginal trial to end in a fall or settle. Measured: a no_torque_limits trial at
  # 20 cm/s, 12 kg (load at the wrist) ended "standing" with 2.0 s while its base was
  # already 7 cm down, and fell 0.11 s after that end.
  settle_s: 4.0
  standing_drop_m: 0.05           # and at the end the base within 5 cm of its start
  load_time_s: 2.5                # at the motion start
  # Where the unmodelled mass sits (station HandLoad.at). "wrist": at the origin of
  # arm_left_7_link, on the last wrist axis, so the elbow, shoulder and legs carry it
  # (the paper's "loses authority at full extension"). "hand" (the ball-hand point,
  # 0.2425 m further) makes the 8 N m wrist joints carry its moment: measured in the
  # first 400 trials (examples/results/grid_hand_load/): arm_left_7_joint at 100 % effort
  # from 0.03 s after even a 3 kg load attaches, max torque ratio 1.0 in every loaded
  # trial of every variant, so those cells measured the wrist, not the controllers.
  load_at: wrist
velocities_cm_s: [2.0, 5.0, 10.0, 20.0, 40.0]
masses_kg: [0.0, 3.0, 6.0, 9.0, 12.0]
variants: [open_loop, no_torque_limits, full]
trials_per_cell: 10
seed: 0
quick:                            # --quick: 1 speed x 2 masses x 3 variants x 1 trial
  reach: uniform                  # a fixed 10 cm reach (no probe)
  velocities_cm_s: [10.0]
  masses_kg: [0.0, 12.0]
  trials_per_cell: 1
  distance_m: [0.1, 0.1]
  hold_s: 0.0
  settle_s: 1.0
