"""SEIKO Retargeting as a Drake LeafSystem (paper QP (9); docs/algorithm.md#retargeting)."""
from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, OutputPort

from seiko_drake import se3
from seiko_drake.model import WholeBodyModel
from seiko_drake.qp import kDiagnosticsNames, kDiagnosticsSize
from seiko_drake.errors import InputError
from seiko_drake.layout import EffectorLayout
from seiko_drake.systems.command_ports import CommandInputPorts
from seiko_drake.timing import LOOKAHEAD_S, PERIOD_S
from seiko_drake.retargeting import (
    RetargetingCommand, RetargetingConfig, SeikoRetargetingCore,
)


def diagnostics_names(layout: EffectorLayout) -> tuple[str, ...]:
    """Layout of the ``diagnostics`` output port."""
    return tuple(f"qp_{name}" for name in kDiagnosticsNames) + (
        # the state
        "startup_ramp",
        "base_residual_norm",      # after the post-solve projection (~1e-12 N)
        "base_projection_norm",    # |dlambda| that projection applied (2nd-order error)
    ) + tuple(
        # 1.0 while a requested contact removal cannot complete (the robot cannot
        # balance without that contact), per effector in layout order
        f"stalled_{name}" for name in layout.names) + tuple(
        # seconds a planned-unloaded contact has waited for its measured unload, and
        # the removals the unload timeout made (RetargetingConfig.unload_timeout_s)
        f"unload_wait_{name}" for name in layout.names) + tuple(
        f"unload_timeouts_{name}" for name in layout.names)


class SeikoRetargeting(CommandInputPorts, LeafSystem):
    """Integrates the desired quasi-static state (q_d, lambda_d, tau_d) at 500 Hz.

    .. pydrake_system::

        name: SeikoRetargeting
        input_ports:
        - velocity_command (optional)
        - admittance_velocity (optional)
        - pose_command (optional)
        - pose_command_active (optional)
        - contact_desired (optional)
        - push_mode (optional)
        - push_force_rate (optional)
        - lambda_measured (optional)
        output_ports:
        - q_d
        - theta_d
        - theta_d_rate
        - lambda_d
        - lambda_d_rate
        - tau_d
        - contact_state
        - contact_frames
        - desired_state
        - diagnostics

    Inputs (ne effectors in the order of the robot's effector layout, e.g. left_foot,
    right_foot, left_hand, right_hand for the default robot; world frame of the Retargeting model,
    whose origin is the initial support sole). Flags are 0.0 / 1.0 (> 0.5 = true):

    - ``velocity_command`` (6 ne): per effector twist [w; v] (hands may leave w = 0);
    - ``admittance_velocity`` (6 ne): added for free effectors (EffectorAdmittance);
    - ``pose_command`` (7 ne): per effector [qw qx qy qz x y z], used where
      ``pose_command_active`` (ne) is set;
    - ``contact_desired`` (ne): 1 = enable, 0 = disable, -1 (or unconnected) = no request;
    - ``push_mode`` (ne): pushing-mode flags; ``push_force_rate`` (ne): N/s;
    - ``lambda_measured`` (m): the measured wrenches (the wrench filter's
      lambda_filtered), read only by a removal that waits for the measured unload
      (RetargetingConfig.foot_unload_n / hand_unload_n).

    Outputs (from the discrete state: no direct feedthrough, one-tick delay like
    hardware): ``q_d`` (nq, Drake order), ``theta_d`` and ``theta_d_rate`` (n),
    ``lambda_d`` and ``lambda_d_rate`` (m, the stacked wrench of the layout, feet in the
    sole frame, hands in their contact frames), ``tau_d`` (n), ``contact_state`` (3 ne:
    enabled, disabling, pushing per effector), ``contact_frames`` (9 ne: per effector
    R_MC row-major, a point contact's frame chosen at enabling from the touched surface,
    seiko_drake.surfaces; identity for plane contacts), ``desired_state`` (2n: the look-ahead
    joint command theta_d + lookahead_s theta_d_rate and its rate, the open-loop servo
    command) and ``diagnostics`` (:func:`diagnostics_names`).

    A failed QP holds the state (zero rates), is counted on ``diagnostics`` and never
    produces NaN. The system is double-only (it solves a QP).
    """

    def __init__(self, *, model: WholeBodyModel | None = None,
                 config: RetargetingConfig | None = None,
                 initial_contacts=None, initial_theta=None, dt: float = PERIOD_S,
                 lookahead_s: float = LOOKAHEAD_S, surfaces=None, support_rotation=None):
        super().__init__()
        self._core = SeikoRetargetingCore(model, config, dt=dt, lookahead_s=lookahead_s,
                                          surfaces=surfaces)
        core = self._core
        m = core.model
        self.layout = lay = core.layout
        ne, nw = lay.count, lay.wrench_size
        self._n, self._nq = m.n, m.nq
        self._diagnostics_names = diagnostics_names(lay)
        self._zero_twists = np.zeros(6 * ne)
        self._zero_flags = np.zeros(ne)
        self._no_request = np.full(ne, -1.0)
        for default in (self._zero_twists, self._zero_flags, self._no_request):
            default.flags.writeable = False
        # The measured wrenches are read only when a removal waits for them.
        self._reads_measured = bool(np.any(core.unload_threshold > 0.0))
        s0 = core.initial_state(initial_theta, initial_contacts, R_WS=support_rotation)
        self._codec = core.codec
        self._state_index = self.DeclareDiscreteState(BasicVector(self._codec.pack(s0)))
        self.DeclarePeriodicDiscreteUpdateEvent(core.dt, 0.0, self._update)

        self._in = {
            "velocity_command": self.DeclareVectorInputPort("velocity_command", 6 * ne),
            "admittance_velocity": self.DeclareVectorInputPort("admittance_velocity", 6 * ne),
            "pose_command": self.DeclareVectorInputPort("pose_command", 7 * ne),
            "pose_command_active": self.DeclareVectorInputPort("pose_command_active", ne),
            "contact_desired": self.DeclareVectorInputPort("contact_desired", ne),
            "push_mode": self.DeclareVectorInputPort("push_mode", ne),
            "push_force_rate": self.DeclareVectorInputPort("push_force_rate", ne),
            "lambda_measured": self.DeclareVectorInputPort("lambda_measured", nw),
        }
        state_only = {self.xd_ticket()}
        sl = self._codec.slices
        q_index, vJ = m.q_index, core.vJ
        look = core.lookahead_s

        self._out: dict[str, OutputPort] = {}

        def out(name, size, fn):
            self._out[name] = self.DeclareVectorOutputPort(
                name, size, lambda ctx, o: o.SetFromVector(fn(self._x(ctx))),
                prerequisites_of_calc=state_only)

        out("q_d", m.nq, lambda x: x[sl["q"]])
        out("theta_d", m.n, lambda x: x[sl["q"]][q_index])
        out("theta_d_rate", m.n, lambda x: x[sl["u"]][vJ])
        out("lambda_d", nw, lambda x: x[sl["lam"]])
        out("lambda_d_rate", nw, lambda x: x[sl["w"]])
        out("tau_d", m.n, lambda x: x[sl["tau"]])
        out("contact_state", 3 * ne, lambda x: np.concatenate(
            [x[sl["enabled"]], x[sl["disabling"]], x[sl["pushing"]]]))
        out("contact_frames", 9 * ne, lambda x: x[sl["contact_frame"]])
        out("desired_state", 2 * m.n, lambda x: np.concatenate(
            [x[sl["q"]][q_index] + look * x[sl["u"]][vJ], x[sl["u"]][vJ]]))
        out("diagnostics", len(self._diagnostics_names), self._diagnostics)

    # -- accessors ---------------------------------------------------------------------
    @property
    def core(self) -> SeikoRetargetingCore:
        return self._core

    @property
    def diagnostics_names(self) -> tuple[str, ...]:
        """Names of the ``diagnostics`` output port's entries."""
        return self._diagnostics_names

    # Typed port getters (the rule: seiko_drake.systems).
    def get_input_port_admittance_velocity(self):
        return self._in["admittance_velocity"]

    def get_input_port_pose_command(self):
        return self._in["pose_command"]

    def get_input_port_lambda_measured(self):
        return self._in["lambda_measured"]

    def get_output_port_q_d(self):
        return self._out["q_d"]

    def get_output_port_theta_d(self):
        return self._out["theta_d"]

    def get_output_port_theta_d_rate(self):
        return self._out["theta_d_rate"]

    def get_output_port_lambda_d(self):
        return self._out["lambda_d"]

    def get_output_port_lambda_d_rate(self):
        return self._out["lambda_d_rate"]

    def get_output_port_tau_d(self):
        return self._out["tau_d"]

    def get_output_port_contact_state(self):
        return self._out["contact_state"]

    def get_output_port_contact_frames(self):
        return self._out["contact_frames"]

    def get_output_port_desired_state(self):
        return self._out["desired_state"]

    def get_output_port_diagnostics(self):
        return self._out["diagnostics"]

    def state_of(self, context):
        """The RetargetingState stored in a context of this system."""
        return self._codec.unpack(self._x(context))

    def set_state(self, context, state) -> None:
        context.SetDiscreteState(self._state_index, self._codec.pack(state))

    # -- internals ----------------------------------------------------------------------
    def _x(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state_index).get_value()

    def _read(self, context, name, default):
        port = self._in[name]
        return port.Eval(context) if port.HasValue(context) else default

    def _command(self, context) -> RetargetingCommand:
        ne = self.layout.count
        velocity = self._read(context, "velocity_command", self._zero_twists).reshape(ne, 6)
        admittance = self._read(context, "admittance_velocity",
                                self._zero_twists).reshape(ne, 6)
        active = self._read(context, "pose_command_active", self._zero_flags) > 0.5
        if not self._in["pose_command"].HasValue(context):
            active[:] = False   # no pose to follow
        pose = np.tile(np.eye(4), (ne, 1, 1))
        if active.any():
            poses = self._read(context, "pose_command", np.zeros(7 * ne)).reshape(ne, 7)
            for k in np.flatnonzero(active):
                pose[k, :3, :3] = se3.quat_to_rotation(poses[k, :4])
                pose[k, :3, 3] = poses[k, 4:]
        desired = self._read(context, "contact_desired", self._no_request)
        push_rate = self._read(context, "push_force_rate", self._zero_flags)
        for name, v in (("velocity_command", velocity), ("push_force_rate", push_rate),
                        ("admittance_velocity", admittance)):
            # (one sum is finite iff every entry is, barring an overflow)
            if not math.isfinite(v.sum()) and not np.isfinite(v).all():
                raise InputError(f"SeikoRetargeting: input {name!r} is not finite: {v!r}")
        # (fresh arrays throughout: the command never aliases the defaults above)
        return RetargetingCommand(
            velocity=velocity.copy(), admittance=admittance.copy(), pose=pose,
            pose_active=active,
            contact_desired=np.where(desired > 0.5, 1.0,
                                     np.where(desired > -0.5, 0.0, np.nan)),
            push=self._read(context, "push_mode", self._zero_flags) > 0.5,
            push_rate=np.array(push_rate, dtype=float),
            lambda_measured=self._read(context, "lambda_measured", None)
            if self._reads_measured else None)

    def _update(self, context, discrete_state):
        # Views of the context's vector (no copies): step() copies before it writes.
        s = self._codec.view(self._x(context))
        s_next, _ = self._core.step(s, self._command(context))
        discrete_state.set_value(self._state_index, self._codec.pack(s_next))
        return EventStatus.Succeeded()

    def _diagnostics(self, x) -> np.ndarray:
        s = self._codec.unpack(x)
        core = self._core
        out = np.zeros(len(self._diagnostics_names))
        out[:kDiagnosticsSize] = s.diagnostics
        out[kDiagnosticsSize] = s.ramp[0]
        out[kDiagnosticsSize + 1] = np.linalg.norm(core._base_residual(s))
        out[kDiagnosticsSize + 2] = s.projection[0]
        ne = self.layout.count
        i = kDiagnosticsSize + 3
        out[i:i + ne] = (s.stall_time > core.config.stall_time_s).astype(float)
        out[i + ne:i + 2 * ne] = s.unload_wait
        out[i + 2 * ne:] = s.unload_timeouts
        return out
