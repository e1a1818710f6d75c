"""SEIKO Retargeting (paper QP (9), Sec. III; docs/algorithm.md#retargeting).

Each 2 ms tick turns operator commands (effector velocities, optional absolute poses,
contact switch requests, pushing-mode normal-force rates) into a new desired quasi-static
state (q_d, lambda_d, tau_d) that satisfies, at first order:

- equilibrium of the floating base (9g): g(q) - S tau - J^T lambda has zero base rows;
- enabled contacts fixed (9h), joint position (9i), velocity (9l), torque (9j) limits,
  contact stability (9k: unilaterality, friction pyramid, CoP box, yaw torque) and
  wrench-rate limits (9m), all hard;
- costs: free-effector poses (9b), posture (9c), torques (9d), wrenches (9e), joint-rate
  and centroidal-momentum regularisation (9f).

The decision variables are rates: x = [u; w], u in R^nv the tangent velocity of q_d
(Drake's v coordinates) and w the rate of the stacked wrenches of ALL the effectors of
the layout (seiko_drake.layout); a disabled effector's w is bounded to zero, so sizes
never change. Torques are eliminated through the joint rows of the linearised
equilibrium:

    S tau_next = b + dt (A_q u + A_lambda w),  A_q = D(q, lambda), A_lambda = -J^T,
    b = g(q) - J^T lambda.

QP (9) is the list of terms of :meth:`SeikoRetargetingCore._make_terms`
(seiko_drake.terms). The state is a :class:`RetargetingState` of plain numpy arrays (a
LeafSystem keeps it as discrete state, see seiko_drake.systems.retargeting);
:meth:`SeikoRetargetingCore.step` is a pure function state -> state.
"""

import dataclasses
import math
import time
import typing
from typing import Sequence

import numpy as np

from seiko_drake import compiled as compiled_kernels
from seiko_drake import se3
from seiko_drake import terms as T
from seiko_drake.contact_cones import ContactConeParams
from seiko_drake.contacts import make_contacts, pose_row
from seiko_drake.errors import ConfigError, InputError
from seiko_drake.filters import (
    CommandFilterConfig, CommandProcessor, PushForceConfig, PushForceFilter, pose,
)
from seiko_drake.layout import EffectorLayout, default_layout
from seiko_drake.model import WholeBodyModel
from seiko_drake.qp import (
    DenseQp, InitialQpDiagnostics, QpDiagnostics, QpResult, kDiagnosticsSize,
)
from seiko_drake.state import Field, StateCodec
from seiko_drake.static_solve import solve_static_equilibrium
from seiko_drake.surfaces import ContactSurfaces
from seiko_drake.terms import QpAssembly, assemble
from seiko_drake.terms.kernel import RetargetingKernel, check_assembly
from seiko_drake.terms.retargeting import base_tilt_error
from seiko_drake.timing import LOOKAHEAD_S, PERIOD_S

__all__ = ["RetargetingConfig", "RetargetingCommand", "RetargetingState", "TickInfo",
           "SeikoRetargetingCore"]



@dataclasses.dataclass
class RetargetingConfig:
    """Weights, limits and thresholds; default robot's (docs/algorithm.md#retargetingconfig)."""
    solver: str = "daqp"                   # or "clarabel" (reference), "osqp", ...
    derivative: str = "closed_form"        # or "autodiff" (the slow reference path)
    # QP (9) filled by one compiled kernel, or "terms" (the term objects, the reference;
    # seiko_drake.terms.kernel)
    assembly: str = "compiled"
    # Costs, paper (9b)-(9e) (docs/algorithm.md#retargeting-costs).
    momentum_weight: float = 1e-6
    joint_rate_weight: float = 1000.0
    posture_weight: float = 10.0
    posture_clamp_rad: float = math.radians(10.0)
    # An addition to QP (9): the pelvis kept upright (0: off, the paper's QP;
    # docs/decisions.md#base-tilt-task).
    base_tilt_weight: float = 0.0
    # An addition to QP (9): after a contact is removed the posture target (9c) is the
    # posture of that tick, then returns to the reset posture at this rate per joint
    # (rad/s; 0: off, the paper's fixed target; docs/decisions.md#posture-return).
    posture_return_rate: float = 0.0
    # With posture_return_rate > 0: the base tilt task's target restarts at the tilt of
    # a removal's tick too, and returns to upright at that rate (docs/decisions.md#posture-return).
    tilt_return: bool = False
    # An addition to QP (9): after a contact is removed, weight |u - u_prev|^2 on the
    # plan's velocity (its acceleration), fading linearly to 0 over removal_smoothing_s
    # (0: off; docs/decisions.md#removal-smoothing).
    removal_smoothing_weight: float = 0.0
    removal_smoothing_s: float = 2.0
    # An addition to the paper's removal: a disabling contact whose planned normal force
    # has reached zero is removed only once its measured normal force (the wrench
    # filter's, RetargetingCommand.lambda_measured) is at most this (N; 0: off, removed
    # at the plan's zero as in the paper), or after unload_timeout_s of waiting, which
    # is counted (docs/decisions.md#removal-waits-for-the-measured-unload).
    foot_unload_n: float = 0.0
    hand_unload_n: float = 0.0
    unload_timeout_s: float = 10.0
    foot_position_weight: float = 1e5
    foot_orientation_weight: float = 1e4
    hand_position_weight: float = 5e3
    hand_orientation_weight: float = 1e2
    pose_clamp_m: float = 0.04
    pose_clamp_rad: float = math.radians(10.0)
    arm_torque_weight: float = 5e-3
    other_torque_weight: float = 2e-5
    plane_wrench_weights: typing.List[float] = dataclasses.field(
        default_factory=lambda: [1.0, 1.0, 1.0, 1.0, 1.0, 0.01])   # (tau, f); normal / 100
    point_wrench_weights: typing.List[float] = dataclasses.field(
        default_factory=lambda: [1.0, 1.0, 0.01])
    foot_enabled_scale: float = 0.002
    hand_enabled_scale: float = 0.005
    disabling_scale: float = 1e4
    push_scale: float = 1e4
    # Limits, paper (9i)-(9m) (docs/algorithm.md#retargeting-constraints).
    velocity_ratio: float = 0.2            # of the URDF joint velocity
    torque_limit_ratio: float = 0.65       # hard |tau| bound (9j), of the URDF effort
    mu: float = 0.6
    cop_x: float = 0.04
    cop_y: float = 0.03
    foot_normal_min: float = 100.0
    foot_normal_max: float = 1000.0
    hand_normal_min: float = 10.0
    hand_normal_max: float = 150.0
    foot_force_rate: float = 60.0          # N/s per axis
    foot_torque_rate: float = 2.4          # N m/s per axis (0.04 * 60)
    hand_force_rate: float = 10.0          # N/s per axis
    # Addition to the paper: a switched contact's normal-force rate changes by at most
    # this much per second (0 turns it off; terms.SwitchingRateBounds,
    # docs/decisions.md#smooth-contact-switch-ramp).
    foot_force_accel: float = 120.0        # N/s^2 (0.5 s to reach 60 N/s)
    hand_force_accel: float = 100.0        # N/s^2 (the push filter's acceleration limit)
    # An addition to the above: a disabling contact's tangential forces and torques
    # ramp the same way (accelerations scaled by their rate limits over the normal's).
    # Off (False): they start at their full rate, a joint-velocity step of the plan at
    # every removal's start (docs/decisions.md#smooth-ramp-on-every-axis).
    switch_all_axes: bool = False
    # Timing (docs/algorithm.md#start-up).
    startup_ramp_s: float = 2.0
    # Contact-removal diagnostics: a disabling contact whose normal force falls slower
    # than this fraction of its rate limit for longer than stall_time_s is "stalled".
    stall_rate_fraction: float = 0.25
    stall_time_s: float = 1.0
    command: CommandFilterConfig = dataclasses.field(default_factory=CommandFilterConfig)
    push: PushForceConfig = dataclasses.field(default_factory=PushForceConfig)

    def validate(self, dt: float = PERIOD_S) -> None:
        """Raises ConfigError naming the first bad field (its nested command and push
        filter configs checked for the pipeline period dt)."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"RetargetingConfig.{f.name} must be a finite number >= 0, "
                                  f"got {v!r}")
        for name in ("command", "push"):
            try:
                getattr(self, name).validate(dt)
            except ConfigError as e:
                raise ConfigError(f"RetargetingConfig.{name}: {e}") from e
        if self.derivative not in ("closed_form", "autodiff"):
            raise ConfigError(f"RetargetingConfig.derivative must be 'closed_form' or "
                              f"'autodiff', got {self.derivative!r}")
        check_assembly("RetargetingConfig", self.assembly)
        if len(self.plane_wrench_weights) != 6 or len(self.point_wrench_weights) != 3:
            raise ConfigError("RetargetingConfig: plane_wrench_weights needs 6 entries and "
                              "point_wrench_weights 3")


@dataclasses.dataclass
class RetargetingCommand:
    """One tick of operator input (all in the world frame of the Retargeting model), one
    row per effector of the layout (ne effectors).

    velocity: (ne, 6) effector twists [w; v]; admittance: (ne, 6) added for free effectors.
    pose: (ne, 4, 4) absolute target poses, used where pose_active.
    contact_desired: (ne,) 1 = wants contact, 0 = wants free, NaN = no request.
    push: (ne,) pushing-mode flags; push_rate: (ne,) normal-force rate commands (N/s).
    lambda_measured: (m,) the measured wrenches (the wrench filter's lambda_filtered),
    read only by a removal that waits for the measured unload; None: not measured.
    """
    velocity: np.ndarray
    admittance: np.ndarray
    pose: np.ndarray
    pose_active: np.ndarray
    contact_desired: np.ndarray
    push: np.ndarray
    push_rate: np.ndarray
    lambda_measured: np.ndarray | None = None

    @staticmethod
    def zero(count: int | None = None) -> "RetargetingCommand":
        """No command for ``count`` effectors (default: the default robot's)."""
        ne = default_layout().count if count is None else int(count)
        return RetargetingCommand(
            velocity=np.zeros((ne, 6)), admittance=np.zeros((ne, 6)),
            pose=np.tile(np.eye(4), (ne, 1, 1)), pose_active=np.zeros(ne, dtype=bool),
            contact_desired=np.full(ne, np.nan), push=np.zeros(ne, dtype=bool),
            push_rate=np.zeros(ne))


@dataclasses.dataclass
class RetargetingState:
    q: np.ndarray                # q_d (nq)
    u: np.ndarray                # last tangent rate of q_d (nv), the "model velocity"
    lam: np.ndarray              # lambda_d, stacked (m), zero for disabled effectors
    w: np.ndarray                # last wrench rate (m)
    tau: np.ndarray              # tau_d (n)
    enabled: np.ndarray          # (ne,) bool
    disabling: np.ndarray        # (ne,) bool: a removal in progress
    pushing: np.ndarray          # (ne,) bool: pushing mode
    f_min: np.ndarray            # (ne,) current minimum normal force (raised progressively)
    contact_target: np.ndarray   # (ne, 12) pose stored at enabling: R (9, row-major), p (3)
    contact_frame: np.ndarray    # (ne, 9) R_MC of a point contact, chosen at enabling from
    #                              the touched surface (seiko_drake.surfaces); planes: I
    push_target: np.ndarray      # (m,) lambda target while pushing
    push_filter: np.ndarray      # (ne, PushForceFilter.state_size)
    command: np.ndarray          # (ne, CommandProcessor.state_size)
    posture_target: np.ndarray   # theta_target (n): the joint posture at reset (with
    #                              posture_return_rate > 0: reset to theta at a removal,
    #                              then back towards posture_reset)
    posture_reset: np.ndarray    # (n,) the joint posture at reset
    smoothing: np.ndarray        # (1,) removal smoothing left, 1 at a removal -> 0
    tilt_target: np.ndarray      # (3,) the base tilt the tilt task holds (rotation vector
    #                              taking z_B to z_W, world): 0 (upright), or with
    #                              tilt_return the tilt at a removal, then back to 0 at
    #                              posture_return_rate
    ramp: np.ndarray             # (1,) start-up ratio, 0 -> 1 over startup_ramp_s
    projection: np.ndarray       # (1,) |dlambda| of the last base-equilibrium projection
    stall_time: np.ndarray       # (ne,) how long a disabling contact has not unloaded
    unload_wait: np.ndarray      # (ne,) how long a planned-unloaded contact has waited
    #                              for its measured unload (foot_unload_n, hand_unload_n)
    unload_timeouts: np.ndarray  # (ne,) removals made by unload_timeout_s, not the unload
    diagnostics: np.ndarray      # QP diagnostics (seiko_drake.qp)

    def copy(self) -> "RetargetingState":
        # The fields in order (a dataclass's __dict__ keeps them in __init__ order; no
        # dataclasses.fields per tick).
        return RetargetingState(*[v.copy() for v in self.__dict__.values()])


def _state_fields(m: WholeBodyModel, layout: EffectorLayout) -> list[Field]:
    ne, nw = layout.count, layout.wrench_size
    cs, ps = CommandProcessor.state_size, PushForceFilter.state_size
    return [Field("q", m.nq), Field("u", m.nv), Field("lam", nw), Field("w", nw),
            Field("tau", m.n), Field("enabled", ne, flag=True),
            Field("disabling", ne, flag=True), Field("pushing", ne, flag=True),
            Field("f_min", ne), Field("contact_target", 12 * ne, (ne, 12)),
            Field("contact_frame", 9 * ne, (ne, 9)),
            Field("push_target", nw), Field("push_filter", ps * ne, (ne, ps)),
            Field("command", cs * ne, (ne, cs)), Field("posture_target", m.n),
            Field("posture_reset", m.n), Field("smoothing", 1),
            Field("tilt_target", 3), Field("ramp", 1), Field("projection", 1),
            Field("stall_time", ne), Field("unload_wait", ne), Field("unload_timeouts", ne),
            Field("diagnostics", kDiagnosticsSize)]


@dataclasses.dataclass
class TickInfo:
    """What one tick did (for outputs, logs and tests)."""
    success: bool
    status: str
    message: str
    x: np.ndarray               # the applied (clamped, ramped) rates [u; w]
    base_residual: np.ndarray   # base rows of the equilibrium at the new state (6,)
    removed: list               # effectors whose contact was removed this tick
    stalled: np.ndarray         # (ne,) disabling contacts that do not unload
    targets: np.ndarray         # (ne, 4, 4) effector target poses used by the costs


class RetargetingQpContext:
    """What the Retargeting's QP terms read for one tick (seiko_drake.terms.retargeting)."""
    __slots__ = ("s", "targets", "theta", "model", "contacts", "J_W", "R_E", "p_E",
                 "A_J", "b_J", "eq_A", "eq_b", "enabled", "contact_target", "dt", "vJ",
                 "u_cols")
    s: typing.Any
    targets: typing.Any
    theta: typing.Any
    model: typing.Any
    contacts: typing.Any
    J_W: typing.Any
    R_E: typing.Any
    p_E: typing.Any
    A_J: typing.Any
    b_J: typing.Any
    eq_A: typing.Any
    eq_b: typing.Any
    enabled: typing.Any
    contact_target: typing.Any
    dt: typing.Any
    vJ: typing.Any
    u_cols: typing.Any


class SeikoRetargetingCore:
    """The Retargeting QP (9) and its state machine (docs/algorithm.md#retargeting)."""

    def __init__(self, model: WholeBodyModel | None = None,
                 config: RetargetingConfig | None = None, *, dt: float = PERIOD_S,
                 lookahead_s: float = LOOKAHEAD_S, surfaces: ContactSurfaces | None = None):
        """``dt`` and ``lookahead_s``: the pipeline's period and look-ahead
        (PipelineConfig.period_s / lookahead_s). ``surfaces``: where a point contact's
        frame comes from when it is enabled (None: the robot file's contact_rpy)."""
        self.model = model if model is not None else WholeBodyModel()
        self.surfaces = surfaces
        self.config = config if config is not None else RetargetingConfig()
        self.config.validate(dt)
        self.dt, self.lookahead_s = float(dt), float(lookahead_s)
        m, c = self.model, self.config
        self.layout = lay = EffectorLayout.from_robot(m.robot)
        self.nv, self.nq, self.n = m.nv, m.nq, m.n
        self.codec = StateCodec(RetargetingState, _state_fields(m, lay))
        self.m = lay.wrench_size
        self.nx = self.nv + self.m
        self.u_cols = slice(0, self.nv)
        self.w_cols = slice(self.nv, self.nx)
        self.vJ = m.v_index
        # Per-joint vectors (description order).
        self.theta_min = m.reduced_lower
        self.theta_max = m.reduced_upper
        self.u_max = c.velocity_ratio * m.velocity_limit
        self.tau_max = c.torque_limit_ratio * m.effort
        self.w_tau = np.array([c.arm_torque_weight if j.startswith("arm_")
                               else c.other_torque_weight for j in m.robot.joint_names])
        self._init_effector_constants()
        self.contacts = make_contacts(lay, self._cone, self.nv, self.dt)
        self.commands = CommandProcessor(config=c.command, dt=self.dt)
        self.push_filter = PushForceFilter(config=c.push, dt=self.dt)
        self.qp = DenseQp(self.nx, 6 + self.m,
                          self.n + sum(ct.cone_size for ct in self.contacts), solver=c.solver)
        self._asm = QpAssembly(self.qp, 6 + 6 * lay.count + self.n)
        self.terms = self._make_terms()
        # The compiled kernel holds the paper's QP (9); the additions (the base tilt
        # task, the removal smoothing) are assembled by the terms only.
        self._kernel = RetargetingKernel(self) \
            if c.assembly == "compiled" and c.base_tilt_weight == 0.0 \
            and c.removal_smoothing_weight == 0.0 else None
        if self._kernel is not None:
            self._kernel.warm_up(RetargetingKernel.zero_tick(self))
        if m.compiled:   # the projection's kernel compiled (or loaded) now, not in a tick
            compiled_kernels.base_projection(m.contact_jacobians(), m.gravity_vector(),
                                             np.zeros(self.m), np.zeros(self.m, bool))
        self.diagnostics = QpDiagnostics()
        #: Wall time (s) of the phases of the last tick: model (kinematics and the
        #: equilibrium derivative), assembly, solve, integration. For benchmarks.
        self.timing = {"model": 0.0, "assembly": 0.0, "solve": 0.0, "integration": 0.0}
        self._ctx = RetargetingQpContext()
        self._ctx.model, self._ctx.contacts, self._ctx.dt = m, self.contacts, self.dt
        self._ctx.vJ, self._ctx.u_cols = self.vJ, self.u_cols

    def _init_effector_constants(self) -> None:
        """Per-effector limits and weights: by role (foot or hand; a quadruped's point
        feet are feet) and by kind for the wrench weights and the free orientation (a
        point contact's orientation is held only softly, docs/robots.md#schema)."""
        c, lay = self.config, self.layout
        foot = lay.is_foot
        self.rate_limit = np.concatenate([
            [c.foot_torque_rate] * 3 + [c.foot_force_rate] * 3 if s.is_plane
            else [c.foot_force_rate if s.is_foot else c.hand_force_rate] * 3 for s in lay])
        self.nominal_f_min = np.where(foot, c.foot_normal_min, c.hand_normal_min)
        self.f_max = np.where(foot, c.foot_normal_max, c.hand_normal_max)
        # A removal completes when lambda_n is below one tick of its rate limit.
        self.removal_threshold = self.dt * np.where(foot, c.foot_force_rate,
                                                    c.hand_force_rate)
        self.unload_threshold = np.where(foot, c.foot_unload_n, c.hand_unload_n)
        self.force_accel = np.where(foot, c.foot_force_accel, c.hand_force_accel)
        self.switch_accel = self._switch_accel()
        self.base_weights = tuple(np.array(c.plane_wrench_weights if s.is_plane
                                           else c.point_wrench_weights, dtype=float)
                                  for s in lay)
        self.enabled_scale = np.where(foot, c.foot_enabled_scale, c.hand_enabled_scale)
        self.pose_weights = np.array([
            [c.foot_orientation_weight if s.is_plane else c.hand_orientation_weight] * 3
            + [c.foot_position_weight if s.is_foot else c.hand_position_weight] * 3
            for s in lay])

    def _switch_accel(self) -> np.ndarray:
        """Per wrench axis, the switching ramp's acceleration (SwitchingRateBounds):
        force_accel on the normals; with switch_all_axes, on the other axes too,
        scaled by their rate limit over the normal's (torques: 0.04 x the force's)."""
        accel = np.zeros(self.m)
        for slot in self.layout:
            a = self.force_accel[slot.index]
            if self.config.switch_all_axes:
                sl = slot.wrench
                accel[sl] = a * self.rate_limit[sl] / self.rate_limit[slot.normal]
            accel[slot.normal] = a
        return accel

    def _cone(self, slot, f_min: float = 0.0) -> ContactConeParams:
        c = self.config
        return ContactConeParams(mu=c.mu, cop_x=c.cop_x, cop_y=c.cop_y, f_min=float(f_min),
                                 f_max=float(self.f_max[slot.index]))

    def _make_terms(self) -> list:
        """QP (9) as a list of terms; the costs in this order (their sum's order)."""
        c = self.config
        self._wrench_task = T.WrenchTask(self.base_weights, self.enabled_scale,
                                         c.disabling_scale, c.push_scale)
        # Additions to the paper's QP, off (absent) by default.
        extra: list = ([T.BaseTiltTask(c.base_tilt_weight, c.pose_clamp_rad)]
                       if c.base_tilt_weight > 0.0 else [])
        extra += ([T.RemovalSmoothing(c.removal_smoothing_weight)]
                  if c.removal_smoothing_weight > 0.0 else [])
        return [
            T.MomentumRegularization(c.momentum_weight),
            T.JointRateRegularization(c.joint_rate_weight),
            T.PostureTask(c.posture_weight, c.posture_clamp_rad),
            *extra,
            T.EffectorPoseTask(self.pose_weights, c.pose_clamp_rad, c.pose_clamp_m,
                               c.hand_orientation_weight),
            T.JointTorqueTask(self.w_tau),
            self._wrench_task,
            T.BaseEquilibrium(),
            T.FixedContacts(),
            T.JointStepBounds(self.u_max, self.theta_min, self.theta_max),
            T.WrenchRateBounds(self.rate_limit),
            T.SwitchingRateBounds(self.switch_accel, self.nominal_f_min),
            T.JointTorqueLimits(self.tau_max),
            T.ContactStability(),
        ]

    # ---- initialisation ---------------------------------------------------------------
    def initial_state(self, theta=None, contacts: Sequence[str] | None = None,
                      support: str | None = None, R_WS=None) -> RetargetingState:
        """Static-ID start: base placed at the support sole, wrenches distributed.

        ``contacts`` defaults to the feet, ``support`` (where the Retargeting's world
        origin is) to the first foot (EffectorLayout.support_name); ``R_WS``: that foot's
        orientation in the world (None: identity; a start on a slope, seiko_drake.start)."""
        m, c, lay = self.model, self.config, self.layout
        contacts = lay.foot_names() if contacts is None else tuple(contacts)
        support = lay.support_name() if support is None else support
        ids = [lay.index(e) for e in contacts]
        q = m.default_configuration(support, theta, R_WS)
        frames = self._initial_frames(q, ids)
        cone = {e: self._cone(lay.slot(k), self.nominal_f_min[k]) for e, k in zip(contacts, ids)}
        weights = np.concatenate([self.enabled_scale[k] * self.base_weights[k] for k in ids])
        sol = solve_static_equilibrium(m, q, list(contacts), cone_params=cone,
                                       torque_weights=self.w_tau, wrench_weights=weights,
                                       torque_limit_ratio=c.torque_limit_ratio)
        lam = np.zeros(self.m)
        for e, k in zip(contacts, ids):
            lam[lay.slot(k).wrench] = sol.wrench(m, e)
        enabled = np.zeros(lay.count, dtype=bool)
        enabled[ids] = True
        m.set_configuration(q)
        targets = np.zeros((lay.count, 12))
        command = np.zeros((lay.count, CommandProcessor.state_size))
        for slot in lay:
            R, p = m.effector_pose(slot.name)
            targets[slot.index] = pose_row(R, p)
            command[slot.index] = self.commands.reset(pose(R, p))
        push_filter = np.array([self.push_filter.reset(0.0) for _ in lay])
        return RetargetingState(
            q=q, u=np.zeros(self.nv), lam=lam, w=np.zeros(self.m), tau=sol.tau.copy(),
            enabled=enabled, disabling=np.zeros(lay.count, dtype=bool),
            pushing=np.zeros(lay.count, dtype=bool),
            f_min=np.where(enabled, self.nominal_f_min, 0.0),
            contact_target=targets, contact_frame=frames,
            push_target=np.zeros(self.m), push_filter=push_filter,
            command=command, posture_target=q[m.q_index].copy(),
            posture_reset=q[m.q_index].copy(), smoothing=np.zeros(1),
            tilt_target=np.zeros(3), ramp=np.zeros(1),
            projection=np.zeros(1), stall_time=np.zeros(lay.count),
            unload_wait=np.zeros(lay.count), unload_timeouts=np.zeros(lay.count),
            diagnostics=InitialQpDiagnostics())

    def _initial_frames(self, q: np.ndarray, ids: Sequence[int]) -> np.ndarray:
        """The contact_frame rows at the start: the initial point contacts' frames from
        the surfaces they touch, set on the model; the others the robot file's."""
        m = self.model
        frames = np.tile(np.eye(3).ravel(), (self.layout.count, 1))
        m.set_configuration(q)
        for slot in self.layout:
            if slot.is_plane:
                continue
            R = m.robot_contact_frame(slot.name)
            if slot.index in ids:
                R = self.contact_frame_at_enabling(slot.name)
            m.set_contact_frame(slot.name, R)
            frames[slot.index] = R.ravel()
        return frames

    def contact_frame_at_enabling(self, name: str) -> np.ndarray:
        """R_MC of point contact ``name`` enabled at the model's current configuration:
        from the touched surface (seiko_drake.surfaces), else the robot file's."""
        R_default = self.model.robot_contact_frame(name)
        if self.surfaces is None:
            return R_default
        return self.surfaces.point_frame(R_default, self.model.effector_pose(name)[1])

    def set_model_frames(self, s: RetargetingState) -> None:
        """The model's point-contact frames from the state (no-op when unchanged)."""
        for slot in self.layout:
            if not slot.is_plane:
                self.model.set_contact_frame(slot.name,
                                             s.contact_frame[slot.index].reshape(3, 3))

    def zero_command(self) -> RetargetingCommand:
        return RetargetingCommand.zero(self.layout.count)

    # ---- helpers ----------------------------------------------------------------------
    def wrench_weights(self, s: RetargetingState, k: int) -> np.ndarray:
        """The weights of contact k's wrench cost (9e) in its current mode."""
        return self._wrench_task.weights(s, k)

    def contact_target_pose(self, s: RetargetingState, k: int):
        t = s.contact_target[k]
        return t[:9].reshape(3, 3), t[9:]

    def theta(self, s: RetargetingState) -> np.ndarray:
        return s.q[self.model.q_index]

    def lookahead_command(self, s: RetargetingState) -> np.ndarray:
        """theta_d_ahead = theta_d + lookahead_s u_J, the open-loop joint command."""
        return self.theta(s) + self.lookahead_s * s.u[self.vJ]

    # ---- one tick ---------------------------------------------------------------------
    def step(self, s: RetargetingState, cmd: RetargetingCommand
             ) -> tuple[RetargetingState, TickInfo]:
        """One tick: switching, command processing, QP (9), integration."""
        _check_command(cmd)
        s_in, s = s, s.copy()
        self.model.set_configuration(s.q)   # cached: the previous tick ended at this q
        self.set_model_frames(s)
        # The solve counters live in the state (a LeafSystem's context), not here.
        if s.diagnostics[6] > 0:
            self.diagnostics.SetFromVector(s.diagnostics)
        else:
            self.diagnostics.Reset()
        self._switch_requests(s, cmd)
        removed = self._removals(s, cmd.lambda_measured)
        self._return_posture(s, bool(removed))
        self._fade_smoothing(s, bool(removed))
        targets = self._process_commands(s, cmd)
        self._push_targets(s, cmd)
        result, A, b = self._solve(s, targets)
        self.diagnostics.Record(result)
        if not result.success:
            # Hold: the state of the previous tick, rates zero, nothing NaN leaves.
            s = s_in.copy()
            s.diagnostics = self.diagnostics.CopyToVector()
            s.u[:] = 0.0
            s.w[:] = 0.0
            return s, TickInfo(False, result.status, result.message, np.zeros(self.nx),
                               self._base_residual(s), removed,
                               s.stall_time > self.config.stall_time_s, targets)
        s.diagnostics = self.diagnostics.CopyToVector()
        t_int = time.perf_counter()
        x, base_residual = self._integrate(s, result.x, A, b)
        self.timing["integration"] = time.perf_counter() - t_int
        return s, TickInfo(True, result.status, "", x, base_residual, removed,
                           s.stall_time > self.config.stall_time_s, targets)

    def _switch_requests(self, s: RetargetingState, cmd: RetargetingCommand) -> None:
        """Contact switching requests and pushing mode (docs/algorithm.md#contact-switching)."""
        m = self.model
        for slot in self.layout:
            k, sl, want = slot.index, slot.wrench, cmd.contact_desired[slot.index]
            just_enabled = False
            if want == 0.0 and s.enabled[k] and not s.disabling[k]:
                s.disabling[k], s.pushing[k], s.f_min[k] = True, False, 0.0
                s.stall_time[k] = 0.0
            elif want == 1.0 and not s.enabled[k]:
                just_enabled = True
                # The stored target is the current pose; a point contact ("position
                # only") also keeps the orientation, used by the soft enabled-hand
                # orientation term instead of the last command target.
                R, p = m.effector_pose(slot.name)
                s.enabled[k], s.disabling[k], s.pushing[k], s.f_min[k] = True, False, False, 0.0
                s.contact_target[k] = pose_row(R, p)
                if not slot.is_plane:
                    R_C = self.contact_frame_at_enabling(slot.name)
                    s.contact_frame[k] = R_C.ravel()
                    m.set_contact_frame(slot.name, R_C)
                s.lam[sl] = 0.0
            elif want == 1.0 and s.disabling[k]:
                # An enable request during a removal cancels the removal; the contact
                # keeps its (reduced) load (docs/decisions.md#enable-request-during-a-removal).
                s.disabling[k], s.unload_wait[k] = False, 0.0
            active = s.enabled[k] and not s.disabling[k] and not just_enabled
            if active and cmd.push[k] and not s.pushing[k]:
                s.pushing[k] = True
                # The target is the current wrench; only its normal component is then
                # commanded.
                s.push_target[sl] = s.lam[sl]
                s.push_filter[k] = self.push_filter.reset(s.lam[slot.normal])
            elif s.pushing[k] and (not cmd.push[k] or not active):
                s.pushing[k] = False

    def _removals(self, s: RetargetingState, lambda_measured=None) -> list:
        """Removal of an unloaded disabling contact (planned and, with foot_unload_n /
        hand_unload_n, measured); progressive minimum-force raise."""
        removed = []
        for slot in self.layout:
            k = slot.index
            if not s.enabled[k]:
                continue
            fn = s.lam[slot.normal]
            if s.disabling[k]:
                if fn < self.removal_threshold[k] \
                        and not self._waits_for_unload(s, slot, lambda_measured):
                    s.unload_wait[k] = 0.0
                    s.enabled[k] = s.disabling[k] = False
                    s.lam[slot.wrench] = 0.0
                    s.w[slot.wrench] = 0.0
                    s.stall_time[k] = 0.0
                    removed.append(slot.name)
                    R, p = self.model.effector_pose(slot.name)
                    s.command[k] = self.commands.reset(pose(R, p))
            elif s.f_min[k] < self.nominal_f_min[k] and fn > s.f_min[k] + 0.01:
                s.f_min[k] = min(fn - 0.01, self.nominal_f_min[k])
        return removed

    def _waits_for_unload(self, s: RetargetingState, slot, lambda_measured) -> bool:
        """A planned-unloaded contact still measured above its unload threshold waits
        (its lambda_d stays zero, the Controller's feedback (10) drives the measured
        force there), until unload_timeout_s; a removal by the timeout is counted
        (docs/decisions.md#removal-waits-for-the-measured-unload)."""
        k = slot.index
        threshold = self.unload_threshold[k]
        # (a NaN reading does not hold a removal: not > threshold)
        if threshold <= 0.0 or lambda_measured is None \
                or not lambda_measured[slot.normal] > threshold:
            return False
        if s.unload_wait[k] >= self.config.unload_timeout_s:
            s.unload_timeouts[k] += 1.0
            return False
        s.unload_wait[k] += self.dt
        return True

    def _return_posture(self, s: RetargetingState, removed: bool) -> None:
        """posture_return_rate > 0: a removal frees what its contact held, and the
        regulating costs would pull it back at once: the posture cost (9c) the freed
        joints to the reset posture within ~0.2 s (its weight over the joint-rate weight,
        10 / 1000 per tick), the base tilt task the pelvis upright within ~0.1 s; a
        whole-body jolt. Instead the posture target (and with tilt_return the tilt
        task's) restarts at the current posture (tilt) and returns at the rate
        (docs/decisions.md#posture-return)."""
        rate = self.config.posture_return_rate
        if rate <= 0.0:
            return
        if removed:
            s.posture_target[:] = self.theta(s)
            if self.config.tilt_return:
                s.tilt_target[:] = base_tilt_error(s.q[:4], self.config.pose_clamp_rad)
        step = rate * self.dt
        s.posture_target += np.clip(s.posture_reset - s.posture_target, -step, step)
        if self.config.tilt_return:
            norm = float(np.linalg.norm(s.tilt_target))
            s.tilt_target *= max(0.0, norm - step) / norm if norm > 0.0 else 0.0

    def _fade_smoothing(self, s: RetargetingState, removed: bool) -> None:
        """The removal smoothing's share: 1 at a removal, then down to 0 over
        removal_smoothing_s (terms.RemovalSmoothing weights |u - u_prev|^2 by it)."""
        c = self.config
        if c.removal_smoothing_weight <= 0.0:
            return
        if removed:
            s.smoothing[0] = 1.0
        elif s.smoothing[0] > 0.0:
            s.smoothing[0] = max(0.0, s.smoothing[0] - self.dt / max(c.removal_smoothing_s,
                                                                     self.dt))

    def _process_commands(self, s: RetargetingState, cmd: RetargetingCommand) -> np.ndarray:
        """Command processing (paper eq. (8)): free effectors filter their commands;
        enabled ones are reset to their stored target every tick. Returns the (ne, 4, 4)
        target poses of the pose costs."""
        targets = np.empty((self.layout.count, 4, 4))
        R_E, p_E = self.model.effector_poses()
        for k in range(self.layout.count):
            if s.enabled[k]:
                R_t, p_t = self.contact_target_pose(s, k)
                targets[k] = pose(R_t, p_t)
                s.command[k] = self.commands.reset(targets[k])
                continue
            X_d = pose(R_E[k], p_E[k])
            nu_op = cmd.velocity[k].copy()
            if cmd.pose_active[k]:
                # An absolute pose command drags the anchor toward it, inside the clamp
                # ball around X_d, so a far target is approached at the filters' limits,
                # never jumped to (docs/algorithm.md#command-processing).
                X_anchor = CommandProcessor.unpack(s.command[k])
                nu_op = nu_op + se3.pose_error(cmd.pose[k], _anchor_pose(X_anchor)) \
                    / self.dt
            state, X_target = self.commands.step(s.command[k], X_d, nu_op, cmd.admittance[k])
            s.command[k] = state
            targets[k] = X_target
        return targets

    def _push_targets(self, s: RetargetingState, cmd: RetargetingCommand) -> None:
        """Pushing mode: the normal-force target follows the push filter."""
        for slot in self.layout:
            k = slot.index
            if s.pushing[k]:
                state, fn_target = self.push_filter.step(
                    s.push_filter[k], cmd.push_rate[k], s.lam[slot.normal])
                s.push_filter[k] = state
                s.push_target[slot.normal] = fn_target

    def _solve(self, s: RetargetingState, targets: np.ndarray):
        """Assembles and solves QP (9); returns (result, A, b) of the linearisation."""
        t0 = time.perf_counter()
        A = b = None
        try:
            A, b = self._build_qp(s, targets, t0)
            t_solve = time.perf_counter()
            result = self.qp.Solve()
            self.timing["solve"] = time.perf_counter() - t_solve
        except (ConfigError, InputError) as err:  # non-finite data: a failed solve
            result = QpResult(None, "invalid_input", False, -1, 0.0, math.inf, math.inf,
                              self.qp.solver_name(), str(err))
        return result, A, b

    def _build_qp(self, s: RetargetingState, targets: np.ndarray, t0: float):
        """Fills the QP at (q_d, lambda_d); returns (A, b): S tau_next = b + dt A x."""
        m, nv, vJ = self.model, self.nv, self.vJ
        lam = s.lam
        # Kinematics of q_d: one forward-kinematics pass, cached by the model.
        g = m.gravity_vector()
        J = m.contact_jacobians()                                     # (m, nv)
        names = self.layout.names
        if self.config.derivative == "autodiff":
            D = m.equilibrium_derivative_autodiff(names, lam)
        else:
            D = m.equilibrium_derivative(names, lam)                  # (nv, nv)
        self.timing["model"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        A = np.empty((nv, self.nx))
        A[:, :nv] = D
        A[:, nv:] = -J.T
        b = g - J.T @ lam
        ctx = self._ctx
        ctx.s, ctx.targets, ctx.theta = s, targets, s.q[m.q_index]
        ctx.J_W = m.frame_jacobians()                                 # (ne, 6, nv)
        ctx.R_E, ctx.p_E = m.effector_poses()
        ctx.eq_A, ctx.eq_b, ctx.A_J, ctx.b_J = A, b, A[vJ], b[vJ]
        ctx.enabled, ctx.contact_target = s.enabled, s.contact_target
        if self._kernel is not None:
            self._kernel.assemble(ctx)
        else:
            assemble(self._asm, self.terms, ctx)
        self.timing["assembly"] = time.perf_counter() - t1
        return A, b

    def _integrate(self, s: RetargetingState, x_qp: np.ndarray, A: np.ndarray,
                   b: np.ndarray):
        """After the solve: clamp, start-up ramp, integrate, project the base
        equilibrium, detect stalled removals. Returns (x applied, base residual)."""
        m, c, dt = self.model, self.config, self.dt
        x = x_qp.copy()
        u, w = x[self.u_cols], x[self.w_cols]
        u[self.vJ] = np.minimum(np.maximum(u[self.vJ], -self.u_max), self.u_max)
        np.minimum(np.maximum(w, -self.rate_limit, out=w), self.rate_limit, out=w)
        ramp = float(s.ramp[0])
        x *= ramp
        s.ramp[0] = min(1.0, ramp + dt / c.startup_ramp_s)
        q_next = se3.integrate_unchecked(s.q, u, dt)
        q_next[m.q_index] = np.minimum(np.maximum(q_next[m.q_index], self.theta_min),
                                       self.theta_max)
        s.q = q_next
        s.u = u.copy()
        s.lam = s.lam + dt * w
        s.tau = b[self.vJ] + dt * (A[self.vJ] @ x)
        enabled_axes = self.layout.axes(s.enabled)
        s.lam *= enabled_axes
        s.w = w * enabled_axes
        base_residual = self._project_base_equilibrium(s, enabled_axes)
        self._detect_stalls(s, ramp)
        return x, base_residual

    def _detect_stalls(self, s: RetargetingState, ramp: float) -> None:
        """A disabling contact that unloads slower than stall_rate_fraction of its rate
        limit (the robot cannot balance without it) accumulates stall time."""
        c = self.config
        for slot in self.layout:
            k = slot.index
            if s.disabling[k] and s.unload_wait[k] == 0.0:
                unloading = -s.w[slot.normal]
                if unloading < c.stall_rate_fraction * self.rate_limit[slot.normal] \
                        and ramp >= 1.0:
                    s.stall_time[k] += self.dt
                else:
                    s.stall_time[k] = 0.0

    def _base_residual(self, s: RetargetingState) -> np.ndarray:
        """The base rows (9g) of g(q_d) - J^T lambda_d (disabled wrenches are zero)."""
        m = self.model
        m.set_configuration(s.q)
        return m.gravity_vector()[:6] - m.contact_jacobians()[:, :6].T @ s.lam

    def _project_base_equilibrium(self, s: RetargetingState,
                                  axes: np.ndarray) -> np.ndarray:
        """Minimum-norm change of the enabled wrenches that zeroes the base rows of the
        equilibrium at the integrated q_d; returns the base residual after it.

        Addition to the reference: the QP enforces the base rows to first order only, so
        each tick leaves a second-order residual (measured 1.2e-6 N at rest, 1.4e-5 N at
        0.2 m/s hand speed); the QP's b_B term would remove it on the next tick, this
        removes it now (residual ~1e-12 N). The change is of the order of that residual,
        far inside the contact-stability margins.
        """
        m = self.model
        # The one forward-kinematics pass of the new q_d (the next tick's QP reuses it).
        m.set_configuration(s.q)
        if not axes.any():
            return self._base_residual(s)
        if m.compiled:
            # The same normal equations in one compiled call (the numpy below is the
            # reference, and the path with fewer than 6 enabled rows).
            dlam, residual, ok = compiled_kernels.base_projection(
                m.contact_jacobians(), m.gravity_vector(), s.lam, axes)
            if ok:
                s.lam += dlam
                s.projection[0] = math.sqrt(float(dlam @ dlam))
                return residual
        J_B = m.contact_jacobians()[axes, :6]                      # (m_enabled, 6)
        r_B = m.gravity_vector()[:6] - J_B.T @ s.lam[axes]
        if J_B.shape[0] >= 6:
            # Minimum-norm solution of J_B^T dlam = r_B via the 6x6 normal equations
            # (J_B has full column rank for any enabled plane contact; same solution as
            # lstsq to rounding, ~5x cheaper).
            try:
                dlam = J_B @ np.linalg.solve(J_B.T @ J_B, r_B)
            except np.linalg.LinAlgError:
                dlam, *_ = np.linalg.lstsq(J_B.T, r_B, rcond=None)
        else:
            dlam, *_ = np.linalg.lstsq(J_B.T, r_B, rcond=None)
        s.lam[axes] += dlam
        s.projection[0] = math.sqrt(float(dlam @ dlam))
        return self._base_residual(s)


def _anchor_pose(cmd_state) -> np.ndarray:
    return pose(np.asarray(cmd_state.anchor_R).reshape(3, 3), cmd_state.anchor_p)


_COMMAND_FIELDS = ("velocity", "admittance", "pose", "pose_active", "push", "push_rate")


def _check_command(cmd: RetargetingCommand) -> None:
    """Non-finite operator input is refused before it can reach any filter state.

    Fast path: ONE sum over all the fields is finite iff every entry is (barring an
    overflow); only if it is not are the fields searched."""
    values = [np.asarray(getattr(cmd, name), dtype=float) for name in _COMMAND_FIELDS]
    if math.isfinite(np.concatenate([v.ravel() for v in values]).sum()):
        return
    for name, v in zip(_COMMAND_FIELDS, values):
        if not np.isfinite(v).all():
            raise InputError(f"RetargetingCommand.{name} is not finite: {v!r}")
