base_scenario: grid_base.yaml
protocol:
  effector: left_hand
  start_s: 2.5
  direction: [1.0, 0.0, 0.0]
  yaw_spread_deg: 20.0
  pitch_spread_deg: 10.0
  reach: edge
  distance_m: [0.35, 0.45]
  edge_margin_m: 0.02
  edge_probe_speed_cm_s: 10.0
  edge_probe_max_m: 1.0
  hold_s: 0.5
  settle_s: 4.0
  load_time_s: 2.5
  load_at: wrist
  standing_drop_m: 0.05
velocities_cm_s: [2.0, 5.0, 10.0, 20.0, 40.0]
masses_kg: [0.0, 3.0, 6.0, 9.0, 12.0]
variants: [open_loop, no_torque_limits, full]
trials_per_cell: 10
seed: 0
engine: mujoco
quick:
  velocities_cm_s: [10.0]
  masses_kg: [0.0, 12.0]
  trials_per_cell: 1
  reach: uniform
  distance_m: [0.1, 0.1]
  hold_s: 0.0
  settle_s: 1.0
