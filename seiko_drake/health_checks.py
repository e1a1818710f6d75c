"""The health monitor's guards and its joint, servo and load checks (issue 21), split
from :mod:`seiko_drake.health` (its :class:`~seiko_drake.health.HealthCore` calls them
each tick with its state and an ``event(what, target, why, action)`` callback).

* Impact guard (a free effector under command hitting something): ``stop_command``.
* Contact guard (an enable must meet a measured contact within ``confirm_timeout_s``):
  ``refuse_contact``; an effector whose wrench is not measured while it is free (no F/T,
  not a foot estimated from the joint torques) cannot be checked: accepted with a
  ``contact_unchecked`` event (``report``).

* Encoders and joint torques: a position step above ``joint_jump_factor`` v_max dt or a
  reading bit-identical for ``frozen_s`` (a torque at the effort limit is a saturated
  servo, not a frozen sensor): ``fade``.
* Servo tracking: each servo's measured torque against its PD law at what the robot
  measures, ``clip(K (theta_cmd - theta) + D (rate_cmd - rate), +-effort)`` with the
  command the monitor sent. A healthy servo of the station reads its law (the residual
  is 0 to rounding, docs/decisions.md#servo-tracking-check); a residual above
  ``servo_residual_fraction`` x effort + K |rate| dt for ``servo_s`` is a servo that does
  not do what it is sent: ``servo_stuck`` if the command its law obeys stood still while
  the one sent moved, ``servo_effort_capped`` if its torque stays under the law's, in its
  direction, below its effort (it saturates lower), else ``servo_not_tracking``:
  ``safe_stop``.
* The sum of the measured normal forces against the robot's weight: ``report``.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["check_free", "check_request", "check_joints", "check_servos", "check_weight"]

def _start_fade(s, t: float) -> None:
    if math.isnan(s.fade_from):
        s.fade_from = t


def check_joints(core, s, t: float, joints, event) -> None:
    """Encoder steps, frozen encoders or torque readings: fade to Retargeting-only."""
    c, n = core.config, len(core.v_max)
    changed = joints != s.prev_joint
    s.joint_changed_at[changed] = t
    step = np.zeros(2 * n)
    step[:n] = np.abs(joints[:n] - s.prev_joint[:n]) / (core.v_max * core.dt)
    bad_step = (step > c.joint_jump_factor) | ~np.isfinite(joints)
    frozen = t - s.joint_changed_at >= c.frozen_s - 1e-9
    frozen[n:] &= np.abs(joints[n:]) < core.effort * (1.0 - 1e-6)
    s.prev_joint = np.where(np.isfinite(joints), joints, s.prev_joint)
    for i in np.flatnonzero((bad_step | frozen) & ~s.joint_flagged):
        s.joint_flagged[i] = True
        kind = ("encoder" if i < n else "joint_torque")
        why = (f"a step of {step[i]:.1f} x v_max dt" if bad_step[i]
               else f"bit-identical for {t - s.joint_changed_at[i]:.3f} s")
        _start_fade(s, t)
        event(f"{kind}_{'jump' if bad_step[i] else 'frozen'}", core.joint_names[i % n], why,
              "fade")


def _track_range(lo, hi, x, start, on) -> None:
    """Per joint: [lo, hi] restarts at x where ``start``, widens with x where ``on``."""
    lo[start] = hi[start] = x[start]
    lo[on] = np.minimum(lo[on], x[on])
    hi[on] = np.maximum(hi[on], x[on])


def check_servos(core, s, inp, event) -> None:
    """Servo tracking: the measured torque against the PD law of the command sent."""
    if core.K is None or inp.command is None or inp.joint_velocity is None:
        return
    c, n, t = core.config, len(core.K), inp.t
    theta, rate = inp.joint_position, inp.joint_velocity
    theta_cmd, tau = inp.command[:n], inp.joint_torque
    law = np.clip(core.K * (theta_cmd - theta) + core.D * (inp.command[n:] - rate),
                  -core.effort, core.effort)
    residual = np.abs(tau - law)
    # A simulator that reads the torque of the step's start and the encoders of its end
    # (MuJoCo) differs from the law by the step's motion: K |rate| dt is allowed for.
    tolerance = c.servo_residual_fraction * core.effort + core.K * np.abs(rate) * core.dt
    # Non-finite readings are the encoder / torque checks' (fade), not a servo's fault.
    bad = (residual > tolerance) & np.isfinite(residual)
    start = bad & np.isnan(s.servo_since)
    s.servo_since[start] = t
    s.servo_since[~bad] = math.nan
    held = theta + (tau + core.D * rate) / core.K   # the command its law is obeying
    for lo, hi, x in ((s.held_lo, s.held_hi, held), (s.cmd_lo, s.cmd_hi, theta_cmd)):
        _track_range(lo, hi, x, start, bad)
    late = bad & (t - s.servo_since >= c.servo_s - 1e-9) & ~s.servo_flagged
    for i in np.flatnonzero(late):
        s.servo_flagged[i] = True
        event(*_servo_fault(core, s, int(i), float(tau[i]), float(law[i])),
              f"measured torque {tau[i]:.1f} N m vs its servo law {law[i]:.1f} N m for "
              f"{t - s.servo_since[i]:.3f} s", "safe_stop")
        s.safe_stop = True
        _start_fade(s, t)


def _servo_fault(core, s, i: int, tau: float, law: float) -> tuple[str, str]:
    """(what, target) of a servo that does not follow its law: stuck if the command its
    law obeys stood still while the sent one moved; capped if its torque stays under
    the law's, in its direction, below the effort (it saturates lower); else not
    tracking."""
    name = core.joint_names[i]
    if s.held_hi[i] - s.held_lo[i] < 0.5 * (s.cmd_hi[i] - s.cmd_lo[i]):
        return "servo_stuck", name
    if tau * law > 0 and abs(tau) < abs(law) and abs(tau) < core.effort[i] * (1 - 1e-6):
        return "servo_effort_capped", name
    return "servo_not_tracking", name


def check_weight(core, s, inp, event) -> None:
    """|sum of measured normal forces - m g| above the tolerance for weight_s: reported."""
    c = core.config
    fz = inp.force_W[:, 2][np.isfinite(inp.force_W[:, 2])]
    total = float(fz.sum())
    if abs(total - core.weight_n) <= c.weight_tolerance * core.weight_n:
        s.weight_since, s.weight_reported = math.nan, False
        return
    if math.isnan(s.weight_since):
        s.weight_since = inp.t
    if inp.t - s.weight_since >= c.weight_s - 1e-9 and not s.weight_reported:
        s.weight_reported = True
        event("weight_mismatch", "contacts", f"sum of measured normal forces "
              f"{total:.0f} N vs weight {core.weight_n:.0f} N for "
              f"{inp.t - s.weight_since:.3f} s", "report")


def check_free(core, s, inp, slot, event) -> None:
    """Impact guard: a free effector under command that hits something. With a twist
    command, the measured force opposing the commanded motion counts (a carried load
    pulls across it: far_reach's 9 kg under a forward twist); with a pose command
    only (no direction here), the force's magnitude."""
    c, k = core.config, slot.index
    v = inp.velocity[6 * k + 3:6 * k + 6]
    commanded = bool(np.any(inp.velocity[6 * k:6 * k + 6] != 0.0)) or bool(
        inp.pose_active[k])
    if s.stopped[k] and not commanded:
        s.stopped[k] = False   # the operator's command ended: re-armed
    if inp.enabled[k] or s.dropped[k] or s.stopped[k] or not commanded:
        return
    f_W = inp.force_W[k]
    if not np.isfinite(f_W).all():
        return
    speed = float(np.linalg.norm(v))
    f = -float(f_W @ v) / speed if speed > 0 else float(np.linalg.norm(f_W))
    if f > c.impact_n:
        s.stopped[k] = True
        event("impact", slot.name, f"{f:.1f} N against the commanded motion > "
              f"{c.impact_n:.0f} N on a free effector", "stop_command")

def check_request(core, s, inp, slot, event) -> None:
    """Contact guard: an enable must meet a measured contact; ended pushes clear."""
    c, k, t = core.config, slot.index, inp.t
    if s.push_ended[k] and (not inp.enabled[k] or (
            inp.push_mode[k] < 0.5 and inp.lambda_d[slot.normal] <= c.touch_n + 1.0)):
        s.push_ended[k] = False
    if inp.contact_desired[k] <= 0.5:
        s.request_at[k], s.refused[k] = math.nan, False
        return
    if s.refused[k] or s.request_at[k] == math.inf:
        return   # refused, or confirmed: until the request changes
    if not core.free_sensed[k]:
        s.request_at[k] = math.inf
        event("contact_unchecked", slot.name, "no F/T sensor: a free effector's "
              "wrench is not measured (estimated from the joint torques only once in "
              "contact); the enable is accepted unchecked", "report")
        return
    if math.isnan(s.request_at[k]):
        s.request_at[k] = t
    r = inp.read[slot.wrench]
    if not s.dropped[k] and np.isfinite(r).all() and r[-1] >= c.confirm_n:
        s.request_at[k] = math.inf
    elif t - s.request_at[k] >= c.confirm_timeout_s - 1e-9:
        s.refused[k] = True
        event("contact_refused", slot.name, f"normal force {r[-1]:.1f} N < "
              f"{c.confirm_n:.0f} N {t - s.request_at[k]:.3f} s after the enable",
              "refuse_contact")
