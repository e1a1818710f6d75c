"""Effector admittance (paper eq. (14), docs/algorithm.md#admittance) as a LeafSystem."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from seiko_drake.errors import ConfigError
from seiko_drake.filters import AdmittanceConfig, admittance_velocity
from seiko_drake.layout import EffectorLayout, default_layout


class EffectorAdmittance(LeafSystem):
    """Admittance twists of the free effectors from their measured wrenches.

    .. pydrake_system::

        name: EffectorAdmittance
        input_ports:
        - wrench_left_foot_W
        - wrench_right_foot_W
        - wrench_left_hand_W
        - wrench_right_hand_W
        - enabled (optional)
        output_ports:
        - admittance_velocity

    Inputs: measured wrenches applied by the environment on the robot, **already
    rotated to world** with the read model (docs/algorithm.md#read-model):
    feet 6 = [R_WS τ_S; R_WS f_S] (about the sole origin), hands 3 = C f_C. Doing the
    rotation upstream keeps this system free of frame bookkeeping (the read model
    owns R_WS and C). ``enabled`` (ne, > 0.5 = in contact); when unconnected all
    effectors count as enabled, so the output is zero (no spurious motion). One
    ``wrench_<effector>_W`` input per effector of the layout (above: the default robot's).

    Output ``admittance_velocity`` (6 ne) = ne × [ω; v] in world, in layout order; per
    channel (eq. (14)):
    g·(‖x‖ − d)·x̂ above the deadband d, else 0, norm clamped (hands: force only,
    10 N, 0.003 m/(N·s), 0.1 m/s; feet: force 50 N, 0.0005, 0.01 m/s and torque
    3 N·m, 0.05, 0.1 rad/s, docs/algorithm.md#admittanceconfig). Zero for enabled effectors.

    Stateless and direct-feedthrough: the reference computes it in the same tick as
    the command processing that consumes it (docs/algorithm.md#timing-and-pipeline-wiring).
    Put a ZeroOrderHold(0.002) after it if a sampled signal is wanted.
    """

    def __init__(self, *, config: AdmittanceConfig | None = None,
                 layout: EffectorLayout | None = None):
        super().__init__()
        self._layout = layout = default_layout() if layout is None else layout
        config = AdmittanceConfig() if config is None else config
        if not isinstance(config, AdmittanceConfig):
            raise ConfigError(
                f"config must be an AdmittanceConfig (got {type(config).__name__})")
        config.validate()
        self._config = config
        self._wrench_ports = [
            self.DeclareVectorInputPort(f"wrench_{slot.name}_W", slot.size) for slot in layout]
        self._enabled_port = self.DeclareVectorInputPort("enabled", layout.count)
        self._velocity_port = self.DeclareVectorOutputPort(
            "admittance_velocity", BasicVector(6 * layout.count), self._calc,
            prerequisites_of_calc={self.all_input_ports_ticket()})

    @property
    def config(self) -> AdmittanceConfig:
        return self._config

    @property
    def layout(self) -> EffectorLayout:
        return self._layout

    def get_input_port_wrench_W(self, effector: str):
        """The world-frame measured wrench input of ``effector``."""
        return self._wrench_ports[self._layout.index(effector)]

    def get_input_port_enabled(self):
        return self._enabled_port

    def get_output_port_admittance_velocity(self):
        return self._velocity_port

    def _calc(self, context, output):
        if self._enabled_port.HasValue(context):
            enabled = np.asarray(self._enabled_port.Eval(context)) > 0.5
        else:
            enabled = np.ones(self._layout.count, dtype=bool)
        out = np.zeros(6 * self._layout.count)
        for i, port in enumerate(self._wrench_ports):
            if not enabled[i]:  # free effector only (eq. (14)); enabled ports are not read
                out[6 * i:6 * i + 6] = admittance_velocity(port.Eval(context), self._config)
        output.SetFromVector(out)
