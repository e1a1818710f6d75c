"""Measured-wrench estimator: complementary filter (paper eq. (13)) and derivative.

docs/algorithm.md#complementary-filter. Pure numerics live in :mod:`seiko_drake.filters`.
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from seiko_drake.errors import ConfigError
from seiko_drake.filters import (
    WrenchDerivative,
    WrenchFilterConfig,
    complementary_step,
    lowpass_alpha,
)
from seiko_drake.layout import EffectorLayout, default_layout
from seiko_drake.timing import PERIOD_S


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

    One ``wrench_<effector>`` input per effector of the layout (the ports above are
    the default robot's).
    Inputs: raw measured wrenches λ_read (plane contacts: 6 = [torque; force] in
    the sole frame; point contacts: 3 = force in the contact frame C); the Controller's
    wrench-rate solution w (m, the layout's stacked wrench; zero when unconnected);
    ``enabled`` (ne, > 0.5 = contact enabled; all enabled when unconnected);
    ``controller_integrating`` (1, > 0.5 = true; true when unconnected).

    Every Δt = 0.002 s (periodic discrete update,
    docs/algorithm.md#timing-and-pipeline-wiring):

    * λ̃ ← α(λ̃ + Δt·w_prev) + (1 − α) λ_read, α = 0.997490 (0.2 Hz), for enabled
      contacts while the controller integrates; otherwise λ̃ = λ_read (eq. (13)).
      w is read as an input, so under Drake's discrete semantics it is the
      Controller's solution of the previous tick (w_prev) when the Controller is
      itself a 500 Hz discrete system.
    * λ̇_read = low-pass (``derivative_cutoff_hz``) of (λ(t) − λ(t−τ))/τ on the raw
      λ_read, τ ≈ 0.05 s, for every effector (docs/algorithm.md#complementary-filter).

    Outputs (from discrete state, no direct feedthrough): ``lambda_filtered`` λ̃ (m)
    and ``lambda_read_rate`` λ̇_read (m), same stacked layout.

    Initialisation: the initialisation event sets λ̃ = λ_read (so the outputs are
    meaningful before the first tick) and empties the derivative buffer; the first
    periodic update after it (or from a default context) again takes λ̃ = λ_read,
    i.e. λ̃ is initialised to the first measured sample, then filtered.
    """

    def __init__(self, *, config: WrenchFilterConfig | None = None,
                 layout: EffectorLayout | None = None, dt: float = PERIOD_S):
        super().__init__()
        self._layout = layout = default_layout() if layout is None else layout
        config = WrenchFilterConfig() if config is None else config
        if not isinstance(config, WrenchFilterConfig):
            raise ConfigError(
                f"config must be a WrenchFilterConfig (got {type(config).__name__})")
        self._config = config
        config.validate(dt)
        self._dt = float(dt)
        self._alpha = lowpass_alpha(config.complementary_cutoff_hz, dt)
        n = layout.wrench_size
        self._derivative = WrenchDerivative(n, config=config, dt=dt)

        self._wrench_ports = [
            self.DeclareVectorInputPort(f"wrench_{slot.name}", slot.size) for slot in layout]
        self._rate_port = self.DeclareVectorInputPort("controller_wrench_rate", n)
        self._enabled_port = self.DeclareVectorInputPort("enabled", layout.count)
        self._integrating_port = self.DeclareVectorInputPort("controller_integrating", 1)

        self._lambda_index = self.DeclareDiscreteState(n)
        self._derivative_index = self.DeclareDiscreteState(self._derivative.state_size)
        self._seeded_index = self.DeclareDiscreteState(1)  # 0 until the first sample

        self._lambda_port = self.DeclareStateOutputPort("lambda_filtered", self._lambda_index)
        self._lambda_rate_port = self.DeclareVectorOutputPort(
            "lambda_read_rate", BasicVector(n), self._calc_rate,
            prerequisites_of_calc={self.discrete_state_ticket(self._derivative_index)})

        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    # ------------------------------------------------------------------ accessors
    @property
    def config(self) -> WrenchFilterConfig:
        return self._config

    @property
    def layout(self) -> EffectorLayout:
        return self._layout

    def get_input_port_wrench(self, effector: str):
        """The raw measured wrench input of ``effector``."""
        return self._wrench_ports[self._layout.index(effector)]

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
            enabled = np.ones(self._layout.count, dtype=bool)
        integrating = True
        if self._integrating_port.HasValue(context):
            integrating = bool(self._integrating_port.Eval(context)[0] > 0.5)
        return self._layout.axes(enabled & integrating)

    def _initialize(self, context, discrete_state):
        discrete_state.set_value(self._lambda_index, self._read(context))
        discrete_state.set_value(self._derivative_index, self._derivative.initial_state())
        discrete_state.set_value(self._seeded_index, np.zeros(1))

    def _update(self, context, discrete_state):
        lam_read = self._read(context)
        if self._rate_port.HasValue(context):
            w_prev = self._rate_port.Eval(context)
        else:
            w_prev = np.zeros(self._layout.wrench_size)
        seeded = context.get_discrete_state(self._seeded_index).GetAtIndex(0) > 0.5
        if seeded:
            lam_tilde = complementary_step(
                context.get_discrete_state(self._lambda_index).value(), lam_read, w_prev,
                self._active_mask(context), self._alpha, self._dt)
        else:
            lam_tilde = lam_read  # initialised to λ_read (eq. (13))
        deriv, _ = self._derivative.step(
            context.get_discrete_state(self._derivative_index).value(), lam_read)
        discrete_state.set_value(self._lambda_index, lam_tilde)
        discrete_state.set_value(self._derivative_index, deriv)
        discrete_state.set_value(self._seeded_index, np.ones(1))

    def _calc_rate(self, context, output):
        output.SetFromVector(
            self._derivative.rate(context.get_discrete_state(self._derivative_index).value()))
