"""The Diagram of a scenario: the station driven by the SEIKO pipeline or a posture hold.

The station (the simulated robot) is driven either by a constant default-posture hold
(``pipeline.enabled: false``) or by the SEIKO pipeline (Retargeting -> Controller ->
servos, seiko_drake.pipeline), whose command inputs come from the scenario's timeline
(:class:`~seiko_drake.timeline.CommandTimeline`, which also applies external pushes).
Every logged signal gets a ``LogVectorOutput`` (see :data:`seiko_drake.logs.SENSOR_LOGS`
and :data:`seiko_drake.logs.LOG_DESCRIPTIONS`).
"""
from __future__ import annotations

import typing

import copy
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from seiko_drake.logs import SENSOR_LOGS
from seiko_drake.scenario import Scenario
from seiko_drake.station import RobotStation, make_station
from seiko_drake.layout import EffectorLayout
from seiko_drake.timeline import CommandTimeline, body_indices_for

__all__ = ["StepTimer", "BuiltScenario", "build_scenario", "add_posture_hold", "graphviz"]

_TIMELINE_COMMANDS = ("velocity_command", "contact_desired", "pose_command",
                      "pose_command_active", "push_mode", "push_force_rate")


class StepTimer:
    """Wall time of every call of ``obj.step`` (a timing hook on the SEIKO cores).

    The LeafSystems call ``self._core.step(...)`` in their discrete update, so replacing
    the bound method on the core instance measures the update's computation (QP build,
    solve, integration) without the input evaluation of upstream systems.
    """

    def __init__(self, obj):
        self.samples: list[float] = []
        inner = obj.step

        def step(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.samples.append(time.perf_counter() - t0)

        obj.step = step

    def summary_ms(self) -> dict:
        if not self.samples:
            return {"median": None, "p95": None, "max": None, "count": 0}
        s = np.asarray(self.samples) * 1e3
        return {"median": float(np.median(s)), "p95": float(np.percentile(s, 95)),
                "max": float(s.max()), "count": int(s.size)}


@dataclass
class BuiltScenario:
    scenario: Scenario
    station: RobotStation
    diagram: typing.Any              # pydrake Diagram
    station_system: typing.Any
    loggers: dict
    pipeline: typing.Any = None          # seiko_drake.pipeline.SeikoPipeline or None
    # The command source: the scenario's CommandTimeline, or a live MeshcatOperator.
    timeline: typing.Any = None
    timers: dict = field(default_factory=dict)

    @property
    def layout(self) -> EffectorLayout:
        """The effector layout of the scenario's robot."""
        return EffectorLayout.from_robot(self.station.robot)


class _Loggers:
    """Adds log sinks to ``builder`` at the scenario's log period; ``sinks``: name ->
    VectorLogSink (system name ``log_<name>``), in the order they were added."""

    def __init__(self, builder, period: float):
        self.sinks: dict = {}
        self._builder, self._period = builder, period

    def log(self, name: str, port) -> None:
        sink = LogVectorOutput(port, self._builder, publish_period=self._period)
        sink.set_name(f"log_{name}")
        self.sinks[name] = sink


def _add_timeline(builder, scenario: Scenario, station: RobotStation, st,
                  command_source=None):
    if command_source is not None:
        # A system with CommandTimeline's ports (the live operator, seiko_drake.teleop).
        timeline = builder.AddSystem(command_source(station))
        timeline.set_name("operator")
    elif not scenario.timeline:
        return None
    else:
        model = None
        X_WM = None
        if scenario.pipeline.enabled:
            from seiko_drake.model import WholeBodyModel
            model = WholeBodyModel(station.robot)
            X_WM = station.model_world_in_scene(model)
        timeline = builder.AddSystem(CommandTimeline(
            scenario.timeline, body_indices=body_indices_for(scenario.timeline, station.plant),
            layout=EffectorLayout.from_robot(station.robot), model=model, X_WM=X_WM,
            dt=scenario.pipeline.period_s, props=scenario.station.props))
        timeline.set_name("timeline")
    if timeline.has_external_pushes:
        builder.Connect(timeline.get_output_port_applied_spatial_force(),
                        st.GetInputPort("applied_spatial_force"))
    return timeline


def _add_pipeline(builder, scenario: Scenario, station: RobotStation, st, timeline,
                  loggers: _Loggers):
    """The SEIKO pipeline, fed by the timeline, with its signals logged."""
    from seiko_drake.model import WholeBodyModel
    from seiko_drake.pipeline import add_seiko_pipeline
    from seiko_drake.surfaces import ContactSurfaces
    cfg = scenario.pipeline
    X_WM = station.model_world_in_scene(WholeBodyModel(station.robot))
    pipeline = add_seiko_pipeline(
        builder, st, robot=station.robot,
        retargeting=copy.deepcopy(cfg.retargeting),
        controller=copy.deepcopy(cfg.controller),
        wrench_filter=copy.deepcopy(cfg.wrench_filter),
        admittance=copy.deepcopy(cfg.admittance),
        use_admittance=cfg.use_admittance, health=copy.deepcopy(cfg.health),
        initial_contacts=tuple(cfg.initial_contacts),
        period_s=cfg.period_s, lookahead_s=cfg.lookahead_s,
        surfaces=ContactSurfaces(scenario.station.props, X_WM),
        initial_theta=station.start_posture if scenario.station.start is not None else None,
        support_rotation=station.support_R_MS)
    rt, ctrl = pipeline.retargeting, pipeline.controller
    timers = {"retargeting": StepTimer(rt.core), "controller": StepTimer(ctrl.core)}
    log = loggers.log
    if timeline is not None:
        mon = pipeline.health
        for name in _TIMELINE_COMMANDS:
            # Through the health monitor's guards where it has the command.
            dst = rt.GetInputPort(name) if mon is None or name == "pose_command" \
                else mon.GetInputPort(name)
            builder.Connect(timeline.GetOutputPort(name), dst)
            log(name, timeline.GetOutputPort(name))
        builder.Connect(rt.get_output_port_lambda_d(), timeline.get_input_port_lambda_d())
        builder.Connect(rt.get_output_port_q_d(), timeline.get_input_port_q_d())
        builder.Connect(rt.get_output_port_contact_state(),
                        timeline.get_input_port_contact_state())
        builder.Connect(pipeline.wrench_filter.get_output_port_lambda_filtered(),
                        timeline.get_input_port_lambda_measured())
    for name in ("q_d", "lambda_d", "tau_d", "contact_state", "contact_frames"):
        log(name, rt.GetOutputPort(name))
    log("retargeting_diagnostics", rt.GetOutputPort("diagnostics"))
    log("lambda_flex", ctrl.GetOutputPort("lambda_flex"))
    log("controller_diagnostics", ctrl.GetOutputPort("diagnostics"))
    # What the servos are sent (after the health monitor's fade, when it is there).
    servo = ctrl.GetOutputPort("desired_state") if pipeline.health is None \
        else pipeline.health.get_output_port_desired_state()
    log("servo_command", servo)
    if pipeline.health is not None:
        log("health_status", pipeline.health.get_output_port_status())
    log("lambda_filtered", pipeline.wrench_filter.GetOutputPort("lambda_filtered"))
    for e in rt.layout.names:
        log(f"lambda_read_{e}", pipeline.read_model.GetOutputPort(f"wrench_{e}"))
    if pipeline.admittance is not None:
        log("admittance_velocity", pipeline.admittance.GetOutputPort("admittance_velocity"))
    return pipeline, timers


def add_posture_hold(builder, station, st):
    """Commands the station (its system ``st`` in ``builder``; a RobotStation or a
    MujocoStation) to hold its default posture: the servos alone, no SEIKO. Returns the
    source."""
    command = builder.AddSystem(ConstantVectorSource(station.default_desired_state()))
    command.set_name("posture_hold")
    builder.Connect(command.get_output_port(), st.GetInputPort("desired_state"))
    return command


def build_scenario(scenario: Scenario, *, meshcat=None, command_source=None) -> BuiltScenario:
    """The full Diagram of a scenario: station + (SEIKO pipeline or posture hold) +
    timeline + loggers (publish period ``scenario.log_period_s``); with a ``meshcat``,
    the views of :mod:`seiko_drake.views` (forces, CoM, support polygon, sim time).

    ``command_source``: a function of the RobotStation returning a LeafSystem with the
    ports of CommandTimeline, used instead of the scenario's timeline (the live operator
    of ``seiko-drake teleop``)."""
    builder = DiagramBuilder()
    station = make_station(scenario.station, meshcat=meshcat)
    st = builder.AddSystem(station.diagram)
    loggers = _Loggers(builder, scenario.log_period_s)
    timeline = _add_timeline(builder, scenario, station, st, command_source)
    pipeline, timers = None, {}
    if scenario.pipeline.enabled:
        pipeline, timers = _add_pipeline(builder, scenario, station, st, timeline, loggers)
    else:
        add_posture_hold(builder, station, st)
    for name in SENSOR_LOGS + tuple(f"wrench_{e}" for e in station.robot.effector_names):
        loggers.log(name, st.GetOutputPort(name))
    loggers.log("plant_state", st.GetOutputPort("plant_state"))
    if meshcat is not None:
        from seiko_drake.views import add_views, scene_camera
        add_views(builder, st, station, meshcat, period=scenario.publish_period_s,
                  pipeline=pipeline, camera=scene_camera(scenario, station))
    diagram = builder.Build()
    diagram.set_name(f"seiko_drake_{scenario.name}")
    return BuiltScenario(scenario, station, diagram, st, loggers.sinks, pipeline, timeline,
                         timers)


def graphviz(scenario: Scenario) -> str:
    built = build_scenario(scenario)
    return built.diagram.GetGraphvizString(max_depth=2)
