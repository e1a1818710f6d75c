"""ComplementaryWrenchFilter LeafSystem (paper eq. (13), docs/algorithm.md#complementary-filter)."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from seiko_drake.errors import ConfigError
from seiko_drake.filters import WrenchFilterConfig, lowpass_alpha
from seiko_drake.systems.wrench_filter import ComplementaryWrenchFilter

DT = 0.002
SIZES = {"wrench_left_foot": 6, "wrench_right_foot": 6,
         "wrench_left_hand": 3, "wrench_right_hand": 3}
ALPHA = lowpass_alpha(0.2, DT)
ALPHA_D = lowpass_alpha(WrenchFilterConfig().derivative_cutoff_hz, DT)


def input_port(sys, name):
    """The typed getter of an input port (per-effector ones take the effector)."""
    if name.startswith("wrench_"):
        return sys.get_input_port_wrench(name[len("wrench_"):])
    return getattr(sys, f"get_input_port_{name}")()


def fix_wrenches(sys, ctx, lam):
    lam = np.asarray(lam, float)
    i = 0
    for name, m in SIZES.items():
        input_port(sys, name).FixValue(ctx, lam[i:i + m])
        i += m


def tick(sys, ctx, k=1):
    for _ in range(k):
        ctx.SetDiscreteState(sys.EvalUniquePeriodicDiscreteUpdate(ctx))


def out(sys, ctx):
    lf = sys.get_output_port_lambda_filtered().Eval(ctx)
    lr = sys.get_output_port_lambda_read_rate().Eval(ctx)
    assert np.all(np.isfinite(lf)) and np.all(np.isfinite(lr))
    return lf, lr


def test_structure():
    sys = ComplementaryWrenchFilter()
    inputs = dict(SIZES, controller_wrench_rate=18, enabled=4, controller_integrating=1)
    assert sys.num_input_ports() == len(inputs)
    for i, (name, size) in enumerate(inputs.items()):
        port = input_port(sys, name)
        assert port.get_name() == name and port.size() == size
        assert port.get_index() == sys.get_input_port(i).get_index()
    assert sys.num_output_ports() == 2
    for name in ("lambda_filtered", "lambda_read_rate"):
        port = getattr(sys, f"get_output_port_{name}")()
        assert port.get_name() == name and port.size() == 18
    attr = sys.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attr is not None and attr.period_sec() == DT and attr.offset_sec() == 0.0
    for i in range(sys.num_input_ports()):   # outputs come from discrete state
        for j in range(2):
            assert not sys.HasDirectFeedthrough(i, j)


def test_bad_config():
    with pytest.raises(ConfigError, match="derivative_window"):
        ComplementaryWrenchFilter(config=WrenchFilterConfig(derivative_window=-1.0))
    with pytest.raises(ConfigError, match="config"):
        ComplementaryWrenchFilter(config=0.2)
    with pytest.raises(TypeError):
        ComplementaryWrenchFilter(WrenchFilterConfig())  # keyword-only


def test_initialisation_event_seeds_from_first_measurement():
    sys = ComplementaryWrenchFilter()
    ctx = sys.CreateDefaultContext()
    lam_a = np.linspace(-50.0, 400.0, 18)
    fix_wrenches(sys, ctx, lam_a)
    sys.ExecuteInitializationEvents(ctx)
    lf, lr = out(sys, ctx)
    assert np.allclose(lf, lam_a) and np.all(lr == 0.0)
    # a default context (no initialisation events) is seeded by the first tick too
    ctx2 = sys.CreateDefaultContext()
    fix_wrenches(sys, ctx2, lam_a)
    tick(sys, ctx2)
    assert np.allclose(out(sys, ctx2)[0], lam_a)


def test_step_response_closed_form_after_k_updates():
    sys = ComplementaryWrenchFilter()
    ctx = sys.CreateDefaultContext()
    lam_a = np.linspace(-50.0, 400.0, 18)
    lam_b = lam_a[::-1] + 7.0
    fix_wrenches(sys, ctx, lam_a)
    sys.ExecuteInitializationEvents(ctx)
    tick(sys, ctx)  # first sample: λ̃_0 = λ_a
    fix_wrenches(sys, ctx, lam_b)
    for k in range(1, 301):
        tick(sys, ctx)
        lf, _ = out(sys, ctx)
        assert np.allclose(lf, lam_b + ALPHA ** k * (lam_a - lam_b), rtol=0, atol=1e-9)


def test_prediction_input_enabled_mask_and_integrating_flag():
    sys = ComplementaryWrenchFilter()
    ctx = sys.CreateDefaultContext()
    lam = np.full(18, 100.0)
    w = np.arange(18.0)
    fix_wrenches(sys, ctx, lam)
    sys.ExecuteInitializationEvents(ctx)
    tick(sys, ctx)
    sys.get_input_port_controller_wrench_rate().FixValue(ctx, w)
    tick(sys, ctx)
    assert np.allclose(out(sys, ctx)[0], lam + ALPHA * DT * w)  # α(λ̃ + Δt w) + (1−α) λ
    # disabled contacts (right foot, left hand) pass λ_read through
    sys.get_input_port_enabled().FixValue(ctx, [1.0, 0.0, 0.0, 1.0])
    lam2 = np.full(18, 50.0)
    fix_wrenches(sys, ctx, lam2)
    prev = out(sys, ctx)[0]
    tick(sys, ctx)
    lf = out(sys, ctx)[0]
    filt = ALPHA * (prev + DT * w) + (1 - ALPHA) * lam2
    mask = np.repeat([True, False, False, True], [6, 6, 3, 3])
    assert np.allclose(lf[mask], filt[mask]) and np.all(lf[~mask] == lam2[~mask])
    # controller not integrating: everything passes through
    sys.get_input_port_controller_integrating().FixValue(ctx, [0.0])
    fix_wrenches(sys, ctx, lam)
    tick(sys, ctx)
    assert np.all(out(sys, ctx)[0] == lam)


def test_simulator_ramp_tracking_rate_and_no_nan():
    """Ramp λ_read with the consistent prediction w = slope: λ̃ tracks with no lag,
    λ̇_read → slope with the closed form slope·(1 − α_d^k); finite on every tick."""
    slope = np.linspace(-60.0, 60.0, 18)
    lam0 = np.linspace(10.0, 500.0, 18)
    builder = DiagramBuilder()
    filt = builder.AddSystem(ComplementaryWrenchFilter())
    i = 0
    for name, m in SIZES.items():
        traj = PiecewisePolynomial.FirstOrderHold(
            [0.0, 10.0], np.vstack([lam0[i:i + m], lam0[i:i + m] + 10.0 * slope[i:i + m]]).T)
        src = builder.AddSystem(TrajectorySource(traj))
        builder.Connect(src.get_output_port(), input_port(filt, name))
        i += m
    w = builder.AddSystem(ConstantVectorSource(slope))
    builder.Connect(w.get_output_port(), filt.get_input_port_controller_wrench_rate())
    diagram = builder.Build()
    sim = Simulator(diagram)
    fctx = filt.GetMyContextFromRoot(sim.get_mutable_context())
    sim.Initialize()
    for k in range(1, 1001):   # alpha_d^1000 ~ 1e-11 at the default 2 Hz
        sim.AdvanceTo(k * DT)
        lf, lr = out(filt, fctx)
        # after AdvanceTo(k Δt) the updates at 0 … (k−1)Δt have been applied
        assert np.allclose(lf, lam0 + slope * (k - 1) * DT, atol=1e-9)
        assert np.allclose(lr, slope * (1 - ALPHA_D ** (k - 1)), atol=1e-7)
    assert np.allclose(lr, slope, atol=1e-6)
