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

from pydrake.systems.primitives import ZeroOrderHold

from seiko_drake.controller import ControllerConfig
from seiko_drake.filters import AdmittanceConfig, WrenchFilterConfig
from seiko_drake.model import WholeBodyModel
from seiko_drake.retargeting import RetargetingConfig
from seiko_drake.systems.admittance import EffectorAdmittance
from seiko_drake.systems.controller import SeikoController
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


def add_seiko_pipeline(builder, station_system, *, robot=None,
                       retargeting: RetargetingConfig | None = None,
                       controller: ControllerConfig | None = None,
                       wrench_filter: WrenchFilterConfig | None = None,
                       admittance: AdmittanceConfig | None = None,
                       use_admittance: bool = True,
                       initial_contacts=None, period_s: float = PERIOD_S,
                       lookahead_s: float = LOOKAHEAD_S) -> SeikoPipeline:
    """Adds and connects the SEIKO systems; ``station_system`` is the RobotStation diagram
    added to ``builder``. Command inputs of the Retargeting are left for the caller;
    ``initial_contacts`` defaults to the robot's feet (EffectorLayout.foot_names);
    ``period_s`` and ``lookahead_s`` are handed to every system (seiko_drake.timing)."""
    rt = builder.AddSystem(SeikoRetargeting(model=WholeBodyModel(robot), config=retargeting,
                                            initial_contacts=initial_contacts, dt=period_s,
                                            lookahead_s=lookahead_s))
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
    builder.Connect(st.GetOutputPort("joint_position"), read.get_input_port_joint_position())
    builder.Connect(rt.get_output_port_q_d(), read.get_input_port_q_d())
    builder.Connect(rt.get_output_port_contact_state(), read.get_input_port_contact_state())
    for e in layout.names:
        # Only the effectors with an F/T sensor (wrench_source ft) read one; the others'
        # wrenches come from the joint torques (docs/robots.md#wrench-source).
        if read.has_input_port_wrench(e):
            builder.Connect(st.GetOutputPort(f"wrench_{e}"), read.get_input_port_wrench(e))
        builder.Connect(read.get_output_port_wrench(e), filt.get_input_port_wrench(e))
    if read.uses_joint_torques:
        builder.Connect(st.GetOutputPort("joint_torque"), read.get_input_port_joint_torque())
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
    builder.Connect(filt.get_output_port_lambda_read_rate(),
                    ctrl.get_input_port_lambda_read_rate())
    builder.Connect(st.GetOutputPort("joint_torque"), ctrl.get_input_port_joint_torque())
    builder.Connect(ctrl.get_output_port_desired_state(), st.GetInputPort("desired_state"))

    adm = None
    if use_admittance:
        adm = builder.AddSystem(EffectorAdmittance(config=admittance, layout=layout))
        adm.set_name("admittance")
        for e in layout.names:
            builder.Connect(read.get_output_port_wrench_W(e), adm.get_input_port_wrench_W(e))
        builder.Connect(ctrl.get_output_port_enabled(), adm.get_input_port_enabled())
        # Sampled like the rest of the 500 Hz pipeline.
        zoh = builder.AddSystem(ZeroOrderHold(period_s, 6 * layout.count))
        zoh.set_name("admittance_hold")
        builder.Connect(adm.get_output_port_admittance_velocity(), zoh.get_input_port())
        builder.Connect(zoh.get_output_port(), rt.get_input_port_admittance_velocity())
    return SeikoPipeline(rt, ctrl, read, filt, adm)
