"""Injected faults of the simulated robot: a scenario's ``station.faults``.

Each fault is a tagged dataclass (like the timeline's events) active over
``[start_s, start_s + duration_s)`` (``duration_s`` defaults to the rest of the run)::

    station:
      faults:
        - !FtDropout {ft_sensor: left_hand, start_s: 12.0, duration_s: 0.5}
        - !FtBias {ft_sensor: left_foot, start_s: 3.0, force: [0, 0, 20]}
        - !EncoderOffset {joint: arm_left_4_joint, start_s: 2.0, offset_rad: 0.05}
        - !ServoEffortCap {joint: arm_left_7_joint, start_s: 4.0, effort_fraction: 0.5}

Honest physics: a sensor fault only changes what the controller side reads (the
station's exported sensor ports, through :class:`SensorFaults`, between
:class:`~seiko_drake.sensors.RobotSensors` and the exports); a servo fault only changes
what a servo does with its command (:class:`ServoFaults`, between the station's
``desired_state`` input and the plant). Nothing else of the plant changes. Values held by
a "frozen" fault are latched by a discrete update at ``start_s`` (one event per fault, no
per-step cost); every other fault is a pure function of the time and the inputs. Without
faults the station has neither system (no overhead). docs/scenarios.md#faults-stationfaults.

Each fault is armed by a numeric parameter of its system (1 by default: it acts over its
interval; 0: it never does), so a Diagram can hold several faults and a run choose in its
Context which one acts (:func:`arm_faults`: the fault campaign's branches from one
prefix, :mod:`seiko_drake.branching`).
"""

import dataclasses
import math
import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from seiko_drake.errors import ConfigError

_EPS = 1e-9
#: Period of the one-shot latch event of a frozen fault (it fires once, at start_s).
_ONCE_S = 1e9


@dataclasses.dataclass
class FtDropout:
    """The F/T sensor reads zeros (a lost connection, the driver's default)."""
    ft_sensor: str = "left_hand"
    start_s: float = 0.0
    duration_s: float = math.inf


@dataclasses.dataclass
class FtFrozen:
    """The F/T sensor keeps reading the value it had at ``start_s`` (a stuck driver)."""
    ft_sensor: str = "left_hand"
    start_s: float = 0.0
    duration_s: float = math.inf


@dataclasses.dataclass
class FtSpike:
    """``force`` (N) and ``torque`` (N m), in the sensor frame, added to the reading for a
    short time (default 2 ms: one 500 Hz tick of the pipeline)."""
    ft_sensor: str = "left_hand"
    start_s: float = 0.0
    duration_s: float = 0.002
    force: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    torque: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclasses.dataclass
class FtBias:
    """A bias step: ``force`` (N) and ``torque`` (N m), in the sensor frame, added to the
    reading from ``start_s`` (a drifting or badly tared sensor)."""
    ft_sensor: str = "left_hand"
    start_s: float = 0.0
    duration_s: float = math.inf
    force: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    torque: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclasses.dataclass
class FtNaN:
    """All 6 components of the F/T reading are NaN (a corrupted message)."""
    ft_sensor: str = "left_hand"
    start_s: float = 0.0
    duration_s: float = math.inf


@dataclasses.dataclass
class EncoderFrozen:
    """The joint's encoder keeps its position at ``start_s``; its velocity reads 0."""
    joint: str = "arm_left_4_joint"
    start_s: float = 0.0
    duration_s: float = math.inf


@dataclasses.dataclass
class EncoderOffset:
    """An offset step (rad) on the joint's position reading (a slipped encoder)."""
    joint: str = "arm_left_4_joint"
    start_s: float = 0.0
    duration_s: float = math.inf
    offset_rad: float = 0.0


@dataclasses.dataclass
class TorqueLost:
    """The joint's torque reading is lost: it reads 0."""
    joint: str = "arm_left_4_joint"
    start_s: float = 0.0
    duration_s: float = math.inf


@dataclasses.dataclass
class ImuDropout:
    """The IMU stops updating: the gyroscope reads 0, the orientation stays at its value
    at ``start_s``."""
    start_s: float = 0.0
    duration_s: float = math.inf


@dataclasses.dataclass
class ServoStuck:
    """The servo stops tracking its command: it holds the commanded position it had at
    ``start_s`` (commanded rate 0), whatever it is sent."""
    joint: str = "arm_left_4_joint"
    start_s: float = 0.0
    duration_s: float = math.inf


@dataclasses.dataclass
class ServoEffortCap:
    """The servo's effort is capped at ``effort_fraction`` of the joint's effort limit (an
    overheating motor's current limit). The command is moved so that the servo's PD law
    K (theta_cmd - theta) + D (rate_cmd - rate), at the current joint state, stays within
    the cap; the plant's implicit PD evaluates it at the next step's state, so the cap
    holds to within one step's motion."""
    joint: str = "arm_left_4_joint"
    start_s: float = 0.0
    duration_s: float = math.inf
    effort_fraction: float = 0.5


Fault = typing.Union[FtDropout, FtFrozen, FtSpike, FtBias, FtNaN, EncoderFrozen,
                     EncoderOffset, TorqueLost, ImuDropout, ServoStuck, ServoEffortCap]
FT_FAULTS = (FtDropout, FtFrozen, FtSpike, FtBias, FtNaN)
JOINT_SENSOR_FAULTS = (EncoderFrozen, EncoderOffset, TorqueLost)
SERVO_FAULTS = (ServoStuck, ServoEffortCap)
SENSOR_FAULTS = FT_FAULTS + JOINT_SENSOR_FAULTS + (ImuDropout,)


def validate_faults(faults, effector_names, joint_names) -> None:
    """Range checks of ``station.faults``; the message names the fault by index and tag."""
    for i, f in enumerate(faults):
        tag = f"station.faults[{i}] (!{type(f).__name__})"
        if not (math.isfinite(f.start_s) and f.start_s >= 0):
            raise ConfigError(f"{tag}.start_s must be a finite time >= 0, got {f.start_s!r}")
        if not (f.duration_s > 0):  # inf (the default) is the rest of the run
            raise ConfigError(f"{tag}.duration_s must be > 0, got {f.duration_s!r}")
        if isinstance(f, FT_FAULTS) and f.ft_sensor not in effector_names:
            raise ConfigError(f"{tag}.ft_sensor = {f.ft_sensor!r} is not one of "
                              f"{list(effector_names)}")
        if hasattr(f, "joint") and f.joint not in joint_names:
            raise ConfigError(f"{tag}.joint = {f.joint!r} is not a controlled joint")
        for field in ("force", "torque"):
            v = getattr(f, field, None)
            if v is not None and not (len(v) == 3 and all(math.isfinite(x) for x in v)):
                raise ConfigError(f"{tag}.{field} must be [x, y, z] (finite), got {v!r}")
        if isinstance(f, EncoderOffset) and not math.isfinite(f.offset_rad):
            raise ConfigError(f"{tag}.offset_rad must be finite, got {f.offset_rad!r}")
        if isinstance(f, ServoEffortCap) and not (0.0 <= f.effort_fraction < 1.0):
            raise ConfigError(f"{tag}.effort_fraction must be in [0, 1), got "
                              f"{f.effort_fraction!r}")


def _active(f, t: float) -> bool:
    return f.start_s - _EPS <= t < f.start_s + f.duration_s - _EPS


class _Armed:
    """The ``armed`` numeric parameters (size 1, default 1.0) of a fault system's faults,
    with the faults' indices in the station's ``faults`` list."""

    def __init__(self, system: LeafSystem, indices: typing.Sequence[int]):
        self.indices = list(indices)
        self.params = [system.DeclareNumericParameter(BasicVector([1.0])) for _ in indices]

    def is_armed(self, ctx, k: int) -> bool:
        return ctx.get_numeric_parameter(self.params[k]).GetAtIndex(0) > 0.5

    def set(self, ctx, armed: typing.Sequence[bool]) -> None:
        """``armed``: one flag per fault of the station's list."""
        for k, i in enumerate(self.indices):
            ctx.get_mutable_numeric_parameter(self.params[k]).SetAtIndex(
                0, 1.0 if armed[i] else 0.0)


def arm_faults(systems, root_context, armed: typing.Sequence[bool]) -> None:
    """Arms (True) or disarms the faults of a station's ``faults`` list (one flag each) in
    ``root_context``, a context of a Diagram that holds the fault ``systems``
    (SensorFaults / ServoFaults; None entries are skipped)."""
    for system in systems:
        if system is not None:
            system.set_armed(system.GetMyMutableContextFromRoot(root_context), armed)


class SensorFaults(LeafSystem):
    """Passes the sensors' readings through, faulty while a fault is active.

    Its input and output ports have the names and sizes of RobotSensors' outputs
    (``wrench_<effector>``, ``joint_position``, ``joint_velocity``, ``joint_torque``,
    ``imu_angular_velocity``, ``imu_orientation``), in the order of ``ports``."""

    def __init__(self, ports: typing.Sequence[tuple[str, int]], faults,
                 joint_names: typing.Sequence[str]):
        super().__init__()
        index = [i for i, f in enumerate(faults) if isinstance(f, SENSOR_FAULTS)]
        self._faults = [faults[i] for i in index]
        self._armed = _Armed(self, index)
        self._joint = {name: i for i, name in enumerate(joint_names)}
        self._inputs = {name: self.DeclareVectorInputPort(name, size) for name, size in ports}
        self._outputs = {}
        # Per port: (fault, discrete state index or None, fault number) of the faults
        # acting on it.
        self._on: dict[str, list] = {name: [] for name, _ in ports}
        for k, f in enumerate(self._faults):
            for name in self._targets(f):
                latch = None
                if isinstance(f, (FtFrozen, EncoderFrozen)) or (
                        isinstance(f, ImuDropout) and name == "imu_orientation"):
                    # NaN until latched: at start_s itself the latch update and the
                    # readers' updates are simultaneous, and the readers would otherwise
                    # see the initial zeros for that tick (a one-tick dropout).
                    size = self._inputs[name].size()
                    latch = self.DeclareDiscreteState(np.full(size, np.nan))
                    self.DeclarePeriodicDiscreteUpdateEvent(
                        _ONCE_S, f.start_s,
                        lambda ctx, state, name=name, latch=latch:
                            state.get_mutable_vector(latch).SetFromVector(
                                self._inputs[name].Eval(ctx)))
                self._on[name].append((f, latch, k))
        for name, size in ports:
            self._outputs[name] = self.DeclareVectorOutputPort(
                name, BasicVector(size),
                lambda ctx, out, name=name: out.SetFromVector(self._calc(ctx, name)))

    @staticmethod
    def _targets(f) -> tuple[str, ...]:
        if isinstance(f, FT_FAULTS):
            return (f"wrench_{f.ft_sensor}",)
        if isinstance(f, ImuDropout):
            return ("imu_angular_velocity", "imu_orientation")
        if isinstance(f, EncoderFrozen):
            return ("joint_position", "joint_velocity")
        if isinstance(f, EncoderOffset):
            return ("joint_position",)
        return ("joint_torque",)  # TorqueLost

    def _calc(self, ctx, name: str) -> np.ndarray:
        value = np.array(self._inputs[name].Eval(ctx), dtype=float)
        t = ctx.get_time()
        for f, latch, k in self._on[name]:
            if not (_active(f, t) and self._armed.is_armed(ctx, k)):
                continue
            held = ctx.get_discrete_state(latch).value() if latch is not None else None
            if held is not None and np.isnan(held).all():
                continue   # not latched yet (the tick of start_s): the live reading
            if isinstance(f, FtDropout):
                value[:] = 0.0
            elif isinstance(f, FtFrozen):
                value[:] = held
            elif isinstance(f, (FtSpike, FtBias)):
                value += np.concatenate([f.torque, f.force])
            elif isinstance(f, FtNaN):
                value[:] = np.nan
            elif isinstance(f, ImuDropout):
                value[:] = held if held is not None else 0.0
            else:
                j = self._joint[f.joint]
                if isinstance(f, EncoderFrozen):
                    value[j] = held[j] if held is not None else 0.0  # velocity: 0
                elif isinstance(f, EncoderOffset):
                    value[j] += f.offset_rad
                else:  # TorqueLost
                    value[j] = 0.0
        return value

    def set_armed(self, context, armed: typing.Sequence[bool]) -> None:
        """Arms or disarms this system's faults in its ``context`` (``armed``: one flag
        per fault of the station's ``faults`` list)."""
        self._armed.set(context, armed)

    # -- typed port getters (the rule: seiko_drake.systems), as RobotSensors' ---------
    def _wrench(self, ports: dict, effector: str):
        try:
            return ports[f"wrench_{effector}"]
        except (KeyError, TypeError):
            known = [k[len("wrench_"):] for k in ports if k.startswith("wrench_")]
            raise ConfigError(f"unknown effector {effector!r}; known: {known}") from None

    def get_input_port_wrench(self, effector: str):
        return self._wrench(self._inputs, effector)

    def get_output_port_wrench(self, effector: str):
        return self._wrench(self._outputs, effector)

    def get_input_port_joint_position(self):
        return self._inputs["joint_position"]

    def get_output_port_joint_position(self):
        return self._outputs["joint_position"]

    def get_input_port_joint_velocity(self):
        return self._inputs["joint_velocity"]

    def get_output_port_joint_velocity(self):
        return self._outputs["joint_velocity"]

    def get_input_port_joint_torque(self):
        return self._inputs["joint_torque"]

    def get_output_port_joint_torque(self):
        return self._outputs["joint_torque"]

    def get_input_port_imu_angular_velocity(self):
        return self._inputs["imu_angular_velocity"]

    def get_output_port_imu_angular_velocity(self):
        return self._outputs["imu_angular_velocity"]

    def get_input_port_imu_orientation(self):
        return self._inputs["imu_orientation"]

    def get_output_port_imu_orientation(self):
        return self._outputs["imu_orientation"]


class ServoFaults(LeafSystem):
    """Between the station's ``desired_state`` input (2n: theta_cmd, rate_cmd) and the
    plant's: a stuck servo's command is the one latched at its onset; an effort-capped
    servo's command is moved so that its PD torque at the measured joint state (the
    servo's own encoder, ``plant_state``) stays within the cap."""

    def __init__(self, faults, *, joint_names, q_index, v_index, K, D, effort,
                 num_states: int):
        super().__init__()
        index = [i for i, f in enumerate(faults) if isinstance(f, SERVO_FAULTS)]
        self._faults = [faults[i] for i in index]
        self._armed = _Armed(self, index)
        n = len(joint_names)
        self._n = n
        self._joint = {name: i for i, name in enumerate(joint_names)}
        self._q_index, self._v_index = np.asarray(q_index), np.asarray(v_index)
        self._K, self._D = np.asarray(K, dtype=float), np.asarray(D, dtype=float)
        self._effort = np.asarray(effort, dtype=float)
        self._desired = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._state = self.DeclareVectorInputPort("plant_state", num_states)
        self._latches = []
        for f in self._faults:
            latch = None
            if isinstance(f, ServoStuck):
                latch = self.DeclareDiscreteState(2 * n)
                self.DeclarePeriodicDiscreteUpdateEvent(
                    _ONCE_S, f.start_s,
                    lambda ctx, state, latch=latch: state.get_mutable_vector(latch)
                    .SetFromVector(self._desired.Eval(ctx)))
            self._latches.append(latch)
        self._out = self.DeclareVectorOutputPort("servo_desired_state", 2 * n, self._calc)

    def set_armed(self, context, armed: typing.Sequence[bool]) -> None:
        """As :meth:`SensorFaults.set_armed`."""
        self._armed.set(context, armed)

    def get_input_port_desired_state(self):
        return self._desired

    def get_input_port_plant_state(self):
        return self._state

    def get_output_port_servo_desired_state(self):
        return self._out

    def _calc(self, ctx, out) -> None:
        x_d = np.array(self._desired.Eval(ctx), dtype=float)
        t, n = ctx.get_time(), self._n
        active = [(f, latch) for k, (f, latch) in enumerate(zip(self._faults, self._latches))
                  if _active(f, t) and self._armed.is_armed(ctx, k)]
        if active:
            x = self._state.Eval(ctx)
            q, v = x[self._q_index], x[self._v_index]
        for f, latch in active:
            j = self._joint[f.joint]
            if isinstance(f, ServoStuck):
                x_d[j] = ctx.get_discrete_state(latch).value()[j]
                x_d[n + j] = 0.0
            else:  # ServoEffortCap
                cap = f.effort_fraction * self._effort[j]
                tau = self._K[j] * (x_d[j] - q[j]) + self._D[j] * (x_d[n + j] - v[j])
                if abs(tau) > cap:
                    tau_c = math.copysign(cap, tau)
                    x_d[j] = q[j] + (tau_c - self._D[j] * (x_d[n + j] - v[j])) / self._K[j]
        out.SetFromVector(x_d)
