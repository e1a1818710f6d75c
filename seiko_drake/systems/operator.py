"""The live operator as a Drake LeafSystem: :class:`MeshcatOperator`.

It has the output ports of :class:`~seiko_drake.timeline.CommandTimeline` (and its
``lambda_d`` input), so either drives the SEIKO Retargeting and nothing else in the
Diagram changes. Where the timeline is a function of time, the operator's outputs are a
pure function of its *command state* (:class:`OperatorCommand`), which lives in the
context as a discrete state vector without update events: the teleop session loop
(:mod:`seiko_drake.teleop`) writes it between two ``Simulator.AdvanceTo`` chunks with
:meth:`MeshcatOperator.set_command`. A run is therefore reproduced by replaying the
sequence of command states at the ticks they were set (the session recording), not by
replaying wall time.

The output formulas are the timeline's, term by term (a twist added to zeros, the
``!PushTo`` rate ``clamp((target - lambda_d normal) / time_constant, +-max_rate)``, the
half-open ``start <= t < end`` test of an external push), so that the recorded timeline
gives bit-identical commands.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from seiko_drake.errors import ConfigError
from seiko_drake.layout import EffectorLayout, default_layout
from seiko_drake.timeline import (
    CommandSourcePorts, ExternalPush, _active, push_to_rate, spatial_force, validate_timeline,
)

__all__ = ["OperatorCommand", "MeshcatOperator"]


@dataclasses.dataclass
class OperatorCommand:
    """The operator's command at one instant (ne effectors in layout order).

    ``velocity`` (ne x 6, [w; v] world), ``contact_desired`` (ne: 1 enable, 0 disable,
    -1 no request), ``push_mode`` (ne flags), ``push_rate`` (ne, N/s, used where
    pushing without a target), ``push_to`` (ne flags: pushing toward ``push_target``
    N with ``push_time_constant_s`` and ``push_max_rate``), and one operator external
    push: ``ext_force`` (3, world N) on the operator's body over [ext_start_s,
    ext_start_s + ext_duration_s) (the end computed as an !ExternalPush's is).
    """
    velocity: np.ndarray
    contact_desired: np.ndarray
    push_mode: np.ndarray
    push_rate: np.ndarray
    push_to: np.ndarray
    push_target: np.ndarray
    push_time_constant_s: float = 0.5
    push_max_rate: float = 10.0
    ext_start_s: float = 0.0
    ext_duration_s: float = 0.0
    ext_force: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    @classmethod
    def idle(cls, ne: int) -> OperatorCommand:
        """No motion, no contact request, no push."""
        z = np.zeros(ne)
        return cls(velocity=np.zeros((ne, 6)), contact_desired=np.full(ne, -1.0),
                   push_mode=z.copy(), push_rate=z.copy(), push_to=z.copy(),
                   push_target=z.copy())

    def copy(self) -> OperatorCommand:
        arrays: dict = {f.name: np.array(getattr(self, f.name), dtype=float)
                        for f in dataclasses.fields(self)
                        if isinstance(getattr(self, f.name), np.ndarray)}
        return dataclasses.replace(self, **arrays)

    # -- the state vector ---------------------------------------------------------------
    @staticmethod
    def size(ne: int) -> int:
        return 6 * ne + 5 * ne + 2 + 2 + 3

    def pack(self) -> np.ndarray:
        return np.concatenate([
            np.asarray(self.velocity, dtype=float).reshape(-1), self.contact_desired,
            self.push_mode, self.push_rate, self.push_to, self.push_target,
            [self.push_time_constant_s, self.push_max_rate, self.ext_start_s,
             self.ext_duration_s], self.ext_force]).astype(float)

    @classmethod
    def unpack(cls, x, ne: int) -> OperatorCommand:
        x = np.asarray(x, dtype=float)
        i = 6 * ne
        parts = [x[i + k * ne:i + (k + 1) * ne].copy() for k in range(5)]
        j = i + 5 * ne
        return cls(velocity=x[:i].reshape(ne, 6).copy(), contact_desired=parts[0],
                   push_mode=parts[1], push_rate=parts[2], push_to=parts[3],
                   push_target=parts[4], push_time_constant_s=float(x[j]),
                   push_max_rate=float(x[j + 1]), ext_start_s=float(x[j + 2]),
                   ext_duration_s=float(x[j + 3]), ext_force=x[j + 4:j + 7].copy())

    def validate(self, ne: int) -> None:
        """Raises ConfigError on a non-finite or badly shaped command (never reaches the
        Retargeting: a NaN there would stop the run)."""
        x = self.pack()
        if x.shape != (self.size(ne),) or not np.isfinite(x).all():
            raise ConfigError(f"OperatorCommand: not a finite command of {ne} effectors: "
                              f"{self!r}")
        if not (self.push_time_constant_s > 0 and self.push_max_rate > 0):
            raise ConfigError("OperatorCommand: push_time_constant_s and push_max_rate "
                              "must be > 0")


class MeshcatOperator(CommandSourcePorts, LeafSystem):
    """The live operator of a teleop session (outputs = a function of its command state).

    .. pydrake_system::

        name: MeshcatOperator
        input_ports:
        - lambda_d (only read while a push toward a target is on)
        output_ports:
        - velocity_command
        - contact_desired
        - push_mode
        - push_force_rate
        - applied_spatial_force

    ``body_index`` is the BodyIndex of the body the operator's push button pushes
    (torso_2_link); ``external_pushes`` are a scenario's own ``!ExternalPush`` events,
    which stay in a teleop session (``body_indices`` maps their bodies to BodyIndex).
    """

    def __init__(self, *, layout: EffectorLayout | None = None, body_index=None,
                 external_pushes=(), body_indices: dict | None = None,
                 nq: int | None = None):
        """``nq``: the size of q_d (default: the default robot's floating base + joints)."""
        super().__init__()
        self.layout = lay = default_layout() if layout is None else layout
        if nq is None:
            from seiko_drake.robot import load_robot_description
            nq = 7 + load_robot_description().n
        self._ne = ne = lay.count
        self._push_body = body_index
        self._external = [e for e in external_pushes]
        validate_timeline(self._external, layout=lay)
        if not all(isinstance(e, ExternalPush) for e in self._external):
            raise ConfigError("MeshcatOperator: external_pushes must be !ExternalPush events")
        self._body_index = dict(body_indices or {})
        for e in self._external:
            if e.body not in self._body_index:
                raise ConfigError(f"MeshcatOperator: no body index for {e.body!r}")
        self._state_index = self.DeclareDiscreteState(
            BasicVector(OperatorCommand.idle(ne).pack()))
        self._lambda_port = self.DeclareVectorInputPort("lambda_d", lay.wrench_size)
        # CommandTimeline's state-sequencing inputs (the live operator sequences by eye:
        # they are accepted, not read) and its pose outputs (no pose command: the operator
        # drives twists).
        self._qd_port = self.DeclareVectorInputPort("q_d", nq)
        self._cs_port = self.DeclareVectorInputPort("contact_state", 3 * ne)
        self._measured_port = self.DeclareVectorInputPort("lambda_measured", lay.wrench_size)
        state = {self.xd_ticket()}
        self._velocity_port = self.DeclareVectorOutputPort(
            "velocity_command", 6 * ne,
            lambda c, o: o.SetFromVector(self._velocity(self.command(c))),
            prerequisites_of_calc=state)
        self._contact_port = self.DeclareVectorOutputPort(
            "contact_desired", ne,
            lambda c, o: o.SetFromVector(self.command(c).contact_desired),
            prerequisites_of_calc=state)
        no_pose = np.tile([1.0, 0, 0, 0, 0, 0, 0], ne)
        self._pose_port = self.DeclareVectorOutputPort(
            "pose_command", 7 * ne, lambda c, o: o.SetFromVector(no_pose),
            prerequisites_of_calc={self.nothing_ticket()})
        self._pose_active_port = self.DeclareVectorOutputPort(
            "pose_command_active", ne, lambda c, o: o.SetFromVector(np.zeros(ne)),
            prerequisites_of_calc={self.nothing_ticket()})
        self._push_mode_port = self.DeclareVectorOutputPort(
            "push_mode", ne, lambda c, o: o.SetFromVector(self.command(c).push_mode),
            prerequisites_of_calc=state)
        self._push_rate_port = self.DeclareVectorOutputPort(
            "push_force_rate", ne, self._calc_push_rate,
            prerequisites_of_calc={self.xd_ticket(), self._lambda_port.ticket()})
        self._force_port = self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_applied_force,
            prerequisites_of_calc={self.xd_ticket(), self.time_ticket()})

    # -- the command state ---------------------------------------------------------------
    @property
    def has_external_pushes(self) -> bool:
        """Always true: the operator's push button needs the station's force input."""
        return True

    @property
    def external_pushes(self) -> list:
        """The scenario's own !ExternalPush events (applied as in a scripted run)."""
        return list(self._external)

    def command(self, context) -> OperatorCommand:
        """The command state stored in ``context`` (this system's context)."""
        return OperatorCommand.unpack(
            context.get_discrete_state(self._state_index).get_value(), self._ne)

    def set_command(self, context, command: OperatorCommand) -> None:
        """Writes the command state (between two AdvanceTo calls: the updates at the
        context's next ticks see it)."""
        command.validate(self._ne)
        context.SetDiscreteState(self._state_index, command.pack())

    # -- outputs --------------------------------------------------------------------------
    def _velocity(self, cmd: OperatorCommand) -> np.ndarray:
        v = np.zeros((self._ne, 6))
        v += cmd.velocity         # like the timeline's sum over events, from zeros
        return v.reshape(6 * self._ne)

    def push_rate(self, cmd: OperatorCommand, lambda_d=None) -> np.ndarray:
        out = np.zeros(self._ne)
        for k, slot in enumerate(self.layout):
            if cmd.push_mode[k] <= 0.5:
                continue
            if cmd.push_to[k] > 0.5:
                if lambda_d is None:
                    raise ConfigError("MeshcatOperator: a push toward a target needs the "
                                      "lambda_d input connected")
                out[k] += push_to_rate(float(cmd.push_target[k]), float(lambda_d[slot.normal]),
                                       cmd.push_time_constant_s, cmd.push_max_rate)
            else:
                out[k] += float(cmd.push_rate[k])
        return out

    def _calc_push_rate(self, context, out):
        cmd = self.command(context)
        lam = None
        if np.any((cmd.push_mode > 0.5) & (cmd.push_to > 0.5)):
            if not self._lambda_port.HasValue(context):
                raise ConfigError("MeshcatOperator: a push toward a target needs the "
                                  "lambda_d input connected")
            lam = self._lambda_port.Eval(context)
        out.SetFromVector(self.push_rate(cmd, lam))

    def applied_forces_at(self, t: float, cmd: OperatorCommand) -> list:
        forces = []
        pushes = [(self._body_index[e.body], e.start_s, e.start_s + e.duration_s, e.torque,
                   e.force, e.point) for e in self._external]
        if self._push_body is not None:
            pushes.append((self._push_body, cmd.ext_start_s,
                           cmd.ext_start_s + cmd.ext_duration_s, np.zeros(3), cmd.ext_force,
                           np.zeros(3)))
        for body, start, end, torque, force, point in pushes:
            if end > start and _active(t, start, end):
                forces.append(spatial_force(body, point, torque, force))
        return forces

    def _calc_applied_force(self, context, out):
        out.set_value(self.applied_forces_at(context.get_time(), self.command(context)))
