# Paper Fig. 5: whole-body damping (docs/results.md#how-kd-adds-damping).
# Double support, Controller on; 10 short pushes on the torso, 4 s apart; the metric is
# the logarithmic decrement of the sagittal angular velocity of the IMU (gyroscope
# rotated to world, y component) after each push (metrics: log_decrement_median and its
# 20-80 % band). Conditions of the paper: Kd in {0, 0.01, 0.05}, e.g.
#   seiko-drake run diagrams/damping.yaml --set "pipeline: {controller: {Kd: 0.05}}"
name: damping
description: Ten 0.1 s, 60 N torso pushes in double support; IMU pitch-rate decay.
duration_s: 42.0
log_period_s: 0.002   # the gyroscope oscillation is logged at the pipeline rate
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot]
  controller:
    Kd: 0.02
timeline:
  # Forward pushes of 60 N for 0.1 s (6 N s) on the torso, 4 s apart so that each
  # oscillation has mostly decayed. Measured (Kd = 0.02): oscillation at ~1.07 Hz, peak
  # sagittal IMU rate 0.11-0.12 rad/s, log decrement 0.38 (damping ratio 0.06), base tilt
  # < 0.9 deg, no foot lifts. (With 40 N and 3 s apart: 0.08 rad/s, ~30 % of the
  # oscillation was left at the next push.)
  - !ExternalPush {body: torso_2_link, start_s: 3.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 7.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 11.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 15.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 19.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 23.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 27.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 31.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 35.0, duration_s: 0.1, force: [60, 0, 0]}
  - !ExternalPush {body: torso_2_link, start_s: 39.0, duration_s: 0.1, force: [60, 0, 0]}
