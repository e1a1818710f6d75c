"""The SEIKO Drake systems (LeafSystems): Retargeting, Controller, ReadModel,
ComplementaryWrenchFilter, EffectorAdmittance.

Port getters, one rule for every LeafSystem of the package (these five, and
:class:`seiko_drake.timeline.CommandTimeline` and :class:`seiko_drake.sensors.RobotSensors`):
each input port ``<name>`` has a typed getter ``get_input_port_<name>()`` and each output
port ``<name>`` a ``get_output_port_<name>()``, returning the port (Drake's convention,
as pydrake's ``JointStiffnessController.get_input_port_estimated_state()``). Ports
declared once per effector of the layout (``wrench_<effector>``,
``wrench_<effector>_W``) have one getter that takes the effector name:
``get_input_port_wrench(effector)``, ``get_output_port_wrench(effector)``,
``get_output_port_wrench_W(effector)``, ``get_input_port_wrench_W(effector)``; an unknown
effector is a ConfigError. ``GetInputPort("<name>")`` still works; the getters are the
checked spelling. tests/test_port_getters.py holds every system to the rule.
"""
