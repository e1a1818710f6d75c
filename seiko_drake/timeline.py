"""Scripted operator input: a scenario's ``timeline`` of tagged events and its LeafSystem.

A scenario lists time-based events, each a dataclass that YAML names with its tag::

    timeline:
      - !Velocity {effector: left_hand, start_s: 2.0, end_s: 4.0, twist: [0, 0, 0, 0.025, 0, 0]}
      - !Contact {effector: left_hand, time_s: 5.0, enable: true}
      - !Push {effector: left_hand, start_s: 6.0, end_s: 12.0, force_rate_n_per_s: 8.0}
      - !PushTo {effector: left_hand, start_s: 6.0, end_s: 20.0, target_n: 75.0}
      - !ExternalPush {body: torso_2_link, start_s: 3.0, duration_s: 0.1, force: [60, 0, 0]}

      - !MoveTo {effector: right_foot, start_s: 3.0, offset: [0.25, 0, 0.05], max_speed: 0.05}
      - !Contact {effector: right_foot, time_s: 3.0, enable: true, when: {near_target_m: 0.005}}

:class:`CommandTimeline` turns them into the SEIKO Retargeting's command inputs
(``velocity_command``, ``contact_desired``, ``pose_command``, ``pose_command_active``,
``push_mode``, ``push_force_rate``) and the station's ``applied_spatial_force`` input.
Time-based events are a pure function of the context time (plus, for ``!PushTo``, of the
Retargeting's ``lambda_d``); the state-sequenced ones (``!MoveTo``, ``!Contact`` with
``when``) latch their start poses and trigger times in a discrete state updated from
q_d, the contact state and the measured wrenches, so runs stay deterministic
(docs/scenarios.md). Intervals are half open, ``start_s <= t < end_s``.
"""

import dataclasses
import math
import typing

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from seiko_drake.errors import ConfigError
from seiko_drake.layout import EffectorLayout, default_layout
from seiko_drake.sequencing import (
    MOVE_STATE_SIZE, finite_or_none, move_duration, move_pose_at, move_target,
    pack_move_state, pose_to_vector, settle_step, unpack_move_state,
)
from seiko_drake.timing import PERIOD_S

# Times are compared with this tolerance so that an event at t = 2.0 is seen by the
# 500 Hz update at k * 0.002 = 2.0 even when the latter is computed as 1.9999999999.
_EPS = 1e-9


@dataclasses.dataclass
class Velocity:
    """Adds ``twist`` = [w; v] (world frame, rad/s and m/s) to an effector's velocity
    command over [start_s, end_s). Overlapping Velocity events add up. The Retargeting
    only follows it while the effector is free (not an enabled contact)."""
    effector: str = "left_hand"
    start_s: float = 0.0
    end_s: float = 1.0
    twist: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0] * 6)


@dataclasses.dataclass
class When:
    """Conditions on the robot's state that a ``!Contact`` waits for (all given ones must
    hold; docs/scenarios.md#state-sequenced-contact-when):

    - ``near_target_m``: the effector (in q_d) is within this distance of the target of
      its approach ``!MoveTo``: the last one listed before this event (file order), once
      latched; without one listed before it, its latest latched ``!MoveTo``;
    - ``normal_force_n``: its measured normal force (the wrench filter's lambda_filtered,
      from the sensors) is at least this;
    - ``of``: the effector whose state the conditions read (default: the event's own),
      e.g. release the left foot once the right foot is placed and loaded."""
    near_target_m: typing.Optional[float] = None
    normal_force_n: typing.Optional[float] = None
    of: typing.Optional[str] = None


@dataclasses.dataclass
class Contact:
    """From ``time_s`` on, requests that the effector be an enabled contact (``enable:
    true``) or free (``false``); the request holds until the effector's next Contact
    event. Before an effector's first Contact event there is no request (-1). With
    ``when``, the request takes effect at the first tick at or after ``time_s`` where
    the conditions hold (then it is latched)."""
    effector: str = "left_hand"
    time_s: float = 0.0
    enable: bool = True
    when: typing.Optional[When] = None


@dataclasses.dataclass
class MoveTo:
    """Moves a free effector to a target pose and holds it there (docs/scenarios.md).

    Starts at the first tick at or after ``start_s`` where the effector is free (a
    contact being removed starts it once released), from its pose in q_d; the pose
    command then moves on a straight line at ``max_speed`` (m/s) and
    ``max_angular_speed`` (rad/s) to the target and holds it until the effector's next
    MoveTo starts or its next Contact event takes effect. Exactly one of ``pose`` /
    ``offset`` ([x y z] or [x y z roll pitch yaw], m and rad); ``frame``: ``world`` (the
    scene world of the props; ``offset`` along its axes) or ``current`` (relative to the
    effector's frame at the start). ``onto_surface``: ``pose`` [x, y, h] places the
    effector onto the surface under (x, y) (a prop's top or the ground), h above it
    along its normal, its z axis along that normal and its heading kept (a sole laid
    flat on a step or a slope; seiko_drake.sequencing.surface_pose).
    ``after_previous_m``: it also waits until the effector's previous MoveTo (in file
    order) has ended its line and the effector is within this distance (m) of that
    target (a lift, then a move over a step, then a lowering)."""
    effector: str = "right_foot"
    start_s: float = 0.0
    pose: typing.List[float] = dataclasses.field(default_factory=list)
    offset: typing.List[float] = dataclasses.field(default_factory=list)
    frame: str = "world"
    max_speed: float = 0.05
    max_angular_speed: float = 0.3
    onto_surface: bool = False
    after_previous_m: typing.Optional[float] = None


@dataclasses.dataclass
class Push:
    """Pushing mode on over [start_s, end_s) with a commanded normal-force rate (N/s; the
    Retargeting's push filter limits the effective rate to 10 N/s)."""
    effector: str = "left_hand"
    start_s: float = 0.0
    end_s: float = 1.0
    force_rate_n_per_s: float = 0.0


@dataclasses.dataclass
class PushTo:
    """Pushing mode on over [start_s, end_s), driving the desired normal force lambda_d
    toward ``target_n``: rate = clamp((target_n - lambda_d normal) / time_constant_s,
    +-max_rate_n_per_s)."""
    effector: str = "left_hand"
    start_s: float = 0.0
    end_s: float = 1.0
    target_n: float = 0.0
    time_constant_s: float = 0.5
    max_rate_n_per_s: float = 10.0


@dataclasses.dataclass
class ExternalPush:
    """A constant external force (world frame, N; optional torque, N m) on a plant body
    over [start_s, start_s + duration_s), applied at ``point`` (body frame, m). It goes to
    the station's ``applied_spatial_force`` input: the disturbance of the damping test."""
    body: str = "torso_2_link"
    start_s: float = 0.0
    duration_s: float = 0.1
    force: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    torque: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    point: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])


TimelineEvent = typing.Union[Velocity, Contact, MoveTo, Push, PushTo, ExternalPush]
EVENT_TYPES = (Velocity, Contact, MoveTo, Push, PushTo, ExternalPush)
#: Events that drive the SEIKO Retargeting (they need ``pipeline.enabled: true``).
PIPELINE_EVENT_TYPES = (Velocity, Contact, MoveTo, Push, PushTo)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def validate_timeline(events, *, where: str = "timeline",
                      layout: EffectorLayout | None = None) -> None:
    """Raises ConfigError naming the entry and field of the first bad event; effector
    names are checked against ``layout`` (default: the default robot's)."""
    names = list((default_layout() if layout is None else layout).names)
    for i, ev in enumerate(events):
        tag = f"{where}[{i}] (!{type(ev).__name__})"
        if not isinstance(ev, EVENT_TYPES):
            raise ConfigError(f"{where}[{i}]: not a timeline event: {ev!r}")

        def fail(field, msg, value):
            raise ConfigError(f"{tag}.{field} {msg}, got {value!r}")

        if hasattr(ev, "effector") and ev.effector not in names:
            fail("effector", f"must be one of {names}", ev.effector)
        for field in ("start_s", "time_s"):
            if hasattr(ev, field):
                v = getattr(ev, field)
                if not (_finite(v) and v >= 0):
                    fail(field, "must be a finite time >= 0", v)
        if isinstance(ev, (Velocity, Push, PushTo)):
            if not _finite(ev.end_s):
                fail("end_s", "must be a finite time", ev.end_s)
            if not ev.end_s > ev.start_s:
                fail("end_s", f"must be > start_s ({ev.start_s})", ev.end_s)
        if isinstance(ev, Velocity):
            _vector(tag, "twist", ev.twist, 6)
        elif isinstance(ev, Contact):
            if not isinstance(ev.enable, bool):
                fail("enable", "must be true or false", ev.enable)
            _validate_when(tag, ev, events[:i] + events[i + 1:], names)
        elif isinstance(ev, MoveTo):
            _validate_move(tag, ev)
            if ev.after_previous_m is not None and not any(
                    isinstance(p, MoveTo) and p.effector == ev.effector for p in events[:i]):
                fail("after_previous_m", f"needs an earlier !MoveTo of {ev.effector}",
                     ev.after_previous_m)
        elif isinstance(ev, Push):
            if not _finite(ev.force_rate_n_per_s):
                fail("force_rate_n_per_s", "must be a finite number", ev.force_rate_n_per_s)
        elif isinstance(ev, PushTo):
            if not (_finite(ev.target_n) and ev.target_n >= 0):
                fail("target_n", "must be a finite force >= 0", ev.target_n)
            if not (_finite(ev.time_constant_s) and ev.time_constant_s > 0):
                fail("time_constant_s", "must be > 0", ev.time_constant_s)
            if not (_finite(ev.max_rate_n_per_s) and ev.max_rate_n_per_s > 0):
                fail("max_rate_n_per_s", "must be > 0", ev.max_rate_n_per_s)
        elif isinstance(ev, ExternalPush):
            if not (isinstance(ev.body, str) and ev.body):
                fail("body", "must name a plant body", ev.body)
            if not (_finite(ev.duration_s) and ev.duration_s > 0):
                fail("duration_s", "must be > 0", ev.duration_s)
            for field in ("force", "torque", "point"):
                _vector(tag, field, getattr(ev, field), 3)
    # Two (unconditional) Contact events of one effector at the same instant would be
    # ambiguous; a conditional one takes effect when its conditions hold.
    seen: dict[tuple, int] = {}
    for i, ev in enumerate(events):
        if isinstance(ev, Contact) and ev.when is None:
            key = (ev.effector, float(ev.time_s))
            if key in seen:
                raise ConfigError(f"{where}[{i}] (!Contact).time_s: {ev.effector} already has a "
                                  f"Contact event at t = {ev.time_s} ({where}[{seen[key]}])")
            seen[key] = i


def _previous_contact(contacts, e):
    """The Contact event of e's effector just before e in ``contacts``, or None."""
    same = [c for c in contacts if c.effector == e.effector]
    i = next(k for k, c in enumerate(same) if c is e)
    return same[i - 1] if i > 0 else None


def _approach_move(events, e) -> int | None:
    """Index among the MoveTo events (file order) of the approach MoveTo of conditional
    Contact e: the last MoveTo of the effector its ``when`` reads that is listed before
    e in ``events``, or None (none listed before it, or no near_target_m)."""
    if e.when is None or e.when.near_target_m is None:
        return None
    whose = e.effector if e.when.of is None else e.when.of
    approach, i = None, 0
    for ev in events:
        if ev is e:
            return approach
        if isinstance(ev, MoveTo):
            if ev.effector == whose:
                approach = i
            i += 1
    return approach


def _validate_when(tag, ev, others, names) -> None:
    w = ev.when
    if w is None:
        return
    if w.of is not None and w.of not in names:
        raise ConfigError(f"{tag}.when.of must be one of {names}, got {w.of!r}")
    whose = ev.effector if w.of is None else w.of
    for field in ("near_target_m", "normal_force_n"):
        v = getattr(w, field)
        if not (finite_or_none(v) and (v is None or v >= 0)):
            raise ConfigError(f"{tag}.when.{field} must be a finite number >= 0, got {v!r}")
    if w.near_target_m is None and w.normal_force_n is None:
        raise ConfigError(f"{tag}.when needs near_target_m and/or normal_force_n")
    if w.near_target_m is not None and not any(
            isinstance(e, MoveTo) and e.effector == whose
            and e.start_s <= ev.time_s + _EPS for e in others):
        raise ConfigError(f"{tag}.when.near_target_m: {whose} has no !MoveTo "
                          f"starting at or before time_s = {ev.time_s}")


def _validate_move(tag, ev) -> None:
    if bool(ev.pose) == bool(ev.offset):
        raise ConfigError(f"{tag}: give exactly one of pose and offset")
    field = "pose" if ev.pose else "offset"
    v = getattr(ev, field)
    if not (len(v) in (3, 6) and all(_finite(x) for x in v)):
        raise ConfigError(f"{tag}.{field} must be [x, y, z] or [x, y, z, roll, pitch, "
                          f"yaw] (finite), got {v!r}")
    if ev.frame not in ("world", "current"):
        raise ConfigError(f"{tag}.frame must be 'world' or 'current', got {ev.frame!r}")
    if ev.onto_surface and not (ev.pose and len(ev.pose) == 3 and ev.frame == "world"):
        raise ConfigError(f"{tag}.onto_surface needs pose: [x, y, height above the surface] "
                          f"in frame: world, got pose {ev.pose!r}, offset {ev.offset!r}, "
                          f"frame {ev.frame!r}")
    for field in ("max_speed", "max_angular_speed"):
        v = getattr(ev, field)
        if not (_finite(v) and v > 0):
            raise ConfigError(f"{tag}.{field} must be > 0, got {v!r}")
    if ev.after_previous_m is not None and not (_finite(ev.after_previous_m)
                                                and ev.after_previous_m > 0):
        raise ConfigError(f"{tag}.after_previous_m must be > 0, got {ev.after_previous_m!r}")


def _vector(tag, field, v, size):
    if not (isinstance(v, (list, tuple)) and len(v) == size and all(_finite(x) for x in v)):
        raise ConfigError(f"{tag}.{field} must be a list of {size} finite numbers, got {v!r}")


def timeline_end(events) -> float:
    """The time after which no event changes anything."""
    t = 0.0
    for ev in events:
        if isinstance(ev, Contact):
            t = max(t, ev.time_s)
        elif isinstance(ev, MoveTo):   # its end depends on the robot's state
            t = max(t, ev.start_s)
        elif isinstance(ev, ExternalPush):
            t = max(t, ev.start_s + ev.duration_s)
        else:
            t = max(t, ev.end_s)
    return t


def _active(t, start, end) -> bool:
    return start - _EPS <= t < end - _EPS


def push_to_rate(target_n: float, normal_n: float, time_constant_s: float,
                 max_rate_n_per_s: float) -> float:
    """The normal-force rate of a push toward a target (``!PushTo``, and the live
    operator's push to a target): clamp((target - lambda_n) / time_constant, +-max_rate)."""
    rate = (target_n - normal_n) / time_constant_s
    return float(np.clip(rate, -max_rate_n_per_s, max_rate_n_per_s))


def spatial_force(body_index, point, torque, force) -> ExternallyAppliedSpatialForce:
    """An external force on a plant body: [torque; force] in world at ``point`` (body
    frame)."""
    f = ExternallyAppliedSpatialForce()
    f.body_index = body_index
    f.p_BoBq_B = np.asarray(point, dtype=float)
    f.F_Bq_W = SpatialForce(np.asarray(torque, dtype=float), np.asarray(force, dtype=float))
    return f


class CommandSourcePorts:
    """The typed port getters of a command source, the ports the Retargeting and the
    station read from the operator: :class:`CommandTimeline` (scripted) and
    :class:`~seiko_drake.systems.operator.MeshcatOperator` (live) declare the same ports
    under these attribute names, so either drives the pipeline."""
    _lambda_port: typing.Any
    _qd_port: typing.Any
    _cs_port: typing.Any
    _measured_port: typing.Any
    _velocity_port: typing.Any
    _contact_port: typing.Any
    _pose_port: typing.Any
    _pose_active_port: typing.Any
    _push_mode_port: typing.Any
    _push_rate_port: typing.Any
    _force_port: typing.Any

    def get_input_port_lambda_d(self):
        return self._lambda_port

    def get_input_port_q_d(self):
        if self._qd_port is None:
            raise ConfigError(f"{type(self).__name__}: the q_d input exists with a model only")
        return self._qd_port

    def get_input_port_contact_state(self):
        return self._cs_port

    def get_input_port_lambda_measured(self):
        return self._measured_port

    def get_output_port_velocity_command(self):
        return self._velocity_port

    def get_output_port_contact_desired(self):
        return self._contact_port

    def get_output_port_pose_command(self):
        return self._pose_port

    def get_output_port_pose_command_active(self):
        return self._pose_active_port

    def get_output_port_push_mode(self):
        return self._push_mode_port

    def get_output_port_push_force_rate(self):
        return self._push_rate_port

    def get_output_port_applied_spatial_force(self):
        return self._force_port


class CommandTimeline(CommandSourcePorts, LeafSystem):
    """The scripted operator of a scenario.

    .. pydrake_system::

        name: CommandTimeline
        input_ports:
        - lambda_d (only read while a !PushTo event is active)
        - q_d (with a model only; read by !MoveTo and when.near_target_m)
        - contact_state (a !MoveTo waits for its effector to be free)
        - lambda_measured (read by when.normal_force_n)
        output_ports:
        - velocity_command
        - contact_desired
        - pose_command
        - pose_command_active
        - push_mode
        - push_force_rate
        - applied_spatial_force

    Outputs, ne effectors in the order of the layout (the robot's effectors):
    ``velocity_command`` (6 ne, per effector [w; v] world, summed over active Velocity
    events), ``contact_desired`` (ne: 1 enable, 0 disable, -1 no request),
    ``pose_command`` (7 ne: [qw qx qy qz x y z] in the Retargeting model's world) and
    ``pose_command_active`` (ne) of the active !MoveTo events, ``push_mode`` (ne: 1
    while a Push or PushTo event is active), ``push_force_rate`` (ne, N/s),
    ``applied_spatial_force`` (list of ExternallyAppliedSpatialForce; empty outside
    ExternalPush intervals). ``body_indices`` maps each ExternalPush body name to its
    BodyIndex in the plant (built by :func:`body_indices_for`).

    Time-based events make the outputs a function of time alone. The state-sequenced
    ones (!MoveTo, !Contact with ``when``; seiko_drake.sequencing) need ``model`` (a
    WholeBodyModel of the robot) and ``X_WM`` (4x4 pose of the model's world in the
    scene world, identity by default): their start poses and trigger times are latched
    in a discrete state updated every ``dt`` from the inputs, so the outputs are a
    deterministic function of time and that state (one tick behind the inputs).
    """

    def __init__(self, events, *, body_indices: dict | None = None,
                 layout: EffectorLayout | None = None, model=None, X_WM=None,
                 dt: float = PERIOD_S, props=None):
        super().__init__()
        self.layout = lay = default_layout() if layout is None else layout
        ne = lay.count
        events = list(events)
        validate_timeline(events, layout=lay)
        self._events = events
        self._velocity = [e for e in events if isinstance(e, Velocity)]
        self._contact = sorted([e for e in events if isinstance(e, Contact)],
                               key=lambda e: e.time_s)
        self._conditional = [e for e in self._contact if e.when is not None]
        # A conditional Contact is armed once its effector's previous Contact event (in
        # time, then file order) has taken effect: a chain of them fires in order.
        # (that event, its index among the conditional ones or None), by identity: two
        # events of a chain may have equal fields.
        index = {id(c): i for i, c in enumerate(self._conditional)}
        self._armed_after = [(p, None if p is None else index.get(id(p))) for p in
                             (_previous_contact(self._contact, e) for e in self._conditional)]
        self._move = [e for e in events if isinstance(e, MoveTo)]
        self._approach = [_approach_move(events, e) for e in self._conditional]
        self._push = [e for e in events if isinstance(e, Push)]
        self._push_to = [e for e in events if isinstance(e, PushTo)]
        self._external = [e for e in events if isinstance(e, ExternalPush)]
        body_indices = dict(body_indices or {})
        for i, e in enumerate(events):
            if isinstance(e, ExternalPush) and e.body not in body_indices:
                raise ConfigError(f"timeline[{i}] (!ExternalPush).body: no body index for "
                                  f"{e.body!r}")
        self._body_index = body_indices
        self._model = model
        self._dt = float(dt)
        self._X_WM = np.eye(4) if X_WM is None else np.asarray(X_WM, dtype=float)
        self._props = list(props or [])    # the scene, for onto_surface targets
        self._targets: dict = {}
        self._declare_inputs(lay)
        self._declare_state(dt)
        time_only = {self.time_ticket()}
        sequenced = {self.time_ticket(), self.xd_ticket()}
        self._velocity_port = self.DeclareVectorOutputPort(
            "velocity_command", 6 * ne, self._calc_velocity, prerequisites_of_calc=time_only)
        self._contact_port = self.DeclareVectorOutputPort(
            "contact_desired", ne, self._calc_contact, prerequisites_of_calc=sequenced)
        self._pose_port = self.DeclareVectorOutputPort(
            "pose_command", 7 * ne, self._calc_pose, prerequisites_of_calc=sequenced)
        self._pose_active_port = self.DeclareVectorOutputPort(
            "pose_command_active", ne, self._calc_pose_active,
            prerequisites_of_calc=sequenced)
        self._push_mode_port = self.DeclareVectorOutputPort(
            "push_mode", ne, self._calc_push_mode, prerequisites_of_calc=time_only)
        self._push_rate_port = self.DeclareVectorOutputPort(
            "push_force_rate", ne, self._calc_push_rate,
            prerequisites_of_calc={self.time_ticket(), self._lambda_port.ticket()})
        self._force_port = self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_applied_force, prerequisites_of_calc=time_only)

    def _declare_inputs(self, lay: EffectorLayout) -> None:
        self._lambda_port = self.DeclareVectorInputPort("lambda_d", lay.wrench_size)
        self._qd_port = None if self._model is None else \
            self.DeclareVectorInputPort("q_d", self._model.nq)
        self._cs_port = self.DeclareVectorInputPort("contact_state", 3 * lay.count)
        self._measured_port = self.DeclareVectorInputPort("lambda_measured", lay.wrench_size)

    def _declare_state(self, dt: float) -> None:
        """Per !MoveTo: [t_latch, R0, p0] (t_latch -1: not started); per conditional
        !Contact: its trigger time (-1: not yet)."""
        n_move, n_cond = len(self._move), len(self._conditional)
        self._state_index = None
        self._x0 = np.full(MOVE_STATE_SIZE * n_move + n_cond, -1.0)
        if not (n_move or n_cond):
            return
        if self._model is None:
            raise ConfigError("CommandTimeline: !MoveTo and conditional !Contact events "
                              "need the robot's model (model=WholeBodyModel(robot))")
        self._state_index = self.DeclareDiscreteState(self._x0)
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._update)

    # -- plain functions of time (and the sequencing state; also used by tests) ----------
    @property
    def events(self) -> list:
        return list(self._events)

    @property
    def has_push_to(self) -> bool:
        return bool(self._push_to)

    @property
    def has_external_pushes(self) -> bool:
        return bool(self._external)

    @property
    def is_sequenced(self) -> bool:
        """Has !MoveTo or conditional !Contact events (a discrete state)."""
        return self._state_index is not None

    @property
    def needs_measured_wrenches(self) -> bool:
        return any(e.when is not None and e.when.normal_force_n is not None
                   for e in self._conditional)

    def velocity_at(self, t: float) -> np.ndarray:
        lay = self.layout
        v = np.zeros((lay.count, 6))
        for e in self._velocity:
            if _active(t, e.start_s, e.end_s):
                v[lay.index(e.effector)] += np.asarray(e.twist, dtype=float)
        return v.reshape(6 * lay.count)

    def _contact_times(self, x) -> list:
        """(effective time, event) of the Contact events that have one (time_s, or the
        trigger time of a conditional one), sorted by that time."""
        x = self._x0 if x is None else x
        base = MOVE_STATE_SIZE * len(self._move)
        fired = {id(e): float(x[base + j]) for j, e in enumerate(self._conditional)}
        out = []
        for e in self._contact:
            t_e = fired.get(id(e), e.time_s)
            if t_e >= 0.0:
                out.append((t_e, e))
        return sorted(out, key=lambda te: te[0])

    def contact_desired_at(self, t: float, x=None) -> np.ndarray:
        """``x``: the sequencing state (default: the initial one, nothing latched)."""
        out = np.full(self.layout.count, -1.0)
        for t_e, e in self._contact_times(x):   # the latest one that started wins
            if t >= t_e - _EPS:
                out[self.layout.index(e.effector)] = 1.0 if e.enable else 0.0
        return out

    def _latched_moves(self, x) -> dict:
        """effector -> (event, t_latch, X_0, X_1, settling offset, index) of its latest
        latched MoveTo."""
        out: dict = {}
        for i, e in enumerate(self._move):
            t_latch, X_0, off = unpack_move_state(
                x[MOVE_STATE_SIZE * i:MOVE_STATE_SIZE * (i + 1)])
            if t_latch >= 0.0 and (e.effector not in out or t_latch >= out[e.effector][1]):
                out[e.effector] = (e, t_latch, X_0, self._move_target(i, e, X_0), off, i)
        return out

    def pose_command_at(self, t: float, x=None) -> tuple[np.ndarray, np.ndarray]:
        """(pose_command (7 ne), pose_command_active (ne)) at time t and state x."""
        x = self._x0 if x is None else x
        ne = self.layout.count
        poses, active = np.tile([1.0, 0, 0, 0, 0, 0, 0], (ne, 1)), np.zeros(ne)
        contacts = self._contact_times(x)
        for name, (e, t_latch, X_0, X_1, off, _) in self._latched_moves(x).items():
            if any(c.effector == name and t_latch + _EPS < t_e <= t + _EPS
                   for t_e, c in contacts):
                continue   # ended by the effector's next Contact event
            k = self.layout.index(name)
            X = move_pose_at(e, t, t_latch, X_0, X_1)
            X[:3, 3] += off
            poses[k] = pose_to_vector(X)
            active[k] = 1.0
        return poses.reshape(7 * ne), active

    def _move_target(self, i: int, e, X_0: np.ndarray) -> np.ndarray:
        """MoveTo i's target from its latched start pose (cached: the props' geometry
        of an onto_surface target is not recomputed every tick)."""
        key = (i, X_0.tobytes())
        X = self._targets.get(key)
        if X is None:
            X = self._targets[key] = move_target(e, X_0, self._X_WM, self._props)
        return X

    def move_targets(self, x) -> dict:
        """effector -> target pose (4x4, model world) of its latest latched MoveTo."""
        return {k: v[3] for k, v in self._latched_moves(x).items()}

    def push_mode_at(self, t: float) -> np.ndarray:
        out = np.zeros(self.layout.count)
        for e in self._push + self._push_to:
            if _active(t, e.start_s, e.end_s):
                out[self.layout.index(e.effector)] = 1.0
        return out

    def push_rate_at(self, t: float, lambda_d=None) -> np.ndarray:
        out = np.zeros(self.layout.count)
        for e in self._push:
            if _active(t, e.start_s, e.end_s):
                out[self.layout.index(e.effector)] += e.force_rate_n_per_s
        for p in self._push_to:
            if _active(t, p.start_s, p.end_s):
                if lambda_d is None:
                    raise ConfigError("CommandTimeline: a !PushTo event needs the lambda_d "
                                      "input connected")
                slot = self.layout.slot(p.effector)
                out[slot.index] += push_to_rate(p.target_n, float(lambda_d[slot.normal]),
                                                p.time_constant_s, p.max_rate_n_per_s)
        return out

    def applied_forces_at(self, t: float) -> list:
        forces = []
        for e in self._external:
            if _active(t, e.start_s, e.start_s + e.duration_s):
                forces.append(spatial_force(self._body_index[e.body], e.point, e.torque,
                                            e.force))
        return forces

    # -- the sequencing update ------------------------------------------------------------
    def _update(self, ctx, discrete_state):
        t = ctx.get_time()
        x = ctx.get_discrete_state(self._state_index).get_value().copy()
        assert self._qd_port is not None
        if not self._qd_port.HasValue(ctx):
            raise ConfigError("CommandTimeline: !MoveTo / conditional !Contact events need "
                              "the q_d input connected")
        q = self._qd_port.Eval(ctx)
        cs = self._cs_port.Eval(ctx) if self._cs_port.HasValue(ctx) \
            else np.zeros(3 * self.layout.count)
        m = self._model
        self._settle(x, q, t)
        for i, e in enumerate(self._move):
            sl = slice(MOVE_STATE_SIZE * i, MOVE_STATE_SIZE * (i + 1))
            if x[sl.start] < 0.0 and t >= e.start_s - _EPS \
                    and cs[self.layout.index(e.effector)] < 0.5 \
                    and self._previous_done(i, e, x, q, t):
                R, p = m.effector_pose(e.effector, q)
                X_0 = np.eye(4)
                X_0[:3, :3], X_0[:3, 3] = R, p
                x[sl] = pack_move_state(t, X_0)
        base = MOVE_STATE_SIZE * len(self._move)
        x_start = x.copy()          # armed by what had fired before this tick
        for j, e in enumerate(self._conditional):
            since = self._armed_since(j, x_start, t)
            if x[base + j] < 0.0 and t >= e.time_s - _EPS and since is not None \
                    and self._holds(ctx, j, x, q, since):
                x[base + j] = t
        discrete_state.set_value(self._state_index, x)

    def _armed_since(self, j: int, x, t: float) -> float | None:
        """Conditional Contact j is armed once its effector's previous Contact event has
        taken effect: the time it did (-inf without one), or None (not yet)."""
        prev, i_prev = self._armed_after[j]
        if prev is None:
            return -math.inf
        if i_prev is None:
            return prev.time_s if t >= prev.time_s - _EPS else None
        t_prev = float(x[MOVE_STATE_SIZE * len(self._move) + i_prev])
        return t_prev if t_prev >= 0.0 else None

    def _previous_done(self, i: int, e: MoveTo, x, q, t: float) -> bool:
        """MoveTo i's ``after_previous_m``: the effector's previous MoveTo has ended its
        line and the effector (q_d) is within that distance of its target."""
        if e.after_previous_m is None:
            return True
        prev = [j for j in range(i) if self._move[j].effector == e.effector]
        if not prev:
            return True
        j = prev[-1]
        t_latch, X_0, _ = unpack_move_state(x[MOVE_STATE_SIZE * j:MOVE_STATE_SIZE * (j + 1)])
        if t_latch < 0.0:
            return False
        pe = self._move[j]
        X_1 = self._move_target(j, pe, X_0)
        if t < t_latch + move_duration(pe, X_0, X_1) - _EPS:
            return False
        _, p = self._model.effector_pose(e.effector, q)
        return bool(np.linalg.norm(p - X_1[:3, 3]) <= e.after_previous_m)

    def _settle(self, x, q, t: float) -> None:
        """The settling integral of every active MoveTo whose line has ended."""
        _, active = self.pose_command_at(t, x)
        for name, (e, t_latch, X_0, X_1, off, i) in self._latched_moves(x).items():
            if not active[self.layout.index(name)] \
                    or t < t_latch + move_duration(e, X_0, X_1) - _EPS:
                continue
            _, p = self._model.effector_pose(name, q)
            sl = slice(MOVE_STATE_SIZE * i + 13, MOVE_STATE_SIZE * (i + 1))
            x[sl] = settle_step(off, X_1[:3, 3] - p, self._dt)

    def _holds(self, ctx, j: int, x, q, since: float) -> bool:
        """Conditional Contact j's ``when`` holds; near_target_m counts only its approach
        MoveTo (:func:`_approach_move`) latched at or after ``since`` (when it was armed),
        not one that ended before its previous Contact, nor a move listed after the
        approach (a short lift right after a release would otherwise be "near" at
        once, with the contact still loaded)."""
        e = self._conditional[j]
        w = e.when
        assert w is not None
        whose = e.effector if w.of is None else w.of
        if w.near_target_m is not None:
            target = self._approach_target(j, whose, x, since)
            if target is None:
                return False
            _, p = self._model.effector_pose(whose, q)
            if np.linalg.norm(p - target[:3, 3]) > w.near_target_m:
                return False
        if w.normal_force_n is not None:
            if not self._measured_port.HasValue(ctx):
                raise ConfigError("CommandTimeline: when.normal_force_n needs the "
                                  "lambda_measured input connected")
            lam = self._measured_port.Eval(ctx)
            if lam[self.layout.slot(whose).normal] < w.normal_force_n:
                return False
        return True

    def _approach_target(self, j: int, whose: str, x, since: float):
        """The target (4x4) of conditional Contact j's approach MoveTo if it has latched
        at or after ``since``, else None."""
        i = self._approach[j]
        if i is None:
            latest = self._latched_moves(x).get(whose)
            if latest is None or latest[1] < since - _EPS:
                return None
            return latest[3]
        t_latch, X_0, _ = unpack_move_state(x[MOVE_STATE_SIZE * i:MOVE_STATE_SIZE * (i + 1)])
        if t_latch < 0.0 or t_latch < since - _EPS:
            return None
        return self._move_target(i, self._move[i], X_0)

    def sequencing_state(self, context) -> np.ndarray:
        """The latched start poses and trigger times in a context of this system."""
        if self._state_index is None:
            return self._x0.copy()
        return context.get_discrete_state(self._state_index).get_value().copy()

    # -- output calculations --------------------------------------------------------------
    def _xs(self, ctx):
        return None if self._state_index is None else \
            ctx.get_discrete_state(self._state_index).get_value()

    def _calc_velocity(self, ctx, out):
        out.SetFromVector(self.velocity_at(ctx.get_time()))

    def _calc_contact(self, ctx, out):
        out.SetFromVector(self.contact_desired_at(ctx.get_time(), self._xs(ctx)))

    def _calc_pose(self, ctx, out):
        out.SetFromVector(self.pose_command_at(ctx.get_time(), self._xs(ctx))[0])

    def _calc_pose_active(self, ctx, out):
        out.SetFromVector(self.pose_command_at(ctx.get_time(), self._xs(ctx))[1])

    def _calc_push_mode(self, ctx, out):
        out.SetFromVector(self.push_mode_at(ctx.get_time()))

    def _calc_push_rate(self, ctx, out):
        t = ctx.get_time()
        lam = None
        if any(_active(t, e.start_s, e.end_s) for e in self._push_to):
            if not self._lambda_port.HasValue(ctx):
                raise ConfigError("CommandTimeline: a !PushTo event needs the lambda_d "
                                  "input connected")
            lam = self._lambda_port.Eval(ctx)
        out.SetFromVector(self.push_rate_at(t, lam))

    def _calc_applied_force(self, ctx, out):
        out.set_value(self.applied_forces_at(ctx.get_time()))


def body_indices_for(events, plant) -> dict:
    """BodyIndex of every ExternalPush body, by name; ConfigError names an unknown one."""
    out = {}
    for i, e in enumerate(events):
        if isinstance(e, ExternalPush) and e.body not in out:
            if not plant.HasBodyNamed(e.body):
                raise ConfigError(f"timeline[{i}] (!ExternalPush).body = {e.body!r} is not a "
                                  "body of the plant")
            out[e.body] = plant.GetBodyByName(e.body).index()
    return out


__all__ = ["Velocity", "Contact", "When", "MoveTo", "Push", "PushTo", "ExternalPush",
           "TimelineEvent", "EVENT_TYPES", "PIPELINE_EVENT_TYPES", "CommandTimeline",
           "CommandSourcePorts", "push_to_rate", "spatial_force",
           "validate_timeline", "timeline_end", "body_indices_for"]
