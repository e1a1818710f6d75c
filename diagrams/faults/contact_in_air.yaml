# Issue 21 (operator mistake): a contact enabled on the left hand with nothing to touch
# (no props: the hand is >= 20 cm from any surface). Measured at a73c57e without a health
# monitor: accepted silently, the Retargeting plans up to 40 N at the hand, and the
# Controller's flexible-model hand force winds up to 150 N (still rising at 16 s).
name: contact_in_air
description: A contact enabled on the free left hand in the air (operator mistake).
duration_s: 6.0
pipeline:
  enabled: true
  health: {enabled: true}     # the monitor is opt-in
  initial_contacts: [left_foot, right_foot]
timeline:
  - !Contact {effector: left_hand, time_s: 3.0, enable: true}
