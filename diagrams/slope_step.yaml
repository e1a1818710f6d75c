# Paper abstract / Fig. 1: stepping onto a sloped surface. The right foot is released
# (its load ramps to the left foot at <= 45 N/s, as in contact_switch.yaml), moved up and
# forward onto a 15 deg slope with !MoveTo onto_surface (the sole laid flat on it, its
# heading kept), lowered until it presses, enabled once its measured normal force
# reaches 30 N, and the weight is then shared by both feet. The right sole then plans its
# friction cone and CoP box in the slope's frame (docs/decisions.md#slope-step).
#   seiko-drake run diagrams/slope_step.yaml [--no-controller]
name: slope_step
description: Right foot onto a 15 deg slope, weight shared by both feet.
duration_s: 38.0
station:
  props:
    # Rises along +x from x = 0.20 (the toes are at x = 0.10); 15 deg, 1 m long.
    - !Slope {x_start: 0.20, angle_deg: 15.0, length: 1.0, width: 1.0}
pipeline:
  enabled: true
  retargeting:
    # 45 N/s (contact_switch.yaml's) measured 80 N/s for 0.3 s at the release's start;
    # 30 N/s measured <= 57 N/s (docs/decisions.md#slope-step).
    foot_force_rate: 30.0
timeline:
  # After the Retargeting's 2 s start-up ramp (released at 1.0 s, the transfer started
  # when the ramp ended, at full rate at once: measured 71 N/s for 0.5 s).
  - !Contact {effector: right_foot, time_s: 3.0, enable: false}
  # Latched when the foot is released (~18 s): up and forward to 5 cm above the slope
  # at x = 0.33 (the sole's centre; its toe then at x = 0.43), already tilted 15 deg.
  - !MoveTo {effector: right_foot, start_s: 3.0, pose: [0.33, -0.085, 0.05],
             onto_surface: true, max_speed: 0.08}
  # Then (once there) down onto it, 3 mm into the compliant contact.
  - !MoveTo {effector: right_foot, start_s: 3.0, pose: [0.33, -0.085, -0.003],
             onto_surface: true, max_speed: 0.02, after_previous_m: 0.005}
  # Enabled once the foot is at that target (2 cm: the compliant contact stops it above)
  # and pressing (30 N measured); before the release no !MoveTo is latched, so the
  # still-loaded foot cannot fire it.
  - !Contact {effector: right_foot, time_s: 3.0, enable: true,
              when: {near_target_m: 0.02, normal_force_n: 30.0}}
