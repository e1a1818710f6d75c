"""Health monitor logic (issue 21): checks of the sensors, the servos and the QP status,
and the policy that answers each fault. Pure numpy; the LeafSystem around it is
:class:`seiko_drake.systems.health.HealthMonitor` (docs/scenarios.md#health-monitor-pipelinehealth).

Every 500 Hz tick :meth:`HealthCore.step` reads what the pipeline reads (the ReadModel's
wrenches, the raw F/T readings, the encoders and joint torques), the servo command sent,
the Controller's flexible-model wrenches ``lambda_flex`` (its prediction of each
contact's wrench, eq. (5)), the Retargeting's ``lambda_d`` and contact state, the
operator's commands and both QPs' failure streaks. What each effector can sense comes
from the robot file (``wrench_source``): an F/T sensor (``ft_sensor``), and whether its
wrench is measured while it is free (``free_sensed``: an F/T, or a foot estimated from
the joint torques; a free hand without an F/T reads no wrench,
docs/decisions.md#free-feet-estimated). Checks and their policies (``HealthConfig``
holds every threshold):

===================  ==========================================  =======================
check                fault                                       policy (action)
===================  ==========================================  =======================
F/T finite           NaN / inf on one sensor                     ``drop_ft``, ``freeze``
F/T exact zeros      a loaded contact reads 0.0 x 6 (a dropout)  ``drop_ft``, ``freeze``
F/T frozen           loaded contact: the raw reading still       ``drop_ft``, ``freeze``
                     (bit-identical, or changes below
                     ``frozen_noise_fraction`` of the sensor's
                     noise) for ``frozen_s`` while the model's
                     normal force moved ``frozen_model_n``
flex limit           enabled contact: flex normal above the      ``drop_ft`` (the
                     contact's limit (the Retargeting's f_max)   feedback then pulls
                                                                 flex back to lambda_d)
F/T vs model         enabled contact, not being removed:         ``drop_ft``, ``freeze``
                     |read - flex| normal above ``mismatch_n``
                     + ``mismatch_fraction`` max(|read|, |flex|)
                     for ``mismatch_s``
F/T spike            enabled contact: one-tick |delta f| >        ``drop_ft``, ``freeze``
                     ``spike_n``
impact: a free      force against the commanded twist (or |f|   ``stop_command``
effector's F/T       with a pose command) > ``impact_n``          (the admittance complies)
contact enable       no normal force >= ``confirm_n`` within     ``refuse_contact``
                     ``confirm_timeout_s`` of the enable; an
                     effector not sensed while free: unchecked   ``report``
pushing on a         the pushing effector's F/T dropped          ``end_push`` (ramp to
dropped F/T                                                      ``touch_n``)
encoders/torques     a position step > ``joint_jump_factor``     ``fade`` (to the
                     v_max dt, or bit-identical for ``frozen_s``  Retargeting-only command)
                     (a torque at the effort limit: saturated)   and ``freeze``
servo tracking       |tau - servo law(command, encoders)| >      ``safe_stop``
                     ``servo_residual_fraction`` effort for
                     ``servo_s`` (stuck, or an effort cap)
sum of normals       |sum f_z - m g| > ``weight_tolerance`` m g  ``report``
                     for ``weight_s``
QP streak            ``qp_streak`` consecutive failures          ``safe_stop``
===================  ==========================================  =======================

``drop_ft``: the F/T is replaced in the feedback by the Controller's model of that
contact (``lambda_flex``; zero for a free effector, also for the admittance, whose
offset then stops moving), so the Controller's feedback (10) sees no error there; it
is readmitted after ``readmit_s`` of finite, moving readings. ``freeze``: the
Controller's feedback (10) on that contact is held (:meth:`HealthCore.feedback_hold`,
its ``feedback_hold`` input): lambda_flex follows lambda_d's rate and keeps the
correction it had integrated, until the F/T is readmitted; on ``fade`` every contact's
is held. ``fade``: the servo command fades over ``fade_s`` to the Retargeting's own
look-ahead command (the Retargeting-only variant, which reads no sensor).
``safe_stop``: ``fade`` plus every operator command stopped (no motion, pushes ended,
no contact request): the Retargeting's quasi-static posture (its QP keeps the
equilibrium (9g) of the contacts it has) is held. Each detection and action is an
event ``{t, what, target, why, action}``.
"""

import copy
import dataclasses
import math

import numpy as np

from seiko_drake.errors import ConfigError
from seiko_drake.health_checks import (check_free, check_joints, check_request,
                                       check_servos, check_weight)
from seiko_drake.layout import EffectorLayout

__all__ = ["HealthConfig", "HealthInput", "HealthState", "HealthCore", "ACTIONS"]

ACTIONS = ("drop_ft", "readmit_ft", "freeze", "stop_command", "refuse_contact", "end_push",
           "fade", "safe_stop", "report")


@dataclasses.dataclass
class HealthConfig:
    """Thresholds of the health monitor (``pipeline.health`` in a scenario)."""
    # Opt-in (docs/decisions.md#health-monitor-opt-in): on by default, its impact guard
    # stops the open-loop contact switch's foot descent at 40 N (the paper's comparison).
    enabled: bool = False
    frozen_s: float = 0.1            # a still reading this long: frozen ...
    frozen_model_n: float = 1.0      # ... while the flex model's normal moved this much
    frozen_noise_fraction: float = 0.1   # still: changes below this x the F/T noise std
    readmit_s: float = 0.2           # a dropped F/T plausible this long comes back
    mismatch_n: float = 40.0         # F/T vs flexible model, normal force (N) ...
    mismatch_fraction: float = 0.5   # ... + this fraction of max(|read|, |flex|) ...
    mismatch_s: float = 0.05         # ... for this long, from settle_s after the enable
    settle_s: float = 0.5            # a newly enabled contact's model starts at lambda_d
    # A free effector under command reading |f| above this has hit something: twice the
    # 20.4 N peak of wall_push's intended touch at 0.025 m/s (10 ms logs); the 0.5 m/s
    # impact of diagrams/faults/hand_impact.yaml reads 188 N in its first 10 ms.
    impact_n: float = 40.0
    # An enabled contact reading a one-tick |delta f| above this: a spike. Above the
    # 115 N physical transient of a sole when the hand hits the wall (hand_impact.yaml).
    spike_n: float = 400.0
    confirm_n: float = 5.0           # an enabled contact must read this normal force ...
    confirm_timeout_s: float = 0.5   # ... within this time of the enable
    touch_n: float = 15.0            # an ended push ramps lambda_d to this normal force
    push_time_constant_s: float = 0.5    # its rate: clamp((touch - lambda_n) / tc, +-max)
    push_max_rate_n_per_s: float = 10.0
    joint_jump_factor: float = 3.0   # encoder step > factor * v_max * dt: implausible
    weight_tolerance: float = 0.3    # |sum f_z - m g| > tolerance * m g ...
    weight_s: float = 0.5            # ... for this long: reported
    qp_streak: int = 25              # consecutive QP failures (50 ms at 500 Hz): safe stop
    fade_s: float = 1.0              # fade to the Retargeting-only command
    # A servo whose measured torque departs from its PD law (K (theta_cmd - theta) +
    # D (rate_cmd - rate), clamped to the effort) by this fraction of its effort for
    # servo_s does not do what it is sent (docs/decisions.md#servo-tracking-check).
    servo_residual_fraction: float = 0.05
    servo_s: float = 0.05

    def validate(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "enabled":
                if not isinstance(v, bool):
                    raise ConfigError(f"pipeline.health.enabled must be true/false, got {v!r}")
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"pipeline.health.{f.name} must be a finite number > 0, "
                                  f"got {v!r}")


@dataclasses.dataclass
class HealthInput:
    """One tick's inputs (stacked wrenches in the effector layout, ne per-effector)."""
    t: float
    read: np.ndarray             # (m) ReadModel contact-frame wrenches (may be NaN)
    force_W: np.ndarray          # (ne, 3) each effector's measured force, world frame
    lambda_flex: np.ndarray      # (m) the Controller's flexible-model wrenches
    enabled: np.ndarray          # (ne) bool, the Retargeting's contact set
    disabling: np.ndarray        # (ne) bool, contacts being removed (unloading)
    integrating: bool            # the Controller's feedback is running
    joint_position: np.ndarray   # (n)
    joint_torque: np.ndarray     # (n)
    velocity: np.ndarray         # (6 ne) the operator's twists
    pose_active: np.ndarray      # (ne) bool
    contact_desired: np.ndarray  # (ne) 1 / 0 / -1
    push_mode: np.ndarray        # (ne) bool
    lambda_d: np.ndarray         # (m) the Retargeting's desired wrenches
    qp_streak: int               # max consecutive failures of the two QPs
    raw_ft: np.ndarray | None = None          # (6 ne) raw F/T readings (NaN: no sensor)
    joint_velocity: np.ndarray | None = None  # (n) encoder rates
    command: np.ndarray | None = None         # (2n) the servo command sent [theta; rate]


@dataclasses.dataclass
class HealthState:
    """What the monitor remembers between ticks (times in s, NaN = not started)."""
    prev_read: np.ndarray        # (m) last reading
    dropped: np.ndarray          # (ne) bool: the F/T is out of the feedback
    good_since: np.ndarray       # (ne) plausible since (for readmission)
    mismatch_since: np.ndarray   # (ne)
    enabled_at: np.ndarray       # (ne) when the contact entered the contact set
    stopped: np.ndarray          # (ne) bool: command stopped after an impact
    request_at: np.ndarray       # (ne) time of a pending enable request
    refused: np.ndarray          # (ne) bool: enable refused while it is requested
    push_ended: np.ndarray       # (ne) bool
    prev_joint: np.ndarray       # (2n) last [position; torque]
    joint_changed_at: np.ndarray  # (2n)
    joint_flagged: np.ndarray    # (2n) bool: reported once
    hold: np.ndarray             # (ne) bool: the Controller's feedback held (frozen)
    prev_raw: np.ndarray         # (6 ne) last raw F/T reading
    still_since: np.ndarray      # (ne) the raw reading last moved (above the noise)
    flex_lo: np.ndarray          # (ne) flex normal's range since still_since
    flex_hi: np.ndarray
    servo_since: np.ndarray      # (n) servo residual above threshold since (NaN: not)
    held_lo: np.ndarray          # (n) range of the command the servo acts on (its
    held_hi: np.ndarray          # law solved for theta_cmd, rate 0) since servo_since
    cmd_lo: np.ndarray           # (n) range of the command sent since servo_since
    cmd_hi: np.ndarray
    servo_flagged: np.ndarray    # (n) bool
    weight_since: float = math.nan
    weight_reported: bool = False
    fade_from: float = math.nan  # start time of the fade
    safe_stop: bool = False
    initialized: bool = False


class HealthCore:
    """The checks and policies (see the module docstring) for one effector layout."""

    def __init__(self, layout: EffectorLayout, *, weight_n: float,
                 velocity_limit: np.ndarray, config: HealthConfig | None = None,
                 dt: float = 0.002, joint_names=None, effort_limit=None,
                 normal_max=None, stiffness=None, damping=None, ft_sensor=None,
                 free_sensed=None, ft_noise_std: float = 0.0):
        """``stiffness``, ``damping`` (n): the servos' K and D (None: no servo check);
        ``ft_sensor`` (ne bool): the effector has an F/T (default all); ``free_sensed``
        (ne bool): its wrench is measured while free (default: ``ft_sensor``);
        ``ft_noise_std``: the F/T force noise std (N; 0: unknown or noise-free)."""
        self.layout = layout
        self.config = config if config is not None else HealthConfig()
        self.config.validate()
        self.weight_n = float(weight_n)
        self.v_max = np.asarray(velocity_limit, dtype=float)
        self.dt = float(dt)
        # Each contact's normal-force limit (the Retargeting's f_max, its cone (9)).
        self.normal_max = (np.full(layout.count, np.inf) if normal_max is None
                           else np.asarray(normal_max, dtype=float))
        # A torque reading at the effort limit is a saturated servo, not a frozen sensor.
        self.effort = (np.full(len(self.v_max), np.inf) if effort_limit is None
                       else np.asarray(effort_limit, dtype=float))
        self.joint_names = (list(joint_names) if joint_names is not None
                            else [f"joint {i}" for i in range(len(self.v_max))])
        self.K = None if stiffness is None else np.asarray(stiffness, dtype=float)
        self.D = (None if self.K is None else np.zeros_like(self.K) if damping is None
                  else np.asarray(damping, dtype=float))
        self.ft_sensor = (np.ones(layout.count, bool) if ft_sensor is None
                          else np.asarray(ft_sensor, dtype=bool))
        self.free_sensed = (self.ft_sensor.copy() if free_sensed is None
                            else np.asarray(free_sensed, dtype=bool))
        self.ft_noise_std = float(ft_noise_std)

    def initial_state(self) -> HealthState:
        ne, m, n = self.layout.count, self.layout.wrench_size, len(self.v_max)
        nan = np.full(ne, np.nan)
        return HealthState(
            prev_read=np.zeros(m), dropped=np.zeros(ne, bool),
            good_since=nan.copy(), mismatch_since=nan.copy(), enabled_at=np.zeros(ne),
            stopped=np.zeros(ne, bool),
            request_at=nan.copy(), refused=np.zeros(ne, bool),
            push_ended=np.zeros(ne, bool), prev_joint=np.zeros(2 * n),
            joint_changed_at=np.zeros(2 * n), joint_flagged=np.zeros(2 * n, bool),
            hold=np.zeros(ne, bool), prev_raw=np.zeros(6 * ne), still_since=np.zeros(ne),
            flex_lo=nan.copy(), flex_hi=nan.copy(), servo_since=np.full(n, np.nan),
            held_lo=np.zeros(n), held_hi=np.zeros(n), cmd_lo=np.zeros(n),
            cmd_hi=np.zeros(n),
            servo_flagged=np.zeros(n, bool))

    # -- outputs (functions of the state and this tick's inputs) -----------------------
    def feedback_wrench(self, s: HealthState, read, lambda_flex, enabled) -> np.ndarray:
        """The wrenches the feedback reads: a dropped or non-finite F/T replaced by the
        flexible model's (zero for a free effector)."""
        out = np.array(read, dtype=float)
        for slot in self.layout:
            sl = slot.wrench
            if s.dropped[slot.index] or not np.isfinite(out[sl]).all():
                out[sl] = lambda_flex[sl] if enabled[slot.index] else 0.0
        return out

    def trusted(self, s: HealthState, read) -> np.ndarray:
        """(ne) bool: the F/T reading may be used (for the admittance)."""
        return np.array([not s.dropped[k] and bool(np.isfinite(read[sl.wrench]).all())
                         for k, sl in enumerate(self.layout)])

    def commands(self, s: HealthState, velocity, pose_active, contact_desired, push_mode,
                 push_rate, lambda_d) -> tuple:
        """The operator's commands after the guards: (velocity, pose_active,
        contact_desired, push_mode, push_rate)."""
        c = self.config
        ne = self.layout.count
        v = np.array(velocity, dtype=float).reshape(ne, 6)
        active = np.array(pose_active, dtype=float)
        desired = np.array(contact_desired, dtype=float)
        mode = np.array(push_mode, dtype=float)
        rate = np.array(push_rate, dtype=float)
        stop = s.stopped | s.safe_stop
        v[stop] = 0.0
        active[stop] = 0.0
        desired[s.refused] = 0.0
        if s.safe_stop:
            desired[:] = -1.0
        for slot in self.layout:
            k = slot.index
            if s.push_ended[k] or (s.safe_stop and mode[k] > 0.5):
                lam_n = float(lambda_d[slot.normal])
                mode[k] = 1.0
                rate[k] = float(np.clip((c.touch_n - lam_n) / c.push_time_constant_s,
                                        -c.push_max_rate_n_per_s, c.push_max_rate_n_per_s))
        return v.reshape(6 * ne), active, desired, mode, rate

    def feedback_hold(self, s: HealthState) -> np.ndarray:
        """(ne) bool: contacts whose feedback (10) the Controller holds (``freeze``)."""
        if not math.isnan(s.fade_from):
            return np.ones(self.layout.count, bool)
        return s.hold.copy()

    def fade_ratio(self, s: HealthState, t: float) -> float:
        """0: the Controller's command; 1: the Retargeting-only command."""
        if math.isnan(s.fade_from):
            return 0.0
        return float(np.clip((t - s.fade_from) / self.config.fade_s, 0.0, 1.0))

    # -- the checks (one tick) ---------------------------------------------------------
    def step(self, s: HealthState, inp: HealthInput) -> tuple[HealthState, list[dict]]:
        """The next state and this tick's events (dicts: t, what, target, why, action)."""
        s = copy.deepcopy(s)
        events: list[dict] = []
        joints = np.concatenate([inp.joint_position, inp.joint_torque])
        if not s.initialized:
            s.prev_read = np.where(np.isfinite(inp.read), inp.read, 0.0)
            s.still_since[:] = inp.t
            if inp.raw_ft is not None:
                s.prev_raw = np.where(np.isfinite(inp.raw_ft), inp.raw_ft, 0.0)
            s.prev_joint, s.joint_changed_at[:] = joints.copy(), inp.t
            s.initialized = True
            return s, events

        def event(what, target, why, action):
            events.append({"t": round(float(inp.t), 4), "what": what, "target": target,
                           "why": why, "action": action})

        fading = not math.isnan(s.fade_from)
        for slot in self.layout:
            check_request(self, s, inp, slot, event)
            self._check_ft(s, inp, slot, event)
            check_free(self, s, inp, slot, event)
            r = inp.read[slot.wrench]
            if np.isfinite(r).all():
                s.prev_read[slot.wrench] = r
        check_joints(self, s, inp.t, joints, event)
        check_servos(self, s, inp, event)
        check_weight(self, s, inp, event)
        if inp.qp_streak >= self.config.qp_streak and not s.safe_stop:
            s.safe_stop = True
            if math.isnan(s.fade_from):
                s.fade_from = inp.t
            event("qp_failures", "qp", f"{inp.qp_streak} consecutive QP failures",
                  "safe_stop")
        if not fading and not math.isnan(s.fade_from):
            event("integrators_frozen", "controller", "faded to the Retargeting-only "
                  "command: the feedback (10) of every contact is held", "freeze")
        return s, events

    def _raw_still(self, s: HealthState, inp: HealthInput, slot) -> float:
        """How long the effector's reading has been still (0 while it moves). The raw
        F/T (sensor frame) where there is one, else the ReadModel's reading; still: no
        component changed by more than frozen_noise_fraction x the F/T noise std (0:
        bit-identical). The flex model's normal-force range over that time is kept."""
        c, k, t = self.config, slot.index, inp.t
        rows = slice(6 * k, 6 * k + 6)
        if inp.raw_ft is not None and self.ft_sensor[k] and np.isfinite(
                inp.raw_ft[rows]).all():
            r, prev = inp.raw_ft[rows], s.prev_raw[rows].copy()
            s.prev_raw[rows] = r
        else:
            r, prev = inp.read[slot.wrench], s.prev_read[slot.wrench]
        tol = c.frozen_noise_fraction * self.ft_noise_std
        n_flex = float(inp.lambda_flex[slot.normal])
        if np.any(np.abs(r - prev) > tol) or (tol == 0.0 and not np.array_equal(r, prev)) \
                or math.isnan(s.flex_lo[k]):
            s.still_since[k] = t
            s.flex_lo[k] = s.flex_hi[k] = n_flex
            return 0.0
        s.flex_lo[k], s.flex_hi[k] = min(s.flex_lo[k], n_flex), max(s.flex_hi[k], n_flex)
        return t - s.still_since[k]

    def _ft_fault(self, s: HealthState, inp: HealthInput, slot) -> str | None:
        """Why the effector's reading is implausible this tick (None: plausible)."""
        c, k, t = self.config, slot.index, inp.t
        r, prev = inp.read[slot.wrench], s.prev_read[slot.wrench]
        if not inp.enabled[k] or math.isnan(s.enabled_at[k]):
            s.enabled_at[k] = t if inp.enabled[k] else math.nan
        if not np.isfinite(r).all():
            return "ft_nonfinite: the reading is not finite"
        still = self._raw_still(s, inp, slot)
        # A loaded contact (enabled, not an unconfirmed request) never reads exact zeros
        # nor bit-identical values; a free effector (noise-free simulation) reads 0.0.
        if not inp.enabled[k] or np.isfinite(s.request_at[k]):
            s.mismatch_since[k] = math.nan
            return None
        if not np.any(r) and self.ft_sensor[k]:
            return "ft_dropout: all components read exactly 0 on a loaded contact"
        moved = s.flex_hi[k] - s.flex_lo[k]
        if still >= c.frozen_s - 1e-9 and moved >= c.frozen_model_n:
            return (f"ft_frozen: still for {still:.3f} s while the flexible model's normal "
                    f"force moved {moved:.1f} N")
        if not inp.integrating:
            s.mismatch_since[k] = math.nan
            return None
        f, f_prev = r[-3:], prev[-3:]
        if np.linalg.norm(f - f_prev) > c.spike_n:
            return f"ft_spike: |delta f| = {np.linalg.norm(f - f_prev):.0f} N in one tick"
        n_read, n_flex = float(r[-1]), float(inp.lambda_flex[slot.normal])
        if n_flex > self.normal_max[k]:
            return (f"flex_limit: flexible-model normal force {n_flex:.1f} N above the "
                    f"contact's limit {self.normal_max[k]:.0f} N")
        if inp.disabling[k] or t - s.enabled_at[k] < c.settle_s - 1e-9:
            # An unloading contact's measured force lags its model's (contact_switch's
            # right foot: 132 N read, 60 N modelled at 10.35 s), and a newly enabled
            # one's model starts from lambda_d (its re-enabled right foot: 40.5 N read,
            # 0.1 N modelled, 50 ms after the enable at 23.0 s): not sensor faults.
            s.mismatch_since[k] = math.nan
            return None
        # Relative to the larger of the two: an unmodelled load the feedback (10)
        # compensates separates them both ways (docs/decisions.md#model-mismatch-tolerance).
        tolerance = c.mismatch_n + c.mismatch_fraction * max(abs(n_flex), abs(n_read))
        if abs(n_read - n_flex) <= tolerance:
            s.mismatch_since[k] = math.nan
            return None
        if math.isnan(s.mismatch_since[k]):
            s.mismatch_since[k] = t
        if t - s.mismatch_since[k] >= c.mismatch_s - 1e-9:
            return (f"ft_model_mismatch: normal force {n_read:.1f} N, flexible model "
                    f"{n_flex:.1f} N, for {t - s.mismatch_since[k]:.3f} s")
        return None

    def _check_ft(self, s: HealthState, inp: HealthInput, slot, event) -> None:
        k = slot.index
        fault = self._ft_fault(s, inp, slot)
        if fault is None:
            if s.dropped[k]:
                if math.isnan(s.good_since[k]):
                    s.good_since[k] = inp.t
                if inp.t - s.good_since[k] >= self.config.readmit_s - 1e-9:
                    s.dropped[k], s.good_since[k], s.hold[k] = False, math.nan, False
                    event("ft_readmitted", slot.name, f"plausible for "
                          f"{self.config.readmit_s:.3f} s", "readmit_ft")
            return
        s.good_since[k] = math.nan
        if s.dropped[k]:
            return
        what, why = fault.split(": ", 1)
        s.dropped[k] = True
        event(what, slot.name, why, "drop_ft")
        # The Controller's integrator on this contact stops (but a wound-up model,
        # flex_limit, is pulled back to lambda_d by the feedback on lambda_flex).
        s.hold[k] = what != "flex_limit"
        if s.hold[k]:
            event("integrators_frozen", slot.name, "the Controller's feedback (10) on "
                  "this contact is held while its F/T is dropped", "freeze")
        if inp.push_mode[k] > 0.5 and inp.enabled[k] and not s.push_ended[k]:
            s.push_ended[k] = True
            event("push_ended", slot.name, f"its F/T is dropped ({what}): lambda_d "
                  f"ramps to {self.config.touch_n:.0f} N", "end_push")
