"""The health monitor as a Drake LeafSystem (issue 21); its logic is
:class:`seiko_drake.health.HealthCore` (checks, policies and their thresholds)."""
from __future__ import annotations

import logging

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from seiko_drake.health import HealthConfig, HealthCore, HealthInput
from seiko_drake.layout import EffectorLayout
from seiko_drake.qp import kDiagnosticsNames
from seiko_drake.systems.command_ports import (COMMAND_PORTS, CommandInputPorts,
                                                CommandOutputPorts)
from seiko_drake.systems.controller import DIAGNOSTICS_NAMES
from seiko_drake.systems.retargeting import diagnostics_names

__all__ = ["HealthMonitor", "status_names"]

_LOG = logging.getLogger("seiko_drake.health")
_STREAK = kDiagnosticsNames.index("consecutive_failures")
_COMMANDS = COMMAND_PORTS


def status_names(layout: EffectorLayout) -> tuple[str, ...]:
    """The ``status`` output's entries."""
    return tuple(f"{kind}_{e}" for kind in ("dropped", "stopped", "refused", "push_ended")
                 for e in layout.names) + ("fade", "safe_stop", "events")


class HealthMonitor(CommandInputPorts, CommandOutputPorts, LeafSystem):
    """Checks the sensors and the QPs every tick and applies the policies of
    :mod:`seiko_drake.health` to what the pipeline reads and sends.

    .. pydrake_system::

        name: HealthMonitor
        input_ports:
        - wrench_<e> (per effector)
        - wrench_<e>_W (per effector)
        - ft_<e> (per effector, optional)
        - lambda_flex
        - lambda_d
        - contact_state
        - integrating
        - controller_diagnostics
        - retargeting_diagnostics
        - joint_position
        - joint_torque
        - joint_velocity (optional)
        - controller_desired_state
        - retargeting_desired_state
        - velocity_command (optional)
        - pose_command_active (optional)
        - contact_desired (optional)
        - push_mode (optional)
        - push_force_rate (optional)
        output_ports:
        - wrench_<e> (per effector)
        - wrench_<e>_W (per effector)
        - velocity_command
        - pose_command_active
        - contact_desired
        - push_mode
        - push_force_rate
        - desired_state
        - feedback_hold
        - status

    Between the ReadModel and its consumers (the complementary filter reads
    ``wrench_<e>``, the admittance ``wrench_<e>_W``), between the operator's commands and
    the Retargeting, and between the Controller and the servos (``desired_state``: the
    Controller's command faded to the Retargeting's look-ahead command on ``fade`` and
    ``safe_stop``; never non-finite). ``ft_<e>``: the raw F/T reading (sensor frame) of
    an effector with an F/T sensor, for the frozen check (unconnected: the ReadModel's
    reading is checked); ``joint_velocity`` with the command it sends and the robot's K
    and D, for the servo-tracking check (unconnected: no servo check).
    ``feedback_hold`` (ne, to the Controller): 1 for a contact whose feedback (10) is held
    (``freeze``). ``status``: :func:`status_names`. The state (the
    HealthState and the events so far) is one abstract state updated at the 500 Hz tick;
    :meth:`events` reads the events of a context.
    """

    def __init__(self, layout: EffectorLayout, *, n: int, weight_n: float,
                 velocity_limit, config: HealthConfig | None = None, dt: float = 0.002,
                 **robot):
        """``robot``: the HealthCore's keyword arguments of what the robot is and senses
        (joint_names, effort_limit, normal_max, stiffness, damping, ft_sensor,
        free_sensed, ft_noise_std)."""
        super().__init__()
        self.layout = lay = layout
        self._core = core = HealthCore(lay, weight_n=weight_n, velocity_limit=velocity_limit,
                                       config=config, dt=dt, **robot)
        ne, nw = lay.count, lay.wrench_size
        self._state = self.DeclareAbstractState(
            AbstractValue.Make((core.initial_state(), ())))
        self.DeclarePeriodicUnrestrictedUpdateEvent(dt, 0.0, self._update)
        vec = self.DeclareVectorInputPort
        self._in = {name: vec(name, size) for name, size in (
            ("lambda_flex", nw), ("lambda_d", nw), ("contact_state", 3 * ne),
            ("integrating", 1), ("controller_diagnostics", len(DIAGNOSTICS_NAMES)),
            ("retargeting_diagnostics", len(diagnostics_names(lay))), ("joint_position", n),
            ("joint_torque", n), ("joint_velocity", n), ("controller_desired_state", 2 * n),
            ("retargeting_desired_state", 2 * n), ("velocity_command", 6 * ne),
            ("pose_command_active", ne), ("contact_desired", ne), ("push_mode", ne),
            ("push_force_rate", ne))}
        self._defaults = {"velocity_command": np.zeros(6 * ne),
                          "pose_command_active": np.zeros(ne),
                          "contact_desired": np.full(ne, -1.0), "push_mode": np.zeros(ne),
                          "push_force_rate": np.zeros(ne)}
        for slot in lay:
            for suffix in ("", "_W"):
                name = f"wrench_{slot.name}{suffix}"
                self._in[name] = vec(name, slot.size)
            self._in[f"ft_{slot.name}"] = vec(f"ft_{slot.name}", 6)
        self._declare_outputs(n)

    def _declare_outputs(self, n: int) -> None:
        lay, st = self.layout, {self.abstract_state_ticket(self._state)}
        self._out = {}
        fed = {self._in[p].ticket() for p in ("lambda_flex", "contact_state")}
        for slot in lay:
            for suffix in ("", "_W"):
                name = f"wrench_{slot.name}{suffix}"
                self._out[name] = self.DeclareVectorOutputPort(
                    name, slot.size,
                    lambda ctx, out, sl=slot, w=bool(suffix): out.SetFromVector(
                        self._wrench(ctx, sl, w)),
                    prerequisites_of_calc=st | fed | {self._in[name].ticket()})
        commands = st | {self._in[c].ticket() for c in _COMMANDS} | {
            self._in["lambda_d"].ticket()}
        for i, c in enumerate(_COMMANDS):
            self._out[c] = self.DeclareVectorOutputPort(
                c, self._in[c].size(),
                lambda ctx, out, i=i: out.SetFromVector(self._commands(ctx)[i]),
                prerequisites_of_calc=commands)
        self._out["desired_state"] = self.DeclareVectorOutputPort(
            "desired_state", 2 * n, self._desired_state,
            prerequisites_of_calc=st | {self._in["controller_desired_state"].ticket(),
                                        self._in["retargeting_desired_state"].ticket(),
                                        self.time_ticket()})
        self._out["feedback_hold"] = self.DeclareVectorOutputPort(
            "feedback_hold", lay.count,
            lambda ctx, out: out.SetFromVector(
                self._core.feedback_hold(self._value(ctx)[0]).astype(float)),
            prerequisites_of_calc=st)
        self._out["status"] = self.DeclareVectorOutputPort(
            "status", len(status_names(lay)), self._status,
            prerequisites_of_calc=st | {self.time_ticket()})

    @property
    def core(self) -> HealthCore:
        return self._core

    # -- typed port getters (the rule: seiko_drake.systems) -------------------------
    def get_input_port_wrench(self, effector: str):
        return self._in[f"wrench_{self.layout.slot(effector).name}"]

    def get_input_port_wrench_W(self, effector: str):
        return self._in[f"wrench_{self.layout.slot(effector).name}_W"]

    def get_output_port_wrench(self, effector: str):
        return self._out[f"wrench_{self.layout.slot(effector).name}"]

    def get_output_port_wrench_W(self, effector: str):
        return self._out[f"wrench_{self.layout.slot(effector).name}_W"]

    def get_input_port_ft(self, effector: str):
        """The raw F/T reading of ``effector`` (connect only where it has a sensor)."""
        return self._in[f"ft_{self.layout.slot(effector).name}"]

    def get_input_port_joint_velocity(self):
        return self._in["joint_velocity"]

    def get_output_port_feedback_hold(self):
        return self._out["feedback_hold"]

    def get_input_port_lambda_flex(self):
        return self._in["lambda_flex"]

    def get_input_port_lambda_d(self):
        return self._in["lambda_d"]

    def get_input_port_contact_state(self):
        return self._in["contact_state"]

    def get_input_port_integrating(self):
        return self._in["integrating"]

    def get_input_port_controller_diagnostics(self):
        return self._in["controller_diagnostics"]

    def get_input_port_retargeting_diagnostics(self):
        return self._in["retargeting_diagnostics"]

    def get_input_port_joint_position(self):
        return self._in["joint_position"]

    def get_input_port_joint_torque(self):
        return self._in["joint_torque"]

    def get_input_port_controller_desired_state(self):
        return self._in["controller_desired_state"]

    def get_input_port_retargeting_desired_state(self):
        return self._in["retargeting_desired_state"]

    def get_output_port_desired_state(self):
        return self._out["desired_state"]

    def get_output_port_status(self):
        return self._out["status"]

    def events(self, context) -> list[dict]:
        """The events (t, what, target, why, action) of a context of this system."""
        return list(self._value(context)[1])

    # -- internals ----------------------------------------------------------------------
    def _value(self, context):
        return context.get_abstract_state(self._state).get_value()

    def _read(self, context, name):
        port = self._in[name]
        if name in self._defaults and not port.HasValue(context):
            return self._defaults[name]
        return port.Eval(context)

    def _enabled(self, context):
        return self._read(context, "contact_state")[:self.layout.count] > 0.5

    def _optional(self, context, name):
        port = self._in[name]
        return port.Eval(context) if port.HasValue(context) else None

    def _raw_ft(self, context):
        """(6 ne) the connected raw F/T readings, NaN rows for the others (or None)."""
        raw = [self._optional(context, f"ft_{e}") for e in self.layout.names]
        if all(r is None for r in raw):
            return None
        return np.concatenate([np.full(6, np.nan) if r is None else r for r in raw])

    def _input(self, context) -> HealthInput:
        lay, r = self.layout, lambda name: self._read(context, name)
        ne = lay.count
        read = np.concatenate([r(f"wrench_{e}") for e in lay.names])
        f_W = np.array([r(f"wrench_{e}_W")[-3:] for e in lay.names])
        streak = max(r("controller_diagnostics")[_STREAK],
                     r("retargeting_diagnostics")[_STREAK])
        return HealthInput(
            t=context.get_time(), read=read, force_W=f_W, lambda_flex=r("lambda_flex"),
            enabled=self._enabled(context),
            disabling=self._read(context, "contact_state")[ne:2 * ne] > 0.5,
            integrating=r("integrating")[0] > 0.5,
            joint_position=r("joint_position"), joint_torque=r("joint_torque"),
            velocity=r("velocity_command"), pose_active=r("pose_command_active") > 0.5,
            contact_desired=r("contact_desired"), push_mode=r("push_mode"),
            lambda_d=r("lambda_d"), qp_streak=int(streak), raw_ft=self._raw_ft(context),
            joint_velocity=self._optional(context, "joint_velocity"),
            command=self._command(context))

    def _update(self, context, state):
        s, events = self._value(context)
        s_next, new = self._core.step(s, self._input(context))
        for e in new:   # reported as it happens (the terminal of a live run)
            _LOG.warning("t = %.3f s: %s on %s: %s -> %s", e["t"], e["what"], e["target"],
                         e["why"], e["action"])
        state.get_mutable_abstract_state(self._state).set_value((s_next, events + tuple(new)))
        return EventStatus.Succeeded()

    def _wrench(self, context, slot, world: bool) -> np.ndarray:
        s = self._value(context)[0]
        name = f"wrench_{slot.name}{'_W' if world else ''}"
        value = np.array(self._in[name].Eval(context), dtype=float)
        k = slot.index
        if not (s.dropped[k] or not np.isfinite(value).all()):
            return value
        if world:
            return np.zeros(slot.size)   # the admittance does not move on a bad F/T
        enabled = self._enabled(context)
        return self._read(context, "lambda_flex")[slot.wrench] if enabled[k] \
            else np.zeros(slot.size)

    def _commands(self, context) -> tuple:
        s = self._value(context)[0]
        r = lambda name: self._read(context, name)   # noqa: E731
        return self._core.commands(s, r("velocity_command"), r("pose_command_active"),
                                   r("contact_desired"), r("push_mode"),
                                   r("push_force_rate"), r("lambda_d"))

    def _desired_state(self, context, output) -> None:
        output.SetFromVector(self._command(context))

    def _command(self, context) -> np.ndarray:
        """What the servos are sent: the Controller's command, faded on fade."""
        s = self._value(context)[0]
        ctrl = self._in["controller_desired_state"].Eval(context)
        rt = self._in["retargeting_desired_state"].Eval(context)
        a = self._core.fade_ratio(s, context.get_time())
        cmd = (1.0 - a) * ctrl + a * rt if a > 0.0 else np.array(ctrl)
        if not np.isfinite(cmd).all():   # never a NaN to the servos
            cmd = np.array(rt) if np.isfinite(rt).all() else np.array(ctrl)
        return cmd

    def _status(self, context, output) -> None:
        s, events = self._value(context)
        output.SetFromVector(np.concatenate([
            s.dropped, s.stopped, s.refused, s.push_ended,
            [self._core.fade_ratio(s, context.get_time()), float(s.safe_stop),
             float(len(events))]]).astype(float))
