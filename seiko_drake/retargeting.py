"""SEIKO Retargeting (paper QP (9), seiko-reference §3-§5), pure numpy + the QP layer.

Each 2 ms tick turns operator commands (effector velocities, optional absolute poses,
contact switch requests, pushing-mode normal-force rates) into a new desired quasi-static
state (q_d, lambda_d, tau_d) that satisfies, at first order:

- equilibrium of the floating base (9g): g(q) - S tau - J^T lambda has zero base rows;
- enabled contacts fixed (9h), joint position (9i), velocity (9l), torque (9j) limits,
  contact stability (9k: unilaterality, friction pyramid, CoP box, yaw torque) and
  wrench-rate limits (9m), all hard;
- costs: free-effector poses (9b), posture (9c), torques (9d), wrenches (9e), joint-rate
  and centroidal-momentum regularisation (seiko-reference §3.2 [DIFF] (9f)).

The decision variables are rates (§2 "rate form"): x = [u; w], u in R^nv the tangent
velocity of q_d (Drake's v coordinates) and w in R^18 the rate of the stacked wrenches of
ALL four effectors ([left_foot 6, right_foot 6, left_hand 3, right_hand 3]); a disabled
effector's w is bounded to zero, so sizes never change. Torques are eliminated through the
joint rows of the linearised equilibrium (§3.1):

    S tau_next = b + dt (A_q u + A_lambda w),  A_q = D(q, lambda), A_lambda = -J^T,
    b = g(q) - J^T lambda.

The state is a :class:`RetargetingState` of plain numpy arrays (so a LeafSystem can keep
it as discrete state, see seiko_drake.systems.retargeting); :meth:`SeikoRetargetingCore.step`
is a pure function state -> state.
"""

import dataclasses
import math
import time
import typing
from typing import Sequence

import numpy as np

from seiko_drake import se3
from seiko_drake.contact_cones import ContactConeParams, contact_rows
from seiko_drake.errors import ConfigError, QpFailure
from seiko_drake.filters import (
    CommandFilterConfig, CommandProcessor, PushForceConfig, PushForceFilter,
)
from seiko_drake.model import WholeBodyModel
from seiko_drake.qp import (
    DenseQp, InitialQpDiagnostics, LeastSquaresStack, QpDiagnostics, kDiagnosticsSize,
)
from seiko_drake.static_solve import solve_static_equilibrium

EFFECTORS = ("left_foot", "right_foot", "left_hand", "right_hand")


@dataclasses.dataclass
class RetargetingConfig:
    """Weights, limits and thresholds; defaults from seiko-reference §1 (Talos)."""
    dt: float = 0.002                      # §1 pipeline period (500 Hz)
    solver: str = "daqp"                   # or "clarabel" (reference), "osqp", ...
    derivative: str = "closed_form"        # or "autodiff" (the slow reference path)
    # Costs (§1 "Retargeting joints/effectors", §3.2).
    momentum_weight: float = 1e-6
    joint_rate_weight: float = 1000.0
    posture_weight: float = 10.0
    posture_clamp_rad: float = math.radians(10.0)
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
    # Limits (§1, §3.4).
    velocity_ratio: float = 0.2            # of the URDF joint velocity
    torque_ratio: float = 0.65             # of the URDF effort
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
    # Addition to §4 (0 turns it off): while a contact is switched its normal-force rate
    # changes by at most this much per second: a disabling contact accelerates to the
    # rate limit and brakes (|w_n| <= sqrt(2 a lambda_n)) so that it reaches zero with
    # zero rate; a contact loading up after an enable accelerates likewise (until its
    # minimum force reaches the nominal one). Without it the linear ramp of §4 starts and
    # stops within one tick, and the posture (the CoM) that goes with it too: on the
    # simulated contact switch the measured foot force then dipped by 22 N within 0.1 s
    # at the end of the removal and overshot when loading (§11.2: up to 85-90 N/s
    # measured against lambda_d's 60 N/s). 120 N/s^2 = 0.5 s to reach 60 N/s; the hands'
    # 100 N/s^2 is the push filter's acceleration limit (§4).
    foot_force_accel: float = 120.0        # N/s^2
    hand_force_accel: float = 100.0        # N/s^2
    # Timing (§1).
    startup_ramp_s: float = 2.0
    lookahead_s: float = 0.006
    # Contact-removal diagnostics: a disabling contact whose normal force falls slower
    # than this fraction of its rate limit for longer than stall_time_s is "stalled".
    stall_rate_fraction: float = 0.25
    stall_time_s: float = 1.0
    command: CommandFilterConfig = dataclasses.field(default_factory=CommandFilterConfig)
    push: PushForceConfig = dataclasses.field(default_factory=PushForceConfig)

    def validate(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"RetargetingConfig.{f.name} must be a finite number >= 0, "
                                  f"got {v!r}")
        if not self.dt > 0:
            raise ConfigError(f"RetargetingConfig.dt must be > 0, got {self.dt!r}")
        if self.derivative not in ("closed_form", "autodiff"):
            raise ConfigError(f"RetargetingConfig.derivative must be 'closed_form' or "
                              f"'autodiff', got {self.derivative!r}")
        if self.command.dt != self.dt or self.push.dt != self.dt:
            raise ConfigError(f"RetargetingConfig: command.dt ({self.command.dt}) and push.dt "
                              f"({self.push.dt}) must equal dt ({self.dt})")
        if len(self.plane_wrench_weights) != 6 or len(self.point_wrench_weights) != 3:
            raise ConfigError("RetargetingConfig: plane_wrench_weights needs 6 entries and "
                              "point_wrench_weights 3")


@dataclasses.dataclass
class RetargetingCommand:
    """One tick of operator input (all in the world frame of the Retargeting model).

    velocity: (4, 6) effector twists [w; v]; admittance: (4, 6) added for free effectors.
    pose: (4, 4, 4) absolute target poses, used where pose_active > 0.5.
    contact_desired: (4,) 1 = wants contact, 0 = wants free, NaN = no request.
    push: (4,) pushing-mode flags; push_rate: (4,) normal-force rate commands (N/s).
    """
    velocity: np.ndarray
    admittance: np.ndarray
    pose: np.ndarray
    pose_active: np.ndarray
    contact_desired: np.ndarray
    push: np.ndarray
    push_rate: np.ndarray

    @staticmethod
    def zero() -> "RetargetingCommand":
        return RetargetingCommand(
            velocity=np.zeros((4, 6)), admittance=np.zeros((4, 6)),
            pose=np.tile(np.eye(4), (4, 1, 1)), pose_active=np.zeros(4),
            contact_desired=np.full(4, np.nan), push=np.zeros(4), push_rate=np.zeros(4))


# ---- state ---------------------------------------------------------------------------
_STATE_FIELDS = (
    ("q", None),             # q_d (nq)
    ("u", None),             # last tangent rate of q_d (nv), the "model velocity"
    ("lam", 18),             # lambda_d, stacked, zero for disabled effectors
    ("w", 18),               # last wrench rate
    ("tau", None),           # tau_d (n)
    ("enabled", 4),
    ("disabling", 4),
    ("pushing", 4),
    ("f_min", 4),            # current minimum normal force (raised progressively)
    ("contact_target", 48),  # per effector, the pose stored at enabling: R (9), p (3)
    ("push_target", 18),     # lambda target while pushing
    ("push_filter", 16),     # 4 x PushForceFilter state
    ("command", 168),        # 4 x CommandProcessor state
    ("posture_target", None),  # theta_target: the joint posture at reset (§3.2)
    ("ramp", 1),             # start-up ratio, 0 -> 1 over startup_ramp_s
    ("projection", 1),       # |dlambda| of the last base-equilibrium projection
    ("stall_time", 4),       # how long a disabling contact has not unloaded
    ("diagnostics", kDiagnosticsSize),
)


_STATE_NAMES = tuple(name for name, _ in _STATE_FIELDS)


@dataclasses.dataclass
class RetargetingState:
    q: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    w: np.ndarray
    tau: np.ndarray
    enabled: np.ndarray
    disabling: np.ndarray
    pushing: np.ndarray
    f_min: np.ndarray
    contact_target: np.ndarray
    push_target: np.ndarray
    push_filter: np.ndarray
    command: np.ndarray
    posture_target: np.ndarray
    ramp: np.ndarray
    projection: np.ndarray
    stall_time: np.ndarray
    diagnostics: np.ndarray

    def copy(self) -> "RetargetingState":
        return RetargetingState(**{name: getattr(self, name).copy()
                                   for name in _STATE_NAMES})


class StateCodec:
    """Packs a state dataclass into one flat vector (for a LeafSystem's discrete state)
    and back. ``fields`` lists (name, size) in vector order; a size of None is looked up
    in ``sizes`` (the robot-dependent ones: nq, nv, n)."""

    def __init__(self, state_cls, fields, sizes: dict):
        self.state_cls = state_cls
        self.slices = {}
        start = 0
        for name, size in fields:
            size = sizes[name] if size is None else size
            self.slices[name] = slice(start, start + size)
            start += size
        self.size = start

    def pack(self, s) -> np.ndarray:
        out = np.empty(self.size)
        for name, sl in self.slices.items():
            out[sl] = np.ravel(getattr(s, name))
        return out

    def unpack(self, x):
        x = np.asarray(x, dtype=float)
        return self.state_cls(**{name: x[sl].copy() for name, sl in self.slices.items()})

    def view(self, x):
        """Like :meth:`unpack` but the fields are views of ``x`` (no copies): for a
        caller that only reads them (``step`` copies its input state first)."""
        x = np.asarray(x, dtype=float)
        return self.state_cls(**{name: x[sl] for name, sl in self.slices.items()})


# ---- the core ---------------------------------------------------------------------------
@dataclasses.dataclass
class TickInfo:
    """What one tick did (for outputs, logs and tests)."""
    success: bool
    status: str
    message: str
    x: np.ndarray               # the applied (clamped, ramped) rates [u; w]
    base_residual: np.ndarray   # base rows of the equilibrium at the new state (6,)
    removed: list               # effectors whose contact was removed this tick
    stalled: np.ndarray         # (4,) disabling contacts that do not unload
    targets: np.ndarray         # (4, 4, 4) effector target poses used by the costs


class SeikoRetargetingCore:
    """The Retargeting QP and its state machine (seiko-reference §3, §4, §5)."""

    def __init__(self, model: WholeBodyModel | None = None,
                 config: RetargetingConfig | None = None):
        self.model = model if model is not None else WholeBodyModel()
        self.config = config if config is not None else RetargetingConfig()
        self.config.validate()
        m, c = self.model, self.config
        if tuple(m.effector_names) != EFFECTORS:
            raise ConfigError(f"the robot's effectors must be {EFFECTORS}, got "
                              f"{m.effector_names}")
        self.nv, self.nq, self.n = m.nv, m.nq, m.n
        self.codec = StateCodec(RetargetingState, _STATE_FIELDS,
                                {"q": m.nq, "u": m.nv, "tau": m.n, "posture_target": m.n})
        self.is_plane = np.array([m.wrench_size(e) == 6 for e in EFFECTORS])
        self.w_slices = []
        start = 0
        for e in EFFECTORS:
            size = m.wrench_size(e)
            self.w_slices.append(slice(start, start + size))
            start += size
        self.m = start  # 18
        self.nx = self.nv + self.m
        self.u_cols = slice(0, self.nv)
        self.w_cols = slice(self.nv, self.nx)
        vJ = m.v_index
        self.vJ = vJ
        # Per-joint vectors (description order).
        self.theta_min = m.reduced_lower
        self.theta_max = m.reduced_upper
        self.u_max = c.velocity_ratio * m.velocity_limit
        self.tau_max = c.torque_ratio * m.effort
        self.w_tau = np.array([c.arm_torque_weight if j.startswith("arm_")
                               else c.other_torque_weight for j in m.robot.joint_names])
        # Per-effector constants.
        self.normal_index = np.array([sl.stop - 1 for sl in self.w_slices])
        self.rate_limit = np.zeros(self.m)
        self.force_accel = np.zeros(4)
        self.nominal_f_min = np.zeros(4)
        self.f_max = np.zeros(4)
        self.removal_threshold = np.zeros(4)
        self.base_weights = []
        self.enabled_scale = np.zeros(4)
        for k, e in enumerate(EFFECTORS):
            sl = self.w_slices[k]
            if self.is_plane[k]:
                self.rate_limit[sl] = [c.foot_torque_rate] * 3 + [c.foot_force_rate] * 3
                self.nominal_f_min[k], self.f_max[k] = c.foot_normal_min, c.foot_normal_max
                self.removal_threshold[k] = c.dt * c.foot_force_rate  # §1: 0.12 N
                self.force_accel[k] = c.foot_force_accel
                self.base_weights.append(np.array(c.plane_wrench_weights, dtype=float))
                self.enabled_scale[k] = c.foot_enabled_scale
            else:
                self.rate_limit[sl] = c.hand_force_rate
                self.nominal_f_min[k], self.f_max[k] = c.hand_normal_min, c.hand_normal_max
                self.removal_threshold[k] = c.dt * c.hand_force_rate  # §1: 0.02 N
                self.force_accel[k] = c.hand_force_accel
                self.base_weights.append(np.array(c.point_wrench_weights, dtype=float))
                self.enabled_scale[k] = c.hand_enabled_scale
        self.pose_weights = np.array([
            [c.foot_orientation_weight] * 3 + [c.foot_position_weight] * 3
            if self.is_plane[k] else
            [c.hand_orientation_weight] * 3 + [c.hand_position_weight] * 3
            for k in range(4)])
        self.commands = CommandProcessor(config=c.command)
        self.push_filter = PushForceFilter(config=c.push)
        self.cs = CommandProcessor.state_size
        self.ps = PushForceFilter.state_size
        # QP: base 6 + contact equalities up to 18; torque rows n + cone rows 18*2+6*2.
        self.max_eq = 6 + self.m
        self.max_in = self.n + 2 * 18 + 2 * 6
        self.qp = DenseQp(self.nx, self.max_eq, self.max_in, solver=c.solver)
        self.diagnostics = QpDiagnostics()
        #: Wall time (s) of the phases of the last tick: model (kinematics and the
        #: equilibrium derivative), assembly, solve, integration. For benchmarks.
        self.timing = {"model": 0.0, "assembly": 0.0, "solve": 0.0, "integration": 0.0}
        self._t0 = 0.0
        # The cost is assembled row by row (seiko-reference §3.2 terms 1-7) and added to
        # the QP in one product: dense rows are the momentum (6), the effector poses
        # (<= 4 x 6) and the torques (n); the rate, posture and wrench terms are diagonal.
        self._ls = LeastSquaresStack(self.nx, 6 + 4 * 6 + self.n)
        self.wrench_sizes = np.array([sl.stop - sl.start for sl in self.w_slices])
        # Columns of each effector's wrench rate in x.
        self.w_var = [np.arange(self.nv + sl.start, self.nv + sl.stop) for sl in self.w_slices]
        # Contact-stability rows (9k) per effector: C depends on mu and the CoP box only;
        # the normal-force bounds enter c (rows 0 and 1, see contact_cones), set per tick.
        self._cones = [contact_rows("plane" if self.is_plane[k] else "point",
                                    ContactConeParams(mu=c.mu, cop_x=c.cop_x, cop_y=c.cop_y,
                                                      f_min=0.0, f_max=float(self.f_max[k])))
                       for k in range(4)]
        self._dt_cone_C = [c.dt * rows.C for rows in self._cones]

    # ---- initialisation (§3.6) ----------------------------------------------------------
    def initial_state(self, theta=None, contacts: Sequence[str] = ("left_foot", "right_foot"),
                      support: str = "left_foot") -> RetargetingState:
        """Static-ID start: base placed at the support sole, wrenches distributed (§3.6)."""
        m, c = self.model, self.config
        for e in contacts:
            if e not in EFFECTORS:
                raise ConfigError(f"initial contacts: unknown effector {e!r}")
        q = m.default_configuration(support, theta)
        cone = {e: ContactConeParams(
            mu=c.mu, cop_x=c.cop_x, cop_y=c.cop_y,
            f_min=self.nominal_f_min[EFFECTORS.index(e)],
            f_max=self.f_max[EFFECTORS.index(e)]) for e in contacts}
        weights = np.concatenate([self.enabled_scale[EFFECTORS.index(e)]
                                  * self.base_weights[EFFECTORS.index(e)] for e in contacts])
        sol = solve_static_equilibrium(m, q, list(contacts), cone_params=cone,
                                       torque_weights=self.w_tau, wrench_weights=weights,
                                       torque_limit_ratio=c.torque_ratio)
        lam = np.zeros(self.m)
        for e in contacts:
            lam[self.w_slices[EFFECTORS.index(e)]] = sol.wrench(m, e)
        enabled = np.array([1.0 if e in contacts else 0.0 for e in EFFECTORS])
        m.set_configuration(q)
        targets = np.zeros(48)
        command = np.zeros(4 * self.cs)
        for k, e in enumerate(EFFECTORS):
            R, p = m.effector_pose(e)
            targets[12 * k:12 * k + 12] = np.concatenate([R.ravel(), p])
            command[self.cs * k:self.cs * (k + 1)] = self.commands.reset(_pose(R, p))
        push_filter = np.concatenate([self.push_filter.reset(0.0) for _ in range(4)])
        return RetargetingState(
            q=q, u=np.zeros(self.nv), lam=lam, w=np.zeros(self.m), tau=sol.tau.copy(),
            enabled=enabled, disabling=np.zeros(4), pushing=np.zeros(4),
            f_min=np.where(enabled > 0, self.nominal_f_min, 0.0),
            contact_target=targets, push_target=np.zeros(self.m), push_filter=push_filter,
            command=command, posture_target=q[m.q_index].copy(), ramp=np.zeros(1),
            projection=np.zeros(1), stall_time=np.zeros(4),
            diagnostics=InitialQpDiagnostics())

    # ---- helpers ----------------------------------------------------------------------------
    def wrench_weights(self, s: RetargetingState, k: int) -> np.ndarray:
        """§4: enabled scale x vector; disabling 1e4 x vector; pushing 1e4 on all axes."""
        c = self.config
        if s.disabling[k] > 0.5:
            return c.disabling_scale * self.base_weights[k]
        if s.pushing[k] > 0.5:
            return np.full(self.base_weights[k].shape, c.push_scale)
        return self.enabled_scale[k] * self.base_weights[k]

    def contact_target_pose(self, s: RetargetingState, k: int):
        t = s.contact_target[12 * k:12 * k + 12]
        return t[:9].reshape(3, 3), t[9:]

    def theta(self, s: RetargetingState) -> np.ndarray:
        return s.q[self.model.q_index]

    def lookahead_command(self, s: RetargetingState) -> np.ndarray:
        """theta_d_ahead = theta_d + 0.006 u_J (§3.5), the open-loop joint command."""
        return self.theta(s) + self.config.lookahead_s * s.u[self.vJ]

    # ---- one tick --------------------------------------------------------------------------
    def step(self, s: RetargetingState, cmd: RetargetingCommand
             ) -> tuple[RetargetingState, TickInfo]:
        m, c, dt = self.model, self.config, self.config.dt
        _check_command(cmd)
        s_in = s
        s = s.copy()
        removed = []
        m.set_configuration(s.q)   # cached: the previous tick ended at this q
        # The solve counters live in the state (a LeafSystem's context), not here.
        if s.diagnostics[6] > 0:
            self.diagnostics.SetFromVector(s.diagnostics)
        else:
            self.diagnostics.Reset()

        # 1. Switching requests and pushing mode (§4).
        just_enabled = [False] * 4
        for k, e in enumerate(EFFECTORS):
            want = cmd.contact_desired[k]
            sl = self.w_slices[k]
            if want == 0.0 and s.enabled[k] > 0.5 and s.disabling[k] < 0.5:
                s.disabling[k], s.pushing[k], s.f_min[k] = 1.0, 0.0, 0.0
                s.stall_time[k] = 0.0
            elif want == 1.0 and s.enabled[k] < 0.5:
                just_enabled[k] = True
                # The stored target is the current pose; for a point contact (§4:
                # "position only") we also keep the orientation, used by the soft
                # enabled-hand orientation term (5) instead of the last command target.
                R, p = m.effector_pose(e)
                s.enabled[k], s.disabling[k], s.pushing[k], s.f_min[k] = 1.0, 0.0, 0.0, 0.0
                s.contact_target[12 * k:12 * k + 12] = np.concatenate([R.ravel(), p])
                s.lam[sl] = 0.0
            elif want == 1.0 and s.disabling[k] > 0.5:
                # Addition to §4 (which ignores it): an enable request during a removal
                # cancels the removal; the contact keeps its (reduced) load.
                s.disabling[k] = 0.0
            active = (s.enabled[k] > 0.5 and s.disabling[k] < 0.5
                      and not just_enabled[k])   # §4: enabling turns push off
            if active and cmd.push[k] > 0.5 and s.pushing[k] < 0.5:
                s.pushing[k] = 1.0
                # §4: the target is the current wrench ([tau; f] for planes, f for
                # points); only its normal component is then commanded.
                s.push_target[sl] = s.lam[sl]
                s.push_filter[self.ps * k:self.ps * (k + 1)] = self.push_filter.reset(
                    s.lam[self.normal_index[k]])
            elif s.pushing[k] > 0.5 and (cmd.push[k] < 0.5 or not active):
                s.pushing[k] = 0.0

        # 2. Removal when unloaded; progressive minimum-force raise (§4).
        for k, e in enumerate(EFFECTORS):
            if s.enabled[k] < 0.5:
                continue
            fn = s.lam[self.normal_index[k]]
            if s.disabling[k] > 0.5:
                if fn < self.removal_threshold[k]:
                    s.enabled[k] = s.disabling[k] = 0.0
                    s.lam[self.w_slices[k]] = 0.0
                    s.w[self.w_slices[k]] = 0.0
                    s.stall_time[k] = 0.0
                    removed.append(e)
                    R, p = m.effector_pose(e)
                    s.command[self.cs * k:self.cs * (k + 1)] = self.commands.reset(_pose(R, p))
            elif s.f_min[k] < self.nominal_f_min[k] and fn > s.f_min[k] + 0.01:
                s.f_min[k] = min(fn - 0.01, self.nominal_f_min[k])

        # 3. Command processing (§5): free effectors filter their commands; enabled ones
        #    are reset to their stored target every tick.
        targets = np.empty((4, 4, 4))
        R_E, p_E = m.effector_poses()
        for k, e in enumerate(EFFECTORS):
            cs = slice(self.cs * k, self.cs * (k + 1))
            if s.enabled[k] > 0.5:
                R_t, p_t = self.contact_target_pose(s, k)
                targets[k] = _pose(R_t, p_t)
                s.command[cs] = self.commands.reset(targets[k])
                continue
            X_d = _pose(R_E[k], p_E[k])
            nu_op = cmd.velocity[k].copy()
            if cmd.pose_active[k] > 0.5:
                # An absolute pose command drags the anchor toward it, inside the clamp
                # ball around X_d (our reading of §5 step 3 for absolute poses: the
                # reference's VR "clutch offset" is not clamped; ours is, so an absolute
                # target far away is approached at the filters' limits, never jumped to).
                X_anchor = CommandProcessor.unpack(s.command[cs])
                nu_op = nu_op + se3.pose_error(cmd.pose[k], _anchor_pose(X_anchor)) / dt
            state, X_target = self.commands.step(s.command[cs], X_d, nu_op, cmd.admittance[k])
            s.command[cs] = state
            targets[k] = X_target

        # 4. Pushing-mode normal-force targets (§4).
        for k in range(4):
            if s.pushing[k] > 0.5:
                ps = slice(self.ps * k, self.ps * (k + 1))
                state, fn_target = self.push_filter.step(
                    s.push_filter[ps], cmd.push_rate[k], s.lam[self.normal_index[k]])
                s.push_filter[ps] = state
                s.push_target[self.normal_index[k]] = fn_target

        # 5. The QP.
        info_targets = targets
        self._t0 = time.perf_counter()
        try:
            A, b = self._build_qp(s, targets)
            self.timing["assembly"] = time.perf_counter() - self._t0
            t_solve = time.perf_counter()
            result = self.qp.Solve()
            self.timing["solve"] = time.perf_counter() - t_solve
        except ConfigError as err:  # non-finite data: reported like a failed solve
            result = None
            message = str(err)
        if result is None:  # the QP data itself was bad: report it as a failed solve
            from seiko_drake.qp import QpResult
            result = QpResult(None, "invalid_input", False, -1, 0.0, math.inf, math.inf,
                              self.qp.solver_name(), message)
        self.diagnostics.Record(result)
        if not result.success:
            status, message = result.status, result.message
            # Hold: the state of the previous tick, rates zero, nothing NaN leaves.
            s = s_in.copy()
            s.diagnostics = self.diagnostics.CopyToVector()
            s.u[:] = 0.0
            s.w[:] = 0.0
            return s, TickInfo(False, status, message, np.zeros(self.nx),
                               self._base_residual(s), removed, s.stall_time > c.stall_time_s,
                               info_targets)
        s.diagnostics = self.diagnostics.CopyToVector()

        # 6. After the solve (§3.5): clamp, start-up ramp, integrate.
        t_int = time.perf_counter()
        x = result.x.copy()
        u, w = x[self.u_cols], x[self.w_cols]
        u[self.vJ] = np.minimum(np.maximum(u[self.vJ], -self.u_max), self.u_max)
        np.minimum(np.maximum(w, -self.rate_limit, out=w), self.rate_limit, out=w)
        ramp = float(s.ramp[0])
        x *= ramp
        s.ramp[0] = min(1.0, ramp + dt / c.startup_ramp_s)
        q_next = se3._integrate(s.q, u, dt)
        q_next[m.q_index] = np.minimum(np.maximum(q_next[m.q_index], self.theta_min),
                                       self.theta_max)
        s.q = q_next
        s.u = u.copy()
        s.lam = s.lam + dt * w
        s.tau = b[self.vJ] + dt * (A[self.vJ] @ x)
        enabled_axes = np.repeat(s.enabled, self.wrench_sizes)
        s.lam *= enabled_axes
        s.w = w * enabled_axes
        base_residual = self._project_base_equilibrium(s, enabled_axes > 0.5)
        # Stall detection of removals that the robot cannot balance without.
        for k in range(4):
            if s.disabling[k] > 0.5:
                unloading = -s.w[self.normal_index[k]]
                limit = self.rate_limit[self.normal_index[k]]
                if unloading < c.stall_rate_fraction * limit and ramp >= 1.0:
                    s.stall_time[k] += dt
                else:
                    s.stall_time[k] = 0.0
        self.timing["integration"] = time.perf_counter() - t_int
        info = TickInfo(True, result.status, "", x, base_residual, removed,
                        s.stall_time > c.stall_time_s, info_targets)
        return s, info

    def _base_residual(self, s: RetargetingState) -> np.ndarray:
        """The base rows (9g) of g(q_d) - J^T lambda_d (disabled wrenches are zero)."""
        m = self.model
        m.set_configuration(s.q)
        return m.gravity_vector()[:6] - m.contact_jacobians()[:, :6].T @ s.lam

    def _project_base_equilibrium(self, s: RetargetingState, axes: np.ndarray) -> None:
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

    def _build_qp(self, s: RetargetingState, targets: np.ndarray):
        """Fills the QP at (q_d, lambda_d) (seiko-reference §3.1-§3.4); returns (A, b)."""
        m, c, dt, qp, ls = self.model, self.config, self.config.dt, self.qp, self._ls
        nv, vJ = self.nv, self.vJ
        theta = s.q[m.q_index]
        lam = s.lam
        # Kinematics of q_d: one forward-kinematics pass, cached by the model (read-only
        # views, no copies).
        g = m.gravity_vector()
        J = m.contact_jacobians()                                     # (18, nv)
        J_W = m.frame_jacobians()                                     # (4, 6, nv)
        R_E, p_E = m.effector_poses()
        if c.derivative == "autodiff":
            D = m.equilibrium_derivative_autodiff(EFFECTORS, lam)
        else:
            D = m.equilibrium_derivative(EFFECTORS, lam)              # (nv, nv)
        self.timing["model"] = time.perf_counter() - self._t0
        self._t0 = time.perf_counter()
        A = np.empty((nv, self.nx))
        A[:, :nv] = D
        A[:, nv:] = -J.T
        b = g - J.T @ lam
        A_J, b_J = A[vJ], b[vJ]

        ls.Clear()
        # 1. Centroidal momentum regularisation (1e-6).
        ls.Add(m.centroidal_momentum_matrix(), None, c.momentum_weight, cols=self.u_cols)
        # 2. Joint-rate regularisation (1000) and 3. posture (10) (9c).
        ls.AddDiagonal(vJ, None, c.joint_rate_weight)
        posture_err = np.minimum(np.maximum(s.posture_target - theta, -c.posture_clamp_rad),
                                 c.posture_clamp_rad)
        ls.AddDiagonal(vJ, posture_err / dt, c.posture_weight)
        # 4. Free-effector pose (9b) and 5. enabled point-contact orientation.
        for k in range(4):
            if s.enabled[k] < 0.5:
                err = se3._pose_error(targets[k][:3, :3], targets[k][:3, 3], R_E[k], p_E[k])
                err[:3] = se3._clamp_norm(err[:3], c.pose_clamp_rad)
                err[3:] = se3._clamp_norm(err[3:], c.pose_clamp_m)
                ls.Add(J_W[k], err / dt, self.pose_weights[k], cols=self.u_cols)
            elif not self.is_plane[k]:
                e_R = se3._clamp_norm(se3._so3_log_unchecked(
                    targets[k][:3, :3] @ R_E[k].T, se3.LOG_ZERO_BELOW), c.pose_clamp_rad)
                ls.Add(J_W[k, :3], e_R / dt, c.hand_orientation_weight, cols=self.u_cols)
        # 6. Joint torques (9d), target 0.
        ls.Add(A_J, -b_J / dt, self.w_tau)
        # 7. Contact wrenches (9e); disabled effectors get a unit weight (their w is
        #    bounded to 0; the weight only keeps the Hessian positive definite).
        for k in range(4):
            sl = self.w_slices[k]
            if s.enabled[k] > 0.5:
                lam_target = s.push_target[sl] if s.pushing[k] > 0.5 else 0.0
                ls.AddDiagonal(self.w_var[k], (lam_target - lam[sl]) / dt,
                               self.wrench_weights(s, k))
            else:
                ls.AddDiagonal(self.w_var[k], None, 1.0)
        ls.AccumulateInto(qp)

        # Equalities: base equilibrium (9g), enabled contacts fixed (9h).
        qp.NeutralizeEqualities()
        qp.A_eq[:6] = A[:6]
        qp.b_eq[:6] = -b[:6] / dt
        fill_fixed_contact_rows(qp, 6, s.enabled, self.is_plane, s.contact_target,
                                R_E, p_E, J_W, dt)

        # Bounds: joint velocity (9l) and position (9i); wrench rate (9m).
        qp.ClearBounds()
        lo = np.maximum(-self.u_max, (self.theta_min - theta) / dt)
        hi = np.minimum(self.u_max, (self.theta_max - theta) / dt)
        lo = np.minimum(lo, hi)  # a joint outside its reduced range may only come back
        qp.x_lb[vJ], qp.x_ub[vJ] = lo, hi
        for k in range(4):
            sl = self.w_slices[k]
            cols = slice(nv + sl.start, nv + sl.stop)
            if s.enabled[k] > 0.5:
                qp.x_lb[cols] = -self.rate_limit[sl]
                qp.x_ub[cols] = self.rate_limit[sl]
                self._bound_switching_rate(s, k)
            else:
                qp.x_lb[cols] = 0.0
                qp.x_ub[cols] = 0.0

        # Inequalities: joint torque (9j) and contact stability (9k) on lambda + dt w.
        qp.NeutralizeInequalities()
        n = self.n
        qp.A_in[:n] = A_J
        qp.lb[:n] = (-self.tau_max - b_J) / dt
        qp.ub[:n] = (self.tau_max - b_J) / dt
        row = n
        for k in range(4):
            if s.enabled[k] < 0.5:
                continue
            sl = self.w_slices[k]
            C, c_k = self._cones[k].C, self._cones[k].c.copy()
            c_k[0] = -float(s.f_min[k])     # row 0: f_z >= f_min (progressively raised, §4)
            nr = C.shape[0]
            qp.A_in[row:row + nr, nv + sl.start:nv + sl.stop] = self._dt_cone_C[k]
            qp.lb[row:row + nr] = -(C @ lam[sl] + c_k)
            row += nr
        return A, b

    def _bound_switching_rate(self, s: RetargetingState, k: int) -> None:
        """The normal-force rate bounds of a contact being switched (foot_force_accel).

        It only tightens the rate-limit bounds already set on that column, only for the
        switched contact (the others and the posture take up the difference), and only
        on the side its ramp moves; a zero rate (holding that contact's force) always
        stays inside the bounds. Bounding every contact's normal force this way was
        tried: the QP became infeasible within 117 ticks of a removal.
        """
        a = self.force_accel[k]
        if a <= 0:
            return
        qp, dt, j = self.qp, self.config.dt, self.normal_index[k]
        col = self.nv + j
        w_prev = float(s.w[j])
        if s.disabling[k] > 0.5:
            brake = math.sqrt(2.0 * a * max(float(s.lam[j]), 0.0))
            qp.x_lb[col] = min(0.0, max(qp.x_lb[col], w_prev - a * dt, -brake))
        elif s.f_min[k] < self.nominal_f_min[k]:
            qp.x_ub[col] = max(0.0, min(qp.x_ub[col], w_prev + a * dt))


def _pose(R, p) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def _anchor_pose(cmd_state) -> np.ndarray:
    return _pose(np.asarray(cmd_state.anchor_R).reshape(3, 3), cmd_state.anchor_p)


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
            raise ConfigError(f"RetargetingCommand.{name} is not finite: {v!r}")


def fill_fixed_contact_rows(qp, row: int, enabled, is_plane, contact_target, R_E, p_E, J_W,
                            dt: float) -> int:
    """Equality rows "enabled contacts fixed" shared by both QPs (paper (9h) / (11g)):
    J_W u = [e_R; e_p] / dt for plane contacts, J_W,lin u = e_p / dt for point contacts,
    with the (unclamped) error to the pose stored at the switch (contact_target: per
    effector R (9) and p (3)). Fills rows from ``row`` on; returns the next free row."""
    nv = J_W.shape[2]
    for k in range(len(enabled)):
        if enabled[k] < 0.5:
            continue
        t = contact_target[12 * k:12 * k + 12]
        err = se3._pose_error(t[:9].reshape(3, 3), t[9:], R_E[k], p_E[k])
        if is_plane[k]:
            qp.A_eq[row:row + 6, :nv] = J_W[k]
            qp.b_eq[row:row + 6] = err / dt
            row += 6
        else:
            qp.A_eq[row:row + 3, :nv] = J_W[k, 3:]
            qp.b_eq[row:row + 3] = err[3:] / dt
            row += 3
    return row
