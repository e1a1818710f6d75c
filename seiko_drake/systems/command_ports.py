"""The operator-command ports that several systems declare under one set of names.

The Retargeting reads the operator's commands (``velocity_command``,
``pose_command_active``, ``contact_desired``, ``push_mode``, ``push_force_rate``); the
HealthMonitor reads the same commands and outputs them after its guards, so that it sits
between the command source (:class:`seiko_drake.timeline.CommandSourcePorts`) and the
Retargeting. These mixins hold their typed getters (the rule of
:mod:`seiko_drake.systems`) once: a system keeps its ports in the dicts ``_in`` / ``_out``
by port name.
"""
from __future__ import annotations

import typing

__all__ = ["COMMAND_PORTS", "CommandInputPorts", "CommandOutputPorts"]

#: The command ports shared by the Retargeting's inputs and the HealthMonitor's ports.
COMMAND_PORTS = ("velocity_command", "pose_command_active", "contact_desired", "push_mode",
                 "push_force_rate")


class CommandInputPorts:
    """Typed getters of the command input ports (``self._in[name]``)."""
    _in: dict[str, typing.Any]

    def get_input_port_velocity_command(self):
        return self._in["velocity_command"]

    def get_input_port_pose_command_active(self):
        return self._in["pose_command_active"]

    def get_input_port_contact_desired(self):
        return self._in["contact_desired"]

    def get_input_port_push_mode(self):
        return self._in["push_mode"]

    def get_input_port_push_force_rate(self):
        return self._in["push_force_rate"]


class CommandOutputPorts:
    """Typed getters of the command output ports (``self._out[name]``)."""
    _out: dict[str, typing.Any]

    def get_output_port_velocity_command(self):
        return self._out["velocity_command"]

    def get_output_port_pose_command_active(self):
        return self._out["pose_command_active"]

    def get_output_port_contact_desired(self):
        return self._out["contact_desired"]

    def get_output_port_push_mode(self):
        return self._out["push_mode"]

    def get_output_port_push_force_rate(self):
        return self._out["push_force_rate"]
