# Standing: the default posture held by the PD servos alone (no SEIKO). The base of every
# other scenario, and the foundation acceptance test (issue: standing for 5 s).
name: stand
description: Default posture held by the position-controlled servos on flat ground.
duration_s: 5.0
station:
  time_step: 0.001
  discrete_contact_approximation: sap
  model_errors:
    friction: 0.8
