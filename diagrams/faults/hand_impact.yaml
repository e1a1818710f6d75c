# Issue 21 (operator mistake): the free left hand driven at the wall (4.4 cm in front, the
# wall of wall_push.yaml) at 0.5 m/s for 1 s, the desired hand position ending 45 cm past
# the wall face. Measured at a73c57e without a health monitor: impact 173 N, the robot fell
# backwards at 4.05 s. With the monitor: an "impact" event stops the hand's command.
name: hand_impact
description: Free left hand driven into the wall at 0.5 m/s for 1 s (operator mistake).
duration_s: 6.0
station:
  props:
    - !Wall {distance: 0.48, height: 2.0, width: 1.5}
pipeline:
  enabled: true
  health: {enabled: true}     # the monitor is opt-in
  initial_contacts: [left_foot, right_foot]
timeline:
  - !Velocity {effector: left_hand, start_s: 2.0, end_s: 3.0, twist: [0, 0, 0, 0.5, 0, 0]}
