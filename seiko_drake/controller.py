"""SEIKO Controller (paper QP (11), eqs. (5), (7), (10), (12); docs/algorithm.md#controller).

The Controller keeps a *flexible* model of the robot: the predicted deflected posture
q_flex and wrenches lambda_flex under the joint springs tau = K (theta_cmd - theta)
(paper eq. (4)), and a joint command offset o = theta_cmd - theta_d. Each 2 ms tick:

1. the feedback law (10) turns the wrench error into effort rates
   lambda_dot_eff = lambda_dot_d + Kp (lambda_d - lambda_read~) + Kd lambda_dot_read;
2. the adaptive torque limits (12) lower tau~_max on joints whose measured torque
   ratio passes the trigger and let it recover slowly otherwise;
3. QP (11) over x = [u; w] (rates of q_flex and lambda_flex) tracks the effort rates
   through the differentiated flexible equilibrium (5)
       S K dtheta_cmd = T [dq; dlambda] + t,   T = [D + S K S^T | -J^T]
   (the "+ S K S^T" is derived in WholeBodyModel.flexible_equilibrium), with the base
   rows as equality (11f), enabled contacts fixed (11g), command limits (11h) and torque
   limits (11i); the offset change follows from (7): o_dot = K^-1 (T_J x + t_J / dt);
4. integration of q_flex, lambda_flex and o.

The robot gets theta_cmd = theta_d_ahead + o (theta_d_ahead = theta_d + 0.006 theta_dot_d),
crossfaded for 2 s after a reset or a contact switch.
"""

import dataclasses
import math
import time
import typing

import numpy as np

from seiko_drake import compiled as compiled_kernels
from seiko_drake import se3
from seiko_drake import terms as T
from seiko_drake.contact_cones import ContactConeParams
from seiko_drake.contacts import make_contacts, pose_error, pose_row
from seiko_drake.errors import ConfigError, InputError
from seiko_drake.layout import EffectorLayout
from seiko_drake.model import WholeBodyModel
from seiko_drake.qp import (
    DenseQp, InitialQpDiagnostics, QpDiagnostics, QpResult, kDiagnosticsSize,
)
from seiko_drake.state import Field, StateCodec
from seiko_drake.terms import QpAssembly, assemble
from seiko_drake.terms.kernel import ControllerKernel, check_assembly
from seiko_drake.timing import LOOKAHEAD_S, PERIOD_S

__all__ = ["ControllerConfig", "ControllerInput", "ControllerState", "ControllerTick",
           "SeikoControllerCore", "STARTUP_TICKS"]


def _state_fields(m: WholeBodyModel, layout: EffectorLayout) -> list[Field]:
    n, ne, nw = m.n, layout.count, layout.wrench_size
    return [
        Field("q", m.nq),               # q_flex
        Field("lam", nw),               # lambda_flex, stacked like the Retargeting's
        Field("w", nw),                 # last wrench rate of lambda_flex (filter, eq. 13)
        Field("o", n),                  # command offset
        Field("o_dot", n),              # last offset rate
        Field("o_hold", n),             # offset frozen at the last crossfade start
        Field("crossfade", 1),          # 0 -> 1 over crossfade_s after a reset / switch
        Field("tau_max", n),            # adaptive torque limits tau~_max, eq. (12)
        Field("tau_read_filtered", n),  # low-pass of the measured torques
        Field("tau_f", n),              # tau_flex = K (theta_cmd - theta_flex)
        Field("enabled", ne, flag=True),
        Field("contact_target", 12 * ne, (ne, 12)),  # flex-model pose at its switch
        Field("initialized", 1, flag=True),
        Field("ticks", 1),              # updates since reset (capped), see step
        Field("diagnostics", kDiagnosticsSize),
    ]


#: Ticks after a reset before the wrench feedback and the filter's integration start.
STARTUP_TICKS = 2


@dataclasses.dataclass
class ControllerConfig:
    """Weights, gains and limits; defaults from docs/algorithm.md#controllerconfig unless said."""
    solver: str = "daqp"
    derivative: str = "closed_form"    # or "autodiff" (the slow reference path)
    # QP (11) filled by one compiled kernel, or "terms" (the term objects, the reference;
    # seiko_drake.terms.kernel)
    assembly: str = "compiled"
    enabled: bool = True               # False: theta_cmd = theta_d (Retargeting only)
    torque_limits: bool = True         # False: drop (11i) and law (12) (robustness grid)
    # Feedback law (10), rate form (docs/algorithm.md#feedback-law): Kp in 1/s, Kd
    # dimensionless.
    Kp: float = 1.0                    # reference 0.2; docs/decisions.md#feedback-gain-kp
    Kd: float = 0.02                   # paper's value (RhIO 0.005), docs/decisions.md#kd-value
    # +1 = the authors' implementation (+Kd lambda_dot_read), -1 = the paper's printed
    # sign; - is unstable here (docs/decisions.md#damping-sign).
    damping_sign: float = 1.0
    # Costs, paper (11b)-(11e) (docs/algorithm.md#controller-costs).
    base_weight: float = 1e-6
    foot_effort_weight: float = 0.1
    hand_effort_weight: float = 10.0
    command_rate_weight: float = 1e3   # (11e) on o_dot
    command_offset_weight: float = 1e2  # (11d) on o + dt o_dot (radians)
    foot_position_weight: float = 200.0
    foot_orientation_weight: float = 20.0
    hand_position_weight: float = 20.0
    enabled_hand_orientation_weight: float = 100.0
    # Limits, paper (11f)-(11i) (docs/algorithm.md#controller-constraints).
    offset_max: float = 0.5            # rad
    # Torque law (12) (docs/algorithm.md#torque-limit-law).
    torque_trigger_ratio: float = 0.75  # law (12)'s trigger r (0.6 in the far-reach run)
    torque_eps1: float = 1.0           # N m
    torque_eps2_rate: float = 10.0     # N m/s (0.02 N m per tick)
    torque_eps3_ratio: float = 0.1     # x tau_URDF (ratio band)
    torque_filter_hz: float = 2.0      # measured torque low-pass of law (12)
    # Switching (docs/algorithm.md#contact-synchronisation-and-crossfade,
    # docs/algorithm.md#flexible-equilibrium-step).
    run_init_iterations: int = 3
    run_init_elastic_weight: float = 1.0  # x k_i
    crossfade_s: float = 2.0
    # The Controller resets (and its feedback starts) at this time, after the touchdown
    # transient; before it theta_d_ahead holds the posture
    # (docs/decisions.md#controller-start-time).
    start_time_s: float = 0.5

    def validate(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"ControllerConfig.{f.name} must be finite, got {v!r}")
        if not self.start_time_s >= 0:
            raise ConfigError(f"ControllerConfig.start_time_s must be >= 0, got "
                              f"{self.start_time_s!r}")
        for name in ("crossfade_s", "offset_max", "torque_filter_hz"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"ControllerConfig.{name} must be > 0, got "
                                  f"{getattr(self, name)!r}")
        for name in ("Kp", "Kd", "torque_trigger_ratio"):
            if getattr(self, name) < 0:
                raise ConfigError(f"ControllerConfig.{name} must be >= 0, got "
                                  f"{getattr(self, name)!r}")
        if self.derivative not in ("closed_form", "autodiff"):
            raise ConfigError(f"ControllerConfig.derivative must be 'closed_form' or "
                              f"'autodiff', got {self.derivative!r}")
        check_assembly("ControllerConfig", self.assembly)
        if self.damping_sign not in (1.0, -1.0):
            raise ConfigError(f"ControllerConfig.damping_sign must be +1 or -1, got "
                              f"{self.damping_sign!r}")
        if self.run_init_iterations < 1:
            raise ConfigError("ControllerConfig.run_init_iterations must be >= 1")


@dataclasses.dataclass
class ControllerInput:
    """One tick of Controller input (stacked wrenches as in the Retargeting)."""
    q_d: np.ndarray
    theta_d_rate: np.ndarray
    lambda_d: np.ndarray
    lambda_d_rate: np.ndarray
    enabled: np.ndarray          # (ne,) bool, the Retargeting's contact set
    lambda_read: np.ndarray      # (m,) filtered measured wrenches (eq. 13)
    lambda_read_rate: np.ndarray  # (m,) their derivative
    tau_read: np.ndarray         # (n,) measured joint torques
    # (ne,) bool or None: contacts whose feedback (10) is held (the health monitor's
    # freeze: a fault on their reading, docs/scenarios.md#health-monitor-pipelinehealth)
    feedback_hold: np.ndarray | None = None


@dataclasses.dataclass
class ControllerState:
    q: np.ndarray
    lam: np.ndarray
    w: np.ndarray
    o: np.ndarray
    o_dot: np.ndarray
    o_hold: np.ndarray
    crossfade: np.ndarray
    tau_max: np.ndarray
    tau_read_filtered: np.ndarray
    tau_f: np.ndarray
    enabled: np.ndarray
    contact_target: np.ndarray
    initialized: np.ndarray
    ticks: np.ndarray
    diagnostics: np.ndarray

    def copy(self) -> "ControllerState":
        # The fields in order (a dataclass's __dict__ keeps them in __init__ order; no
        # dataclasses.fields per tick).
        return ControllerState(*[v.copy() for v in self.__dict__.values()])


@dataclasses.dataclass
class ControllerTick:
    success: bool
    status: str
    message: str
    effort_rate: np.ndarray      # lambda_dot_eff (m,)
    switched: bool


class ControllerQpContext:
    """What the Controller's QP terms read for one tick (seiko_drake.terms.controller)."""
    __slots__ = ("s", "effort", "theta_cmd", "theta_flex", "O", "o0", "T_J", "t_J",
                 "eq_A", "eq_b", "J_W", "R_E", "p_E", "R_d", "p_d", "enabled",
                 "contact_target", "contacts", "dt", "u_cols")
    s: typing.Any
    effort: typing.Any
    theta_cmd: typing.Any
    theta_flex: typing.Any
    O: typing.Any
    o0: typing.Any
    T_J: typing.Any
    t_J: typing.Any
    eq_A: typing.Any
    eq_b: typing.Any
    J_W: typing.Any
    R_E: typing.Any
    p_E: typing.Any
    R_d: typing.Any
    p_d: typing.Any
    enabled: typing.Any
    contact_target: typing.Any
    contacts: typing.Any
    dt: typing.Any
    u_cols: typing.Any


class SeikoControllerCore:
    """QP (11) and its state (docs/algorithm.md#controller)."""

    def __init__(self, model: WholeBodyModel | None = None,
                 config: ControllerConfig | None = None, *, dt: float = PERIOD_S,
                 lookahead_s: float = LOOKAHEAD_S):
        """``dt`` and ``lookahead_s``: the pipeline's period and look-ahead
        (PipelineConfig.period_s / lookahead_s)."""
        self.model = model if model is not None else WholeBodyModel()
        self.config = config if config is not None else ControllerConfig()
        self.config.validate()
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigError(f"SeikoControllerCore: dt must be > 0, got {dt!r}")
        self.dt, self.lookahead_s = float(dt), float(lookahead_s)
        m, c = self.model, self.config
        self.layout = lay = EffectorLayout.from_robot(m.robot)
        self.n, self.nq, self.nv = m.n, m.nq, m.nv
        self.codec = StateCodec(ControllerState, _state_fields(m, lay))
        self.m = lay.wrench_size
        self.nx = self.nv + self.m
        self.vJ = m.v_index
        self.K = m.K
        self.K_inv = 1.0 / m.K
        self.theta_min, self.theta_max = m.reduced_lower, m.reduced_upper
        self.tau_urdf = m.effort
        self.effort_weights = np.concatenate([
            np.full(slot.size, c.foot_effort_weight if slot.is_foot else c.hand_effort_weight)
            for slot in lay])
        # The contacts' fixed rows only (the Controller has no contact-stability rows).
        self.contacts = make_contacts(lay, lambda slot: ContactConeParams(), self.nv, self.dt)
        # QP: base 6 + contact equalities; command rows n + torque rows n.
        self.qp = DenseQp(self.nx, 6 + self.m, 2 * self.n, solver=c.solver)
        self._asm = QpAssembly(self.qp, 2 * self.n + 6 * lay.count)
        self.diagnostics = QpDiagnostics()
        #: Wall time (s) of the phases of the last tick (see SeikoRetargetingCore.timing).
        self.timing = {"model": 0.0, "assembly": 0.0, "solve": 0.0, "integration": 0.0}
        sel_uJ = np.zeros((self.n, self.nx))
        sel_uJ[np.arange(self.n), self.vJ] = 1.0
        self._K_sel_uJ = self.K[:, None] * sel_uJ       # K S^T on x = [u; w]
        self.terms = self._make_terms()
        self._kernel = ControllerKernel(self) if c.assembly == "compiled" else None
        if self._kernel is not None:
            self._kernel.warm_up(ControllerKernel.zero_tick(self))
        self._alpha_tau = _lowpass_alpha(c.torque_filter_hz, self.dt)
        if m.compiled:   # compiled (or loaded) now, not in a tick
            z = np.zeros(self.n)
            compiled_kernels.torque_law(z, z, 0.5, z, z, self.tau_urdf, 0.7, 1.0, 0.02, 0.1,
                                        True)
        self._ctx = ControllerQpContext()
        self._ctx.contacts, self._ctx.dt, self._ctx.u_cols = self.contacts, self.dt, \
            slice(0, self.nv)

    def _make_terms(self) -> list:
        """QP (11) as a list of terms; the costs in this order (their sum's order)."""
        c = self.config
        terms = [
            T.BaseRegularization(c.base_weight),
            T.EffortTracking(self.effort_weights),
            T.CommandRate(c.command_rate_weight),
            T.CommandOffset(c.command_offset_weight),
            T.FreeEffectorTracking(
                np.array([c.foot_orientation_weight] * 3 + [c.foot_position_weight] * 3),
                c.hand_position_weight, c.enabled_hand_orientation_weight),
            T.BaseEquilibrium(),
            T.FixedContacts(),
            T.WrenchRateBounds(None),
            T.CommandLimits(self.theta_min, self.theta_max, c.offset_max),
        ]
        if c.torque_limits:
            terms.append(T.FlexTorqueLimits(self.K, self._K_sel_uJ))
        return terms

    # ---- state ---------------------------------------------------------------------
    def initial_state(self, inp: ControllerInput) -> ControllerState:
        """Reset: q_flex = q_d, o = 0, lambda_flex = lambda_d, then run_init iterations."""
        m, lay = self.model, self.layout
        enabled = np.asarray(inp.enabled, dtype=bool)
        s = ControllerState(
            q=np.array(inp.q_d, dtype=float),
            lam=np.array(inp.lambda_d, dtype=float) * lay.axes(enabled),
            w=np.zeros(self.m), o=np.zeros(self.n),
            o_dot=np.zeros(self.n), o_hold=np.zeros(self.n), crossfade=np.zeros(1),
            tau_max=self.tau_urdf.copy(), tau_read_filtered=np.abs(inp.tau_read).copy(),
            tau_f=np.zeros(self.n), enabled=enabled.copy(),
            contact_target=np.zeros((lay.count, 12)), initialized=np.ones(1, dtype=bool),
            ticks=np.zeros(1), diagnostics=InitialQpDiagnostics())
        m.set_configuration(s.q)
        for slot in lay:
            R, p = m.effector_pose(slot.name)
            s.contact_target[slot.index] = pose_row(R, p)
        theta_cmd = inp.q_d[m.q_index] + s.o
        for _ in range(self.config.run_init_iterations):
            self.run_init(s, theta_cmd)
        s.tau_f = self.K * (theta_cmd - s.q[m.q_index])
        if not self.config.enabled:
            s.crossfade[0] = 1.0
        return s

    # ---- the flexible-equilibrium Newton step -------------------------------------------
    def run_init(self, s: ControllerState, theta_cmd: np.ndarray) -> None:
        """One Newton step towards the flexible equilibrium under theta_cmd, in place.

        min 1e-6 |dq_B|^2 + sum_j w k_j (theta_j + dtheta_j - theta_cmd_j)^2
            + sum_c W_c |lambda_c + dlambda_c|^2
        s.t. enabled contacts fixed (J_W dq = e) and the FULL equilibrium T d + t = 0.
        Equality-constrained: solved by its KKT system over the enabled wrenches only.
        """
        self.model.set_configuration(s.q)
        axes = self.layout.axes(s.enabled)
        H, g, A, b, nd = self._run_init_system(s, theta_cmd, axes)
        KKT = np.zeros((nd + A.shape[0], nd + A.shape[0]))
        KKT[:nd, :nd] = H
        KKT[:nd, nd:] = A.T
        KKT[nd:, :nd] = A
        rhs = np.concatenate([-g, b])
        try:
            sol = np.linalg.solve(KKT, rhs)
        except np.linalg.LinAlgError:  # degenerate contact set: least-squares step
            sol, *_ = np.linalg.lstsq(KKT, rhs, rcond=None)
        delta = sol[:nd]
        if not np.all(np.isfinite(delta)):
            return
        s.q = se3.integrate(s.q, delta[:self.nv], 1.0)
        s.lam[axes] += delta[self.nv:]

    def _run_init_system(self, s: ControllerState, theta_cmd, axes):
        """The cost (H, g) and equalities (A, b) of :meth:`run_init`'s step."""
        m, c = self.model, self.config
        T_, t = self._flexible_equilibrium(theta_cmd, s.lam * axes)
        cols = np.concatenate([np.arange(self.nv), self.nv + np.flatnonzero(axes)])
        T_ = T_[:, cols]
        nd = cols.size
        H = np.zeros((nd, nd))
        g = np.zeros(nd)
        H[np.arange(6), np.arange(6)] = 1e-6
        theta = s.q[m.q_index]
        kw = c.run_init_elastic_weight * self.K
        H[self.vJ, self.vJ] += kw
        g[self.vJ] += kw * (theta - theta_cmd)
        W = self.effort_weights[axes]
        idx = np.arange(self.nv, nd)
        H[idx, idx] += W
        g[idx] += W * s.lam[axes]
        rows_A, rows_b = [T_], [-t]
        for ct in self.contacts:
            if not s.enabled[ct.index]:
                continue
            R, p = m.effector_pose(ct.name)
            err = pose_error(s.contact_target[ct.index], R, p)
            A = np.zeros((ct.fixed_size, nd))
            A[:, :self.nv] = m.frame_jacobian(ct.name)[ct.fixed]
            rows_A.append(A)
            rows_b.append(err[ct.fixed])
        return H, g, np.vstack(rows_A), np.concatenate(rows_b), nd

    def _flexible_equilibrium(self, theta_cmd, lam):
        """T, t of eq. (5) at the model's configuration (closed form, or the AutoDiffXd
        reference derivative when config.derivative == "autodiff")."""
        m, names = self.model, self.layout.names
        T_, t = m.flexible_equilibrium(theta_cmd, names, lam)
        if self.config.derivative == "autodiff":
            T_[:, :self.nv] = m.equilibrium_derivative_autodiff(names, lam)
            T_[self.vJ, self.vJ] += self.K
        return T_, t

    # ---- commands --------------------------------------------------------------------
    def theta_cmd(self, s: ControllerState, theta_d: np.ndarray,
                  theta_d_rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(theta_cmd, its rate) sent to the servos: theta_d_ahead + crossfaded offset."""
        c = self.config
        ahead = theta_d + self.lookahead_s * theta_d_rate
        if not c.enabled:
            return ahead, np.array(theta_d_rate, dtype=float)
        r = float(s.crossfade[0])
        o = s.o_hold + r * (s.o - s.o_hold)
        return ahead + o, theta_d_rate + r * s.o_dot

    def effort_rate(self, inp: ControllerInput) -> np.ndarray:
        """Feedback law (10) in rate form."""
        c = self.config
        rate = (inp.lambda_d_rate + c.Kp * (inp.lambda_d - inp.lambda_read)
                + c.damping_sign * c.Kd * inp.lambda_read_rate)
        if inp.feedback_hold is not None and np.any(inp.feedback_hold):
            # Frozen integrators: a held contact's lambda_flex follows lambda_d's rate and
            # keeps the correction it had integrated (no integration of a bad reading).
            held = self.layout.axes(inp.feedback_hold)
            rate[held] = inp.lambda_d_rate[held]
        return rate

    # ---- one tick ---------------------------------------------------------------------
    def step(self, s: ControllerState, inp: ControllerInput
             ) -> tuple[ControllerState, ControllerTick]:
        """One tick: contact sync, torque law (12), feedback (10), QP (11), integration."""
        m, c = self.model, self.config
        _check_input(inp)
        s = self.initial_state(inp) if not s.initialized[0] else s.copy()
        if s.diagnostics[6] > 0:
            self.diagnostics.SetFromVector(s.diagnostics)
        else:
            self.diagnostics.Reset()
        theta_d = inp.q_d[m.q_index]
        s.crossfade[0] = min(1.0, s.crossfade[0] + self.dt / c.crossfade_s)
        switched = self._sync_contacts(s, inp, theta_d)
        self._torque_law(s, inp)
        axes = self.layout.axes(s.enabled)
        effort = self._effort(s, inp, axes)
        if not c.enabled:
            # Retargeting only: the flex model follows the unchanged (zero) offset.
            self.run_init(s, theta_d + s.o)
            s.tau_f = self.K * (theta_d + s.o - s.q[m.q_index])
            s.w[:] = 0.0
            return s, ControllerTick(True, "disabled", "", effort, switched)
        theta_cmd = theta_d + s.o
        result, A_T, t = self._solve(s, inp, theta_cmd, effort, axes)
        self.diagnostics.Record(result)
        s.diagnostics = self.diagnostics.CopyToVector()
        if not result.success:
            # Hold: offset and flex state unchanged, nothing NaN leaves.
            s.o_dot[:] = 0.0
            s.w[:] = 0.0
            return s, ControllerTick(False, result.status, result.message, effort, switched)
        t_int = time.perf_counter()
        self._integrate(s, result.x, A_T, t, theta_d, axes)
        self.timing["integration"] = time.perf_counter() - t_int
        return s, ControllerTick(True, result.status, "", effort, switched)

    def _sync_contacts(self, s: ControllerState, inp: ControllerInput, theta_d) -> bool:
        """Follows the Retargeting's contact set; a switch re-solves the flexible
        equilibrium and restarts the output crossfade from the offset being sent."""
        m, c = self.model, self.config
        switched = False
        for slot in self.layout:
            k, want = slot.index, bool(inp.enabled[slot.index])
            if want and not s.enabled[k]:
                m.set_configuration(s.q)
                R, p = m.effector_pose(slot.name)
                s.contact_target[k] = pose_row(R, p)
                s.enabled[k] = True
                s.lam[slot.wrench] = 0.0
                switched = True
            elif not want and s.enabled[k]:
                s.enabled[k] = False
                s.lam[slot.wrench] = 0.0
                switched = True
        if switched:
            theta_cmd_now = theta_d + s.o
            for _ in range(c.run_init_iterations):
                self.run_init(s, theta_cmd_now)
            r = float(s.crossfade[0])
            s.o_hold = s.o_hold + r * (s.o - s.o_hold)   # the offset being sent now
            s.crossfade[0] = 0.0
        return switched

    def _torque_law(self, s: ControllerState, inp: ControllerInput) -> None:
        """Torque law (12) on a low-pass filtered measurement: a joint whose torque ratio
        passes the trigger gets its limit lowered to |tau_flex| + eps1; below the trigger
        minus the band, the limit recovers at eps2_rate."""
        c = self.config
        if self.model.compiled:   # the same operations in one call (bit-identical)
            s.tau_read_filtered, s.tau_max = compiled_kernels.torque_law(
                s.tau_read_filtered, np.array(inp.tau_read, dtype=float),
                self._alpha_tau, s.tau_f, s.tau_max, self.tau_urdf,
                c.torque_trigger_ratio, c.torque_eps1, c.torque_eps2_rate * self.dt,
                c.torque_eps3_ratio, c.torque_limits)
            return
        a = self._alpha_tau
        s.tau_read_filtered = a * s.tau_read_filtered + (1 - a) * np.abs(inp.tau_read)
        if not c.torque_limits:
            return
        rho = s.tau_read_filtered / self.tau_urdf
        r = c.torque_trigger_ratio
        tighten = (rho > r) & (np.abs(s.tau_f) + c.torque_eps1 < s.tau_max)
        relax = (~tighten & (rho < r - c.torque_eps3_ratio)
                 & (s.tau_max < self.tau_urdf))
        s.tau_max = np.where(tighten, np.abs(s.tau_f) + c.torque_eps1, s.tau_max)
        s.tau_max = np.where(relax, s.tau_max + c.torque_eps2_rate * self.dt, s.tau_max)

    def _effort(self, s: ControllerState, inp: ControllerInput, axes) -> np.ndarray:
        """The effort rates lambda_dot_eff of law (10), on the enabled contacts' axes."""
        # The measured-wrench feedback starts once the filter holds a real measurement:
        # the plant's sampled sensor ports read zero before its first step (t = 0), so
        # the first ticks after a reset use the feed-forward lambda_dot_d only (and the
        # filter passes the measurement through while `integrating` is 0).
        s.ticks[0] = min(s.ticks[0] + 1.0, 1e6)
        if s.ticks[0] <= STARTUP_TICKS:
            return inp.lambda_d_rate * axes
        # The feedback part of (10) ramps in with the output crossfade: only the
        # crossfaded share r of the offset reaches the robot, so full-gain feedback would
        # wind the offset up (docs/decisions.md#feedback-during-the-crossfade).
        r = float(s.crossfade[0])
        return (inp.lambda_d_rate + r * (self.effort_rate(inp) - inp.lambda_d_rate)) * axes

    def _solve(self, s, inp, theta_cmd, effort, axes):
        """Assembles and solves QP (11); returns (result, T, t) of eq. (5)."""
        A_T = t = None
        try:
            A_T, t = self._build_qp(s, inp, theta_cmd, effort, axes)
            t_solve = time.perf_counter()
            result = self.qp.Solve()
            self.timing["solve"] = time.perf_counter() - t_solve
        except (ConfigError, InputError) as err:
            result = QpResult(None, "invalid_input", False, -1, 0.0, math.inf, math.inf,
                              self.qp.solver_name(), str(err))
        return result, A_T, t

    def _integrate(self, s: ControllerState, x, A_T, t, theta_d, axes) -> None:
        """q_flex, lambda_flex and the offset o (o_dot from eq. (7)), clamped to the
        offset and command limits."""
        m, c, dt = self.model, self.config, self.dt
        u, w = x[:self.nv], x[self.nv:]
        o_dot = self.K_inv * (A_T[self.vJ] @ x + t[self.vJ] / dt)
        s.q = se3.integrate_unchecked(s.q, u, dt)
        s.lam = (s.lam + dt * w) * axes
        s.w = w * axes
        o_new = s.o + dt * o_dot
        o_new = np.minimum(np.maximum(o_new, -c.offset_max), c.offset_max)
        o_new = np.minimum(np.maximum(o_new, self.theta_min - theta_d),
                           self.theta_max - theta_d)
        s.o_dot = (o_new - s.o) / dt
        s.o = o_new
        s.tau_f = self.K * (theta_d + s.o - s.q[m.q_index])

    def _build_qp(self, s: ControllerState, inp: ControllerInput, theta_cmd, effort, axes):
        """Fills QP (11) on the flex model; returns (T, t) of eq. (5)."""
        m, dt, vJ = self.model, self.dt, self.vJ
        t0 = time.perf_counter()
        m.set_configuration(s.q)
        T_, t = self._flexible_equilibrium(theta_cmd, s.lam * axes)
        self.timing["model"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        ctx = self._ctx
        if self._kernel is None:           # the terms' own inputs (the kernel forms them)
            ctx.T_J, ctx.t_J = T_[vJ], t[vJ]
            ctx.O = self.K_inv[:, None] * ctx.T_J          # o_dot = O x + o0
            ctx.o0 = self.K_inv * ctx.t_J / dt
        # Kinematics of the flex model (cached read-only views) and the effector poses
        # of the goal model q_d (poses only: no full forward-kinematics pass).
        ctx.J_W = m.frame_jacobians()
        ctx.R_E, ctx.p_E = m.effector_poses()
        ctx.R_d, ctx.p_d = m.effector_poses_at(inp.q_d)
        ctx.s, ctx.effort, ctx.theta_cmd, ctx.theta_flex = s, effort, theta_cmd, \
            s.q[m.q_index]
        ctx.eq_A, ctx.eq_b = T_, t
        ctx.enabled, ctx.contact_target = s.enabled, s.contact_target
        if self._kernel is not None:
            self._kernel.assemble(ctx)
        else:
            assemble(self._asm, self.terms, ctx)
        self.timing["assembly"] = time.perf_counter() - t0
        return T_, t


_INPUT_FIELDS = ("q_d", "theta_d_rate", "lambda_d", "lambda_d_rate", "lambda_read",
                 "lambda_read_rate", "tau_read")


def _check_input(inp: ControllerInput) -> None:
    """Non-finite input is refused. Fast path: ONE sum over all the inputs is finite iff
    every entry is (barring an overflow); only if it is not are the arrays searched."""
    values = [np.ravel(getattr(inp, name)) for name in _INPUT_FIELDS]
    if math.isfinite(np.concatenate(values).sum()):
        return
    for name, v in zip(_INPUT_FIELDS, values):
        if not np.isfinite(v).all():
            raise InputError(f"SeikoController: input {name!r} is not finite")


def _lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    w = 2 * math.pi * cutoff_hz
    return (1 - w * dt / 2) / (1 + w * dt / 2)
