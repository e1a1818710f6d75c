"""SEIKO Controller as a Drake LeafSystem (paper QP (11), Sec. IV)."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, OutputPort

from seiko_drake.controller import (
    STARTUP_TICKS, ControllerConfig, ControllerInput, SeikoControllerCore,
)
from seiko_drake.model import WholeBodyModel
from seiko_drake.qp import kDiagnosticsNames, kDiagnosticsSize
from seiko_drake.surfaces import apply_contact_frames
from seiko_drake.timing import LOOKAHEAD_S, PERIOD_S

DIAGNOSTICS_NAMES = tuple(f"qp_{name}" for name in kDiagnosticsNames) + (
    "crossfade", "max_abs_offset", "min_torque_limit_ratio")


class SeikoController(LeafSystem):
    """Turns the desired wrenches into joint position commands for the PD servos.

    .. pydrake_system::

        name: SeikoController
        input_ports:
        - q_d
        - theta_d_rate
        - lambda_d
        - lambda_d_rate
        - contact_state
        - lambda_filtered
        - lambda_read_rate
        - joint_torque
        - contact_frames (optional)
        - feedback_hold (optional)
        output_ports:
        - desired_state
        - lambda_flex
        - tau_flex
        - wrench_rate
        - enabled
        - integrating
        - diagnostics

    Inputs: the Retargeting's q_d (nq), theta_d_rate (n), lambda_d and lambda_d_rate (m,
    the stacked wrench of the effector layout), contact_state (3 ne); the complementary
    filter's lambda_filtered and lambda_read_rate (m, eq. (13)); the measured joint
    torques (n); the Retargeting's contact_frames (9 ne, set on this model's point
    contacts every tick; unconnected: the robot file's contact_rpy); ``feedback_hold`` (ne,
    > 0.5: that contact's feedback (10) is held, its integrator frozen; the health
    monitor's; unconnected: none held).

    Control law (docs/algorithm.md#controller): feedback (10) -> effort rates; adaptive
    torque limits (12); QP (11) on the flexible model (eq. (5), + S K S^T); offset rate
    from (7).

    Outputs: ``desired_state`` (2n) = [theta_cmd; theta_cmd rate] for the plant's PD
    servos, theta_cmd = theta_d + lookahead_s theta_d_rate + crossfaded offset o; it reads
    theta_d from the q_d input (this tick's Retargeting output) and o from the state.
    ``lambda_flex``, ``tau_flex`` (the flexible model's prediction), ``wrench_rate`` (the
    lambda_flex rate, w_prev of the complementary filter), ``enabled`` (ne) and
    ``integrating`` (1) for the filter, ``diagnostics`` (:data:`DIAGNOSTICS_NAMES`).

    A failed QP holds the offset and the flex state and is counted on ``diagnostics``;
    nothing NaN leaves. With ``config.enabled = False`` the command is theta_d_ahead (the
    Retargeting-only variant); with ``config.torque_limits = False`` (11i) and (12) are
    dropped.
    """

    def __init__(self, *, model: WholeBodyModel | None = None,
                 config: ControllerConfig | None = None, dt: float = PERIOD_S,
                 lookahead_s: float = LOOKAHEAD_S):
        super().__init__()
        self._core = SeikoControllerCore(model, config, dt=dt, lookahead_s=lookahead_s)
        core = self._core
        m = core.model
        n, nq = m.n, m.nq
        self.layout = lay = core.layout
        ne, nw = lay.count, lay.wrench_size
        self._codec = core.codec
        x0 = np.zeros(self._codec.size)   # "initialized" = 0: reset on the first tick
        self._state_index = self.DeclareDiscreteState(BasicVector(x0))
        self.DeclarePeriodicDiscreteUpdateEvent(core.dt, 0.0, self._update)
        self._ports = {name: self.DeclareVectorInputPort(name, size) for name, size in (
            ("q_d", nq), ("theta_d_rate", n), ("lambda_d", nw), ("lambda_d_rate", nw),
            ("contact_state", 3 * ne), ("lambda_filtered", nw), ("lambda_read_rate", nw),
            ("joint_torque", n), ("contact_frames", 9 * ne), ("feedback_hold", ne))}
        sl = self._codec.slices
        state_only = {self.xd_ticket()}
        self._out: dict[str, OutputPort] = {}
        self._out["desired_state"] = self.DeclareVectorOutputPort(
            "desired_state", 2 * n, self._calc_desired_state,
            prerequisites_of_calc={self.xd_ticket(), self._ports["q_d"].ticket(),
                                   self._ports["theta_d_rate"].ticket()})

        def out(name, size, fn):
            self._out[name] = self.DeclareVectorOutputPort(
                name, size, lambda ctx, o: o.SetFromVector(fn(self._x(ctx))),
                prerequisites_of_calc=state_only)

        integrating = 1.0 if core.config.enabled else 0.0
        out("lambda_flex", nw, lambda x: x[sl["lam"]])
        out("tau_flex", n, lambda x: x[sl["tau_f"]])
        out("wrench_rate", nw, lambda x: x[sl["w"]])
        out("enabled", ne, lambda x: x[sl["enabled"]])
        out("integrating", 1, lambda x: np.array(
            [integrating if x[sl["ticks"]][0] >= STARTUP_TICKS else 0.0]))
        out("diagnostics", len(DIAGNOSTICS_NAMES), self._diagnostics)

    @property
    def core(self) -> SeikoControllerCore:
        return self._core

    # Typed port getters (the rule: seiko_drake.systems).
    def get_input_port_q_d(self):
        return self._ports["q_d"]

    def get_input_port_theta_d_rate(self):
        return self._ports["theta_d_rate"]

    def get_input_port_lambda_d(self):
        return self._ports["lambda_d"]

    def get_input_port_lambda_d_rate(self):
        return self._ports["lambda_d_rate"]

    def get_input_port_contact_state(self):
        return self._ports["contact_state"]

    def get_input_port_lambda_filtered(self):
        return self._ports["lambda_filtered"]

    def get_input_port_lambda_read_rate(self):
        return self._ports["lambda_read_rate"]

    def get_input_port_joint_torque(self):
        return self._ports["joint_torque"]

    def get_output_port_desired_state(self):
        return self._out["desired_state"]

    def get_output_port_lambda_flex(self):
        return self._out["lambda_flex"]

    def get_output_port_tau_flex(self):
        return self._out["tau_flex"]

    def get_output_port_wrench_rate(self):
        return self._out["wrench_rate"]

    def get_output_port_enabled(self):
        return self._out["enabled"]

    def get_output_port_integrating(self):
        return self._out["integrating"]

    def get_output_port_diagnostics(self):
        return self._out["diagnostics"]

    def state_of(self, context):
        return self._codec.unpack(self._x(context))

    def _x(self, context):
        return context.get_discrete_state(self._state_index).get_value()

    def get_input_port_contact_frames(self):
        """The Retargeting's contact_frames (9 ne; unconnected: the robot file's)."""
        return self._ports["contact_frames"]

    def get_input_port_feedback_hold(self):
        """Per contact, > 0.5: its feedback (10) held (unconnected: none)."""
        return self._ports["feedback_hold"]

    def _input(self, context) -> ControllerInput:
        optional = ("contact_frames", "feedback_hold")
        p = {name: port.Eval(context) for name, port in self._ports.items()
             if name not in optional}
        frames = self._ports["contact_frames"]
        if frames.HasValue(context):
            apply_contact_frames(self._core.model, self.layout, frames.Eval(context))
        hold = self._ports["feedback_hold"]
        return ControllerInput(
            q_d=p["q_d"], theta_d_rate=p["theta_d_rate"], lambda_d=p["lambda_d"],
            lambda_d_rate=p["lambda_d_rate"],
            enabled=p["contact_state"][:self.layout.count] > 0.5,
            lambda_read=p["lambda_filtered"], lambda_read_rate=p["lambda_read_rate"],
            tau_read=p["joint_torque"],
            feedback_hold=hold.Eval(context) > 0.5 if hold.HasValue(context) else None)

    def _update(self, context, discrete_state):
        if context.get_time() < self._core.config.start_time_s - 1e-9:
            return EventStatus.DidNothing()   # posture control until the start time
        # Views of the context's vector (no copies): step() copies before it writes.
        s = self._codec.view(self._x(context))
        s_next, _ = self._core.step(s, self._input(context))
        discrete_state.set_value(self._state_index, self._codec.pack(s_next))
        return EventStatus.Succeeded()

    def _calc_desired_state(self, context, output):
        m = self._core.model
        s = self._codec.view(self._x(context))   # read only
        q_d = self._ports["q_d"].Eval(context)
        rate = self._ports["theta_d_rate"].Eval(context)
        theta, theta_rate = self._core.theta_cmd(s, q_d[m.q_index], rate)
        cmd = np.concatenate([theta, theta_rate])
        if not np.all(np.isfinite(cmd)):   # never send NaN to the servos
            cmd = np.concatenate([q_d[m.q_index], np.zeros(m.n)])
        output.SetFromVector(cmd)

    def _diagnostics(self, x):
        s = self._codec.unpack(x)
        out = np.zeros(len(DIAGNOSTICS_NAMES))
        out[:kDiagnosticsSize] = s.diagnostics
        out[kDiagnosticsSize] = s.crossfade[0]
        out[kDiagnosticsSize + 1] = np.max(np.abs(s.o))
        out[kDiagnosticsSize + 2] = np.min(s.tau_max / self._core.tau_urdf) \
            if s.initialized[0] else 1.0
        return out
