# The CI-size robustness grid (paper Fig. 7): 1 speed x 2 masses x 3 variants x
# 1 trial, a 10 cm reach out and back at 10 cm/s (5.5 s of simulation per trial).
# The protocol is that of grid.yaml; `seiko-drake grid diagrams/grids/grid.yaml --quick` runs
# the same grid.
base_scenario: grid_base.yaml
protocol:
  effector: left_hand
  start_s: 2.5
  direction: [1.0, 0.0, 0.0]
  yaw_spread_deg: 20.0
  pitch_spread_deg: 10.0
  distance_m: [0.1, 0.1]
  hold_s: 0.0
  settle_s: 1.0
  load_time_s: 2.5
  load_at: wrist
  standing_drop_m: 0.05
velocities_cm_s: [10.0]
masses_kg: [0.0, 12.0]
variants: [open_loop, no_torque_limits, full]
trials_per_cell: 1
seed: 0
