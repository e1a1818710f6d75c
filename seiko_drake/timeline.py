"""Scripted operator input: a scenario's ``timeline`` of tagged events and its LeafSystem.

A scenario lists time-based events, each a dataclass that YAML names with its tag::

    timeline:
      - !Velocity {effector: left_hand, start_s: 2.0, end_s: 4.0, twist: [0, 0, 0, 0.025, 0, 0]}
      - !Contact {effector: left_hand, time_s: 5.0, enable: true}
      - !Push {effector: left_hand, start_s: 6.0, end_s: 12.0, force_rate_n_per_s: 8.0}
      - !PushTo {effector: left_hand, start_s: 6.0, end_s: 20.0, target_n: 75.0}
      - !ExternalPush {body: torso_2_link, start_s: 3.0, duration_s: 0.1, force: [60, 0, 0]}

:class:`CommandTimeline` turns them into the SEIKO Retargeting's command inputs
(``velocity_command``, ``contact_desired``, ``push_mode``, ``push_force_rate``) and the
station's ``applied_spatial_force`` input. It is stateless and a pure function of the
context time (plus, for ``!PushTo``, of the Retargeting's ``lambda_d``), so runs are
deterministic. Intervals are half open, ``start_s <= t < end_s``.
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
class Contact:
    """From ``time_s`` on, requests that the effector be an enabled contact (``enable:
    true``) or free (``false``); the request holds until the effector's next Contact
    event. Before an effector's first Contact event there is no request (-1)."""
    effector: str = "left_hand"
    time_s: float = 0.0
    enable: bool = True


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


TimelineEvent = typing.Union[Velocity, Contact, Push, PushTo, ExternalPush]
EVENT_TYPES = (Velocity, Contact, Push, PushTo, ExternalPush)
#: Events that drive the SEIKO Retargeting (they need ``pipeline.enabled: true``).
PIPELINE_EVENT_TYPES = (Velocity, Contact, Push, PushTo)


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
    # Two Contact events of one effector at the same instant would be ambiguous.
    seen: dict[tuple, int] = {}
    for i, ev in enumerate(events):
        if isinstance(ev, Contact):
            key = (ev.effector, float(ev.time_s))
            if key in seen:
                raise ConfigError(f"{where}[{i}] (!Contact).time_s: {ev.effector} already has a "
                                  f"Contact event at t = {ev.time_s} ({where}[{seen[key]}])")
            seen[key] = i


def _vector(tag, field, v, size):
    if not (isinstance(v, (list, tuple)) and len(v) == size and all(_finite(x) for x in v)):
        raise ConfigError(f"{tag}.{field} must be a list of {size} finite numbers, got {v!r}")


def timeline_end(events) -> float:
    """The time after which no event changes anything."""
    t = 0.0
    for ev in events:
        if isinstance(ev, Contact):
            t = max(t, ev.time_s)
        elif isinstance(ev, ExternalPush):
            t = max(t, ev.start_s + ev.duration_s)
        else:
            t = max(t, ev.end_s)
    return t


def _active(t, start, end) -> bool:
    return start - _EPS <= t < end - _EPS


class CommandTimeline(LeafSystem):
    """The scripted operator of a scenario (stateless, time-based).

    .. pydrake_system::

        name: CommandTimeline
        input_ports:
        - lambda_d (only read while a !PushTo event is active)
        output_ports:
        - velocity_command
        - contact_desired
        - push_mode
        - push_force_rate
        - applied_spatial_force

    Outputs, ne effectors in the order of the layout (the robot's effectors):
    ``velocity_command`` (6 ne, per effector [w; v] world, summed over active Velocity
    events), ``contact_desired`` (ne: 1 enable, 0 disable, -1 no request),
    ``push_mode`` (ne: 1 while a Push or PushTo event is active), ``push_force_rate`` (ne,
    N/s), ``applied_spatial_force`` (list of ExternallyAppliedSpatialForce; empty outside
    ExternalPush intervals). ``body_indices`` maps each ExternalPush body name to its
    BodyIndex in the plant (built by :func:`body_indices_for`).
    """

    def __init__(self, events, *, body_indices: dict | None = None,
                 layout: EffectorLayout | None = None):
        super().__init__()
        self.layout = lay = default_layout() if layout is None else layout
        ne = lay.count
        events = list(events)
        validate_timeline(events, layout=lay)
        self._events = events
        self._velocity = [e for e in events if isinstance(e, Velocity)]
        self._contact = sorted([e for e in events if isinstance(e, Contact)],
                               key=lambda e: e.time_s)
        self._push = [e for e in events if isinstance(e, Push)]
        self._push_to = [e for e in events if isinstance(e, PushTo)]
        self._external = [e for e in events if isinstance(e, ExternalPush)]
        body_indices = dict(body_indices or {})
        for i, e in enumerate(events):
            if isinstance(e, ExternalPush) and e.body not in body_indices:
                raise ConfigError(f"timeline[{i}] (!ExternalPush).body: no body index for "
                                  f"{e.body!r}")
        self._body_index = body_indices

        self._lambda_port = self.DeclareVectorInputPort("lambda_d", lay.wrench_size)
        time_only = {self.time_ticket()}
        self._velocity_port = self.DeclareVectorOutputPort(
            "velocity_command", 6 * ne, self._calc_velocity, prerequisites_of_calc=time_only)
        self._contact_port = self.DeclareVectorOutputPort(
            "contact_desired", ne, self._calc_contact, prerequisites_of_calc=time_only)
        self._push_mode_port = self.DeclareVectorOutputPort(
            "push_mode", ne, self._calc_push_mode, prerequisites_of_calc=time_only)
        self._push_rate_port = self.DeclareVectorOutputPort(
            "push_force_rate", ne, self._calc_push_rate,
            prerequisites_of_calc={self.time_ticket(), self._lambda_port.ticket()})
        self._force_port = self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_applied_force, prerequisites_of_calc=time_only)

    # -- typed port getters (the rule: seiko_drake.systems) ------------------------------
    def get_input_port_lambda_d(self):
        return self._lambda_port

    def get_output_port_velocity_command(self):
        return self._velocity_port

    def get_output_port_contact_desired(self):
        return self._contact_port

    def get_output_port_push_mode(self):
        return self._push_mode_port

    def get_output_port_push_force_rate(self):
        return self._push_rate_port

    def get_output_port_applied_spatial_force(self):
        return self._force_port

    # -- plain functions of time (also used by tests and plots) --------------------------
    @property
    def events(self) -> list:
        return list(self._events)

    @property
    def has_push_to(self) -> bool:
        return bool(self._push_to)

    @property
    def has_external_pushes(self) -> bool:
        return bool(self._external)

    def velocity_at(self, t: float) -> np.ndarray:
        lay = self.layout
        v = np.zeros((lay.count, 6))
        for e in self._velocity:
            if _active(t, e.start_s, e.end_s):
                v[lay.index(e.effector)] += np.asarray(e.twist, dtype=float)
        return v.reshape(6 * lay.count)

    def contact_desired_at(self, t: float) -> np.ndarray:
        out = np.full(self.layout.count, -1.0)
        for e in self._contact:   # sorted by time: the latest one that started wins
            if t >= e.time_s - _EPS:
                out[self.layout.index(e.effector)] = 1.0 if e.enable else 0.0
        return out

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
                rate = (p.target_n - float(lambda_d[slot.normal])) / p.time_constant_s
                out[slot.index] += float(np.clip(rate, -p.max_rate_n_per_s,
                                                 p.max_rate_n_per_s))
        return out

    def applied_forces_at(self, t: float) -> list:
        forces = []
        for e in self._external:
            if _active(t, e.start_s, e.start_s + e.duration_s):
                f = ExternallyAppliedSpatialForce()
                f.body_index = self._body_index[e.body]
                f.p_BoBq_B = np.asarray(e.point, dtype=float)
                f.F_Bq_W = SpatialForce(np.asarray(e.torque, dtype=float),
                                        np.asarray(e.force, dtype=float))
                forces.append(f)
        return forces

    # -- output calculations --------------------------------------------------------------
    def _calc_velocity(self, ctx, out):
        out.SetFromVector(self.velocity_at(ctx.get_time()))

    def _calc_contact(self, ctx, out):
        out.SetFromVector(self.contact_desired_at(ctx.get_time()))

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


__all__ = ["Velocity", "Contact", "Push", "PushTo", "ExternalPush", "TimelineEvent",
           "EVENT_TYPES", "PIPELINE_EVENT_TYPES", "CommandTimeline", "validate_timeline",
           "timeline_end", "body_indices_for"]
