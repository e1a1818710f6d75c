"""Wires the SEIKO pipeline around the simulated station (design.md data flow).

    commands -> SeikoRetargeting -(q_d, theta_d, lambda_d, ...)-> SeikoController
                     ^  admittance                                     | desired_state
                     |                                                 v
    EffectorAdmittance <- ReadModel <- raw F/T, encoders <- RobotStation (plant + servos)
                                  \\-> ComplementaryWrenchFilter -> SeikoController

Every SEIKO system runs at 500 Hz as a periodic discrete update; the plant steps at 1 kHz.
The systems only see sensor ports of the station (never the plant's true state).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from pydrake.systems.primitives import ZeroOrderHold

from seiko_drake.controller import ControllerConfig
from seiko_drake.filters import AdmittanceConfig, WrenchFilterConfig
from seiko_drake.health import HealthConfig
from seiko_drake.model import WholeBodyModel
from seiko_drake.retargeting import RetargetingConfig
from seiko_drake.systems.admittance import EffectorAdmittance
from seiko_drake.systems.controller import SeikoController
from seiko_drake.systems.health import HealthMonitor
from seiko_drake.systems.read_model import ReadModel
from seiko_drake.systems.retargeting import SeikoRetargeting
from seiko_drake.systems.wrench_filter import ComplementaryWrenchFilter
from seiko_drake.timing import LOOKAHEAD_S, PERIOD_S


@dataclasses.dataclass
class SeikoPipeline:
    """Handles on the systems of one wired pipeline."""
    retargeting: SeikoRetargeting
    controller: SeikoController
    read_model: ReadModel
    wrench_filter: ComplementaryWrenchFilter
    admittance: EffectorAdmittance | None
    health: HealthMonitor | None = None


def add_seiko_pipeline(builder, station_system, *, robot=None,
                       retargeting: RetargetingConfig | None = None,
                       controller: ControllerConfig | None = None,
                       wrench_filter: WrenchFilterConfig | None = None,
                       admittance: AdmittanceConfig | None = None,
                       use_admittance: bool = True,
                       health: HealthConfig | None = None,
                       initial_contacts=None, period_s: float = PERIOD_S,
                       lookahead_s: float = LOOKAHEAD_S, surfaces=None,
                       initial_theta=None, support_rotation=None) -> SeikoPipeline:
    """Adds and connects the SEIKO systems; ``station_system`` is the RobotStation diagram
    added to ``builder``. Command inputs of the Retargeting are left for the caller;
    ``initial_contacts`` defaults to the robot's feet (EffectorLayout.foot_names);
    ``period_s`` and ``lookahead_s`` are handed to every system (seiko_drake.timing);
    ``surfaces`` (seiko_drake.surfaces.ContactSurfaces): where the point contacts' frames
    come from at enabling, handed from the Retargeting to the Controller and the ReadModel
    on ``contact_frames`` (None: the robot file's contact_rpy); ``initial_theta`` and
    ``support_rotation``: the start posture and the support sole's R_MS
    (RobotStation.start_posture / support_R_MS; None: the default posture, level);
    with an enabled ``health`` config the HealthMonitor (seiko_drake.systems.health) sits
    between the ReadModel and the filter and admittance, and between the Controller and
    the servos (the operator's commands are routed through it by the caller)."""
    rt = builder.AddSystem(SeikoRetargeting(model=WholeBodyModel(robot), config=retargeting,
                                            initial_contacts=initial_contacts, dt=period_s,
                                            lookahead_s=lookahead_s, surfaces=surfaces,
                                            initial_theta=initial_theta,
                                            support_rotation=support_rotation))
    rt.set_name("seiko_retargeting")
    ctrl = builder.AddSystem(SeikoController(model=WholeBodyModel(robot), config=controller,
                                             dt=period_s, lookahead_s=lookahead_s))
    ctrl.set_name("seiko_controller")
    read = builder.AddSystem(ReadModel(model=WholeBodyModel(robot)))
    read.set_name("read_model")
    layout = rt.layout
    filt = builder.AddSystem(ComplementaryWrenchFilter(config=wrench_filter, layout=layout,
                                                       dt=period_s))
    filt.set_name("wrench_filter")

    st = station_system
    mon = None
    if health is not None and health.enabled:
        mon = _add_health(builder, st, rt, ctrl, read, health, robot=rt.core.model.robot,
                          period_s=period_s)
    _connect_read_model(builder, st, rt, read, filt, mon)
    builder.Connect(rt.get_output_port_contact_frames(), ctrl.get_input_port_contact_frames())
    builder.Connect(ctrl.get_output_port_wrench_rate(),
                    filt.get_input_port_controller_wrench_rate())
    builder.Connect(ctrl.get_output_port_enabled(), filt.get_input_port_enabled())
    builder.Connect(ctrl.get_output_port_integrating(),
                    filt.get_input_port_controller_integrating())

    builder.Connect(rt.get_output_port_q_d(), ctrl.get_input_port_q_d())
    builder.Connect(rt.get_output_port_theta_d_rate(), ctrl.get_input_port_theta_d_rate())
    builder.Connect(rt.get_output_port_lambda_d(), ctrl.get_input_port_lambda_d())
    builder.Connect(rt.get_output_port_lambda_d_rate(), ctrl.get_input_port_lambda_d_rate())
    builder.Connect(rt.get_output_port_contact_state(), ctrl.get_input_port_contact_state())
    builder.Connect(filt.get_output_port_lambda_filtered(), ctrl.get_input_port_lambda_filtered())
    builder.Connect(filt.get_output_port_lambda_filtered(), rt.get_input_port_lambda_measured())
    builder.Connect(filt.get_output_port_lambda_read_rate(),
                    ctrl.get_input_port_lambda_read_rate())
    builder.Connect(st.GetOutputPort("joint_torque"), ctrl.get_input_port_joint_torque())
    builder.Connect(ctrl.get_output_port_desired_state() if mon is None
                    else mon.get_output_port_desired_state(), st.GetInputPort("desired_state"))

    adm = None
    if use_admittance:
        adm = builder.AddSystem(EffectorAdmittance(config=admittance, layout=layout))
        adm.set_name("admittance")
        for e in layout.names:
            builder.Connect(read.get_output_port_wrench_W(e) if mon is None
                            else mon.get_output_port_wrench_W(e),
                            adm.get_input_port_wrench_W(e))
        builder.Connect(ctrl.get_output_port_enabled(), adm.get_input_port_enabled())
        # Sampled like the rest of the 500 Hz pipeline.
        zoh = builder.AddSystem(ZeroOrderHold(period_s, 6 * layout.count))
        zoh.set_name("admittance_hold")
        builder.Connect(adm.get_output_port_admittance_velocity(), zoh.get_input_port())
        builder.Connect(zoh.get_output_port(), rt.get_input_port_admittance_velocity())
    return SeikoPipeline(rt, ctrl, read, filt, adm, mon)



def _connect_read_model(builder, st, rt, read, filt, mon) -> None:
    """The ReadModel's inputs (encoders, the plan, the contact frames, the F/T or joint
    torques) and its wrenches to the filter (through the health monitor if there is one)."""
    builder.Connect(st.GetOutputPort("joint_position"), read.get_input_port_joint_position())
    builder.Connect(rt.get_output_port_q_d(), read.get_input_port_q_d())
    builder.Connect(rt.get_output_port_contact_state(), read.get_input_port_contact_state())
    builder.Connect(rt.get_output_port_contact_frames(), read.get_input_port_contact_frames())
    for e in rt.layout.names:
        # Only the effectors with an F/T sensor (wrench_source ft) read one; the others'
        # wrenches come from the joint torques (docs/robots.md#wrench-source).
        if read.has_input_port_wrench(e):
            builder.Connect(st.GetOutputPort(f"wrench_{e}"), read.get_input_port_wrench(e))
        builder.Connect(read.get_output_port_wrench(e) if mon is None
                        else mon.get_output_port_wrench(e), filt.get_input_port_wrench(e))
    if read.uses_joint_torques:
        builder.Connect(st.GetOutputPort("joint_torque"), read.get_input_port_joint_torque())

def _add_health(builder, st, rt, ctrl, read, config: HealthConfig, *, robot,
                period_s: float) -> HealthMonitor:
    """The HealthMonitor with its sensor, model and QP inputs connected."""
    model, lay = rt.core.model, rt.layout
    weight = model.total_mass * float(np.linalg.norm(model.gravity_W))
    # What each effector senses (the robot file's wrench_source): an F/T, and a wrench
    # while free (an F/T, or a foot estimated from the joint torques; not a hand).
    ft = np.array([robot.effector_wrench_source(e) == "ft" for e in lay.names])
    sensors = getattr(getattr(st, "config", None), "sensors", None)
    mon = builder.AddSystem(HealthMonitor(
        lay, n=model.n, weight_n=weight, velocity_limit=robot.velocity_limit,
        config=config, dt=period_s, joint_names=robot.joint_names,
        effort_limit=robot.effort, normal_max=rt.core.f_max, stiffness=robot.K,
        damping=robot.damping, ft_sensor=ft, free_sensed=ft | lay.is_foot,
        ft_noise_std=sensors.ft_force.std if sensors is not None else 0.0))
    mon.set_name("health_monitor")
    for k, e in enumerate(lay.names):
        builder.Connect(read.get_output_port_wrench(e), mon.get_input_port_wrench(e))
        builder.Connect(read.get_output_port_wrench_W(e), mon.get_input_port_wrench_W(e))
        if ft[k]:
            builder.Connect(st.GetOutputPort(f"wrench_{e}"), mon.get_input_port_ft(e))
    for src, dst in (
            (ctrl.get_output_port_lambda_flex(), mon.get_input_port_lambda_flex()),
            (rt.get_output_port_lambda_d(), mon.get_input_port_lambda_d()),
            (rt.get_output_port_contact_state(), mon.get_input_port_contact_state()),
            (ctrl.get_output_port_integrating(), mon.get_input_port_integrating()),
            (ctrl.get_output_port_diagnostics(), mon.get_input_port_controller_diagnostics()),
            (rt.get_output_port_diagnostics(), mon.get_input_port_retargeting_diagnostics()),
            (st.GetOutputPort("joint_position"), mon.get_input_port_joint_position()),
            (st.GetOutputPort("joint_torque"), mon.get_input_port_joint_torque()),
            (st.GetOutputPort("joint_velocity"), mon.get_input_port_joint_velocity()),
            (mon.get_output_port_feedback_hold(), ctrl.get_input_port_feedback_hold()),
            (ctrl.get_output_port_desired_state(),
             mon.get_input_port_controller_desired_state()),
            (rt.get_output_port_desired_state(),
             mon.get_input_port_retargeting_desired_state())):
        builder.Connect(src, dst)
    for name in ("velocity_command", "pose_command_active", "contact_desired", "push_mode",
                 "push_force_rate"):
        builder.Connect(mon.GetOutputPort(name), rt.GetInputPort(name))
    return mon
