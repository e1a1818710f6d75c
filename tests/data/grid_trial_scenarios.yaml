# What each sampled robustness-grid trial changes in its base scenario (diagrams/grids/
# grid_base.yaml): the 6 trials of `--quick` and 6 of the committed full grid
# (examples/results/grid/). Written with yaml_dump_typed from the scenarios that the
# grid built by loading a formatted YAML override (before it built them as typed
# objects); tests/test_grid.py checks the typed trial scenarios against it.
trials:
- key: [open_loop, '10.0', '0.0', '0']
  name: grid_open_loop_v10_m0_t0
  description: robustness grid trial (paper Fig. 7)
  duration_s: 5.5
  hand_loads: []
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: false
  torque_limits: true
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 3.5
    twist: [0.0, 0.0, 0.0, 0.09744680700000001, -0.0157978298, -0.0159545726]
  - effector: left_hand
    start_s: 3.5
    end_s: 4.5
    twist: [0.0, 0.0, 0.0, -0.09744680700000001, 0.0157978298, 0.0159545726]
- key: [open_loop, '10.0', '12.0', '0']
  name: grid_open_loop_v10_m12_t0
  description: robustness grid trial (paper Fig. 7)
  duration_s: 5.5
  hand_loads:
  - effector: left_hand
    mass_kg: 12.0
    time_s: 2.5
    at: wrist
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: false
  torque_limits: true
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 3.5
    twist: [0.0, 0.0, 0.0, 0.09744680700000001, -0.0157978298, -0.0159545726]
  - effector: left_hand
    start_s: 3.5
    end_s: 4.5
    twist: [0.0, 0.0, 0.0, -0.09744680700000001, 0.0157978298, 0.0159545726]
- key: [no_torque_limits, '10.0', '0.0', '0']
  name: grid_no_torque_limits_v10_m0_t0
  description: robustness grid trial (paper Fig. 7)
  duration_s: 5.5
  hand_loads: []
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: true
  torque_limits: false
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 3.5
    twist: [0.0, 0.0, 0.0, 0.09744680700000001, -0.0157978298, -0.0159545726]
  - effector: left_hand
    start_s: 3.5
    end_s: 4.5
    twist: [0.0, 0.0, 0.0, -0.09744680700000001, 0.0157978298, 0.0159545726]
- key: [no_torque_limits, '10.0', '12.0', '0']
  name: grid_no_torque_limits_v10_m12_t0
  description: robustness grid trial (paper Fig. 7)
  duration_s: 5.5
  hand_loads:
  - effector: left_hand
    mass_kg: 12.0
    time_s: 2.5
    at: wrist
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: true
  torque_limits: false
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 3.5
    twist: [0.0, 0.0, 0.0, 0.09744680700000001, -0.0157978298, -0.0159545726]
  - effector: left_hand
    start_s: 3.5
    end_s: 4.5
    twist: [0.0, 0.0, 0.0, -0.09744680700000001, 0.0157978298, 0.0159545726]
- key: [full, '10.0', '0.0', '0']
  name: grid_full_v10_m0_t0
  description: robustness grid trial (paper Fig. 7)
  duration_s: 5.5
  hand_loads: []
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: true
  torque_limits: true
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 3.5
    twist: [0.0, 0.0, 0.0, 0.09744680700000001, -0.0157978298, -0.0159545726]
  - effector: left_hand
    start_s: 3.5
    end_s: 4.5
    twist: [0.0, 0.0, 0.0, -0.09744680700000001, 0.0157978298, 0.0159545726]
- key: [full, '10.0', '12.0', '0']
  name: grid_full_v10_m12_t0
  description: robustness grid trial (paper Fig. 7)
  duration_s: 5.5
  hand_loads:
  - effector: left_hand
    mass_kg: 12.0
    time_s: 2.5
    at: wrist
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: true
  torque_limits: true
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 3.5
    twist: [0.0, 0.0, 0.0, 0.09744680700000001, -0.0157978298, -0.0159545726]
  - effector: left_hand
    start_s: 3.5
    end_s: 4.5
    twist: [0.0, 0.0, 0.0, -0.09744680700000001, 0.0157978298, 0.0159545726]
- key: [open_loop, '2.0', '0.0', '0']
  name: grid_open_loop_v2_m0_t0
  description: robustness grid trial (paper Fig. 7)
  duration_s: 77.80999999999999
  hand_loads: []
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: false
  torque_limits: true
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 37.904999999999994
    twist: [0.0, 0.0, 0.0, 0.019489361400000002, -0.0031595659599999997, -0.00319091452]
  - effector: left_hand
    start_s: 38.404999999999994
    end_s: 73.80999999999999
    twist: [0.0, 0.0, 0.0, -0.019489361400000002, 0.0031595659599999997, 0.00319091452]
- key: [no_torque_limits, '10.0', '6.0', '0']
  name: grid_no_torque_limits_v10_m6_t0
  description: robustness grid trial (paper Fig. 7)
  duration_s: 21.162
  hand_loads:
  - effector: left_hand
    mass_kg: 6.0
    time_s: 2.5
    at: wrist
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: true
  torque_limits: false
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 9.581
    twist: [0.0, 0.0, 0.0, 0.09744680700000001, -0.0157978298, -0.0159545726]
  - effector: left_hand
    start_s: 10.081
    end_s: 17.162
    twist: [0.0, 0.0, 0.0, -0.09744680700000001, 0.0157978298, 0.0159545726]
- key: [open_loop, '2.0', '3.0', '2']
  name: grid_open_loop_v2_m3_t2
  description: robustness grid trial (paper Fig. 7)
  duration_s: 75.4
  hand_loads:
  - effector: left_hand
    mass_kg: 3.0
    time_s: 2.5
    at: wrist
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: false
  torque_limits: true
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 36.7
    twist: [0.0, 0.0, 0.0, 0.019941155880000002, -0.0013603216800000002, 0.00070698474]
  - effector: left_hand
    start_s: 37.2
    end_s: 71.4
    twist: [0.0, 0.0, 0.0, -0.019941155880000002, 0.0013603216800000002, -0.00070698474]
- key: [open_loop, '2.0', '6.0', '4']
  name: grid_open_loop_v2_m6_t4
  description: robustness grid trial (paper Fig. 7)
  duration_s: 78.55
  hand_loads:
  - effector: left_hand
    mass_kg: 6.0
    time_s: 2.5
    at: wrist
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: false
  torque_limits: true
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 38.275
    twist: [0.0, 0.0, 0.0, 0.01963250008, -0.0037650942999999997, -0.0006237033000000001]
  - effector: left_hand
    start_s: 38.775
    end_s: 74.55
    twist: [0.0, 0.0, 0.0, -0.01963250008, 0.0037650942999999997, 0.0006237033000000001]
- key: [no_torque_limits, '10.0', '9.0', '6']
  name: grid_no_torque_limits_v10_m9_t6
  description: robustness grid trial (paper Fig. 7)
  duration_s: 21.35
  hand_loads:
  - effector: left_hand
    mass_kg: 9.0
    time_s: 2.5
    at: wrist
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: true
  torque_limits: false
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 9.675
    twist: [0.0, 0.0, 0.0, 0.097691237, -0.0198190388, 0.007976710100000001]
  - effector: left_hand
    start_s: 10.175
    end_s: 17.35
    twist: [0.0, 0.0, 0.0, -0.097691237, 0.0198190388, -0.007976710100000001]
- key: [full, '40.0', '12.0', '9']
  name: grid_full_v40_m12_t9
  description: robustness grid trial (paper Fig. 7)
  duration_s: 10.097
  hand_loads:
  - effector: left_hand
    mass_kg: 12.0
    time_s: 2.5
    at: wrist
  pipeline_enabled: true
  initial_contacts: [left_foot, right_foot]
  controller_enabled: true
  torque_limits: true
  timeline:
  - effector: left_hand
    start_s: 2.5
    end_s: 4.0485
    twist: [0.0, 0.0, 0.0, 0.37567139200000005, 0.13231475960000003, -0.0369297948]
  - effector: left_hand
    start_s: 4.5485
    end_s: 6.0969999999999995
    twist: [0.0, 0.0, 0.0, -0.37567139200000005, -0.13231475960000003, 0.0369297948]
