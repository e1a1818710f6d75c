"""Measured-wrench estimator: complementary filter (paper eq. (13)) and derivative.

seiko-reference §6.9. Pure numerics live in :mod:`seiko_drake.filters`.
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from seiko_drake.errors import ConfigError
from seiko_drake.filters import (
    EFFECTOR_NAMES,
    STACKED_WRENCH_SIZE,
    WRENCH_SIZES,
    WrenchDerivative,
    WrenchFilterConfig,
    complementary_step,
    lowpass_alpha,
)


class ComplementaryWrenchFilter(LeafSystem):
    """Complementary filter of the measured contact wrenches and their derivative.

    .. pydrake_system::

        name: ComplementaryWrenchFilter
        input_ports:
        - wrench_left_foot
        - wrench_right_foot
        - wrench_left_hand
        - wrench_right_hand
        - controller_wrench_rate (optional)
        - enabled (optional)
        - controller_integrating (optional)
        output_ports:
        - lambda_filtered
        - lambda_read_rate

    Inputs: raw measured wrenches λ_read (feet: 6 = [torque; force] in the sole frame;
    hands: 3 = force in the fixed contact frame C); the Controller's wrench-rate
    solution w (18, stacked [left_foot, right_foot, left_hand, right_hand]; zero when
    unconnected); ``enabled`` (4, > 0.5 = contact enabled; all enabled when
    unconnected); ``controller_integrating`` (1, > 0.5 = true; true when unconnected).

    Every Δt = 0.002 s (periodic discrete update, seiko-reference §1):

    * λ̃ ← α(λ̃ + Δt·w_prev) + (1 − α) λ_read, α = 0.997490 (0.2 Hz), for enabled
      contacts while the controller integrates; otherwise λ̃ = λ_read (eq. (13),
      §6.9). w is read as an input, so under Drake's discrete semantics it is the
      Controller's solution of the previous tick (w_prev) when the Controller is
      itself a 500 Hz discrete system.
    * λ̇_read = 10 Hz low-pass of (λ(t) − λ(t−τ))/τ on the raw λ_read, τ ≈ 0.05 s
      (ring buffer of 100 samples), for all four effectors (§6.9).

    Outputs (from discrete state, no direct feedthrough): ``lambda_filtered`` λ̃ (18)
    and ``lambda_read_rate`` λ̇_read (18), same stacked layout.

    Initialisation: the initialisation event sets λ̃ = λ_read (so the outputs are
    meaningful before the first tick) and empties the derivative buffer; the first
    periodic update after it (or from a default context) again takes λ̃ = λ_read,
    i.e. λ̃ is initialised to the first measured sample, then filtered.
    """

    def __init__(self, *, config: WrenchFilterConfig | None = None):
        super().__init__()
        config = WrenchFilterConfig() if config is None else config
        if not isinstance(config, WrenchFilterConfig):
            raise ConfigError(
                f"config must be a WrenchFilterConfig (got {type(config).__name__})")
        self._config = config
        self._alpha = lowpass_alpha(config.complementary_cutoff_hz, config.dt)
        self._derivative = WrenchDerivative(STACKED_WRENCH_SIZE, config=config)
        n = STACKED_WRENCH_SIZE

        self._wrench_ports = [
            self.DeclareVectorInputPort(f"wrench_{name}", size)
            for name, size in zip(EFFECTOR_NAMES, WRENCH_SIZES)]
        self._rate_port = self.DeclareVectorInputPort("controller_wrench_rate", n)
        self._enabled_port = self.DeclareVectorInputPort("enabled", len(EFFECTOR_NAMES))
        self._integrating_port = self.DeclareVectorInputPort("controller_integrating", 1)

        self._lambda_index = self.DeclareDiscreteState(n)
        self._derivative_index = self.DeclareDiscreteState(self._derivative.state_size)
        self._seeded_index = self.DeclareDiscreteState(1)  # 0 until the first sample

        self._lambda_port = self.DeclareStateOutputPort("lambda_filtered", self._lambda_index)
        self._lambda_rate_port = self.DeclareVectorOutputPort(
            "lambda_read_rate", BasicVector(n), self._calc_rate,
            prerequisites_of_calc={self.discrete_state_ticket(self._derivative_index)})

        self.DeclarePeriodicDiscreteUpdateEvent(config.dt, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    # ------------------------------------------------------------------ accessors
    @property
    def config(self) -> WrenchFilterConfig:
        return self._config

    def get_input_port_wrench_left_foot(self):
        return self._wrench_ports[0]

    def get_input_port_wrench_right_foot(self):
        return self._wrench_ports[1]

    def get_input_port_wrench_left_hand(self):
        return self._wrench_ports[2]

    def get_input_port_wrench_right_hand(self):
        return self._wrench_ports[3]

    def get_input_port_controller_wrench_rate(self):
        return self._rate_port

    def get_input_port_enabled(self):
        return self._enabled_port

    def get_input_port_controller_integrating(self):
        return self._integrating_port

    def get_output_port_lambda_filtered(self):
        return self._lambda_port

    def get_output_port_lambda_read_rate(self):
        return self._lambda_rate_port

    # ------------------------------------------------------------------ internals
    def _read(self, context) -> np.ndarray:
        return np.concatenate([p.Eval(context) for p in self._wrench_ports])

    def _active_mask(self, context) -> np.ndarray:
        if self._enabled_port.HasValue(context):
            enabled = np.asarray(self._enabled_port.Eval(context)) > 0.5
        else:
            enabled = np.ones(len(EFFECTOR_NAMES), dtype=bool)
        integrating = True
        if self._integrating_port.HasValue(context):
            integrating = bool(self._integrating_port.Eval(context)[0] > 0.5)
        return np.repeat(enabled & integrating, WRENCH_SIZES)

    def _initialize(self, context, discrete_state):
        discrete_state.set_value(self._lambda_index, self._read(context))
        discrete_state.set_value(self._derivative_index, self._derivative.initial_state())
        discrete_state.set_value(self._seeded_index, np.zeros(1))

    def _update(self, context, discrete_state):
        lam_read = self._read(context)
        if self._rate_port.HasValue(context):
            w_prev = self._rate_port.Eval(context)
        else:
            w_prev = np.zeros(STACKED_WRENCH_SIZE)
        seeded = context.get_discrete_state(self._seeded_index).GetAtIndex(0) > 0.5
        if seeded:
            lam_tilde = complementary_step(
                context.get_discrete_state(self._lambda_index).value(), lam_read, w_prev,
                self._active_mask(context), self._alpha, self._config.dt)
        else:
            lam_tilde = lam_read  # initialised to λ_read (§6.9)
        deriv, _ = self._derivative.step(
            context.get_discrete_state(self._derivative_index).value(), lam_read)
        discrete_state.set_value(self._lambda_index, lam_tilde)
        discrete_state.set_value(self._derivative_index, deriv)
        discrete_state.set_value(self._seeded_index, np.ones(1))

    def _calc_rate(self, context, output):
        output.SetFromVector(
            self._derivative.rate(context.get_discrete_state(self._derivative_index).value()))
