"""EffectorAdmittance LeafSystem (paper eq. (14), docs/algorithm.md#admittance)."""
import numpy as np
import pytest

from seiko_drake.errors import ConfigError
from seiko_drake.filters import AdmittanceChannel, AdmittanceConfig
from seiko_drake.systems.admittance import EffectorAdmittance

INPUTS = {"wrench_left_foot_W": 6, "wrench_right_foot_W": 6,
          "wrench_left_hand_W": 3, "wrench_right_hand_W": 3}


def input_port(sys, name):
    """The typed getter of an input port (per-effector ones take the effector)."""
    if name.startswith("wrench_"):
        return sys.get_input_port_wrench_W(name[len("wrench_"):-len("_W")])
    return getattr(sys, f"get_input_port_{name}")()


def make(wrenches, enabled=None, config=None):
    sys = EffectorAdmittance() if config is None else EffectorAdmittance(config=config)
    ctx = sys.CreateDefaultContext()
    for name, value in zip(INPUTS, wrenches):
        if value is not None:
            input_port(sys, name).FixValue(ctx, value)
    if enabled is not None:
        sys.get_input_port_enabled().FixValue(ctx, enabled)
    v = sys.get_output_port_admittance_velocity().Eval(ctx)
    assert v.shape == (24,) and np.all(np.isfinite(v))
    return v.reshape(4, 6)


def test_structure():
    sys = EffectorAdmittance()
    inputs = dict(INPUTS, enabled=4)
    assert sys.num_input_ports() == len(inputs)
    for i, (name, size) in enumerate(inputs.items()):
        port = input_port(sys, name)
        assert port.get_name() == name and port.size() == size
        assert port.get_index() == sys.get_input_port(i).get_index()
    out = sys.get_output_port_admittance_velocity()
    assert sys.num_output_ports() == 1 and out.get_name() == "admittance_velocity"
    assert out.size() == 24
    # stateless, direct feedthrough (computed in the same tick as its consumer,
    # docs/algorithm.md#timing-and-pipeline-wiring)
    assert sys.GetUniquePeriodicDiscreteUpdateAttribute() is None
    assert sys.CreateDefaultContext().num_discrete_state_groups() == 0
    assert sys.HasDirectFeedthrough(0, 0)


def test_bad_config():
    with pytest.raises(ConfigError, match="gain"):
        EffectorAdmittance(config=AdmittanceConfig(
            foot_force=AdmittanceChannel(deadband=50.0, gain=-1.0, max_norm=0.01)))
    with pytest.raises(ConfigError, match="config"):
        EffectorAdmittance(config={"hand_force": None})


FOOT = np.array([0.0, 4.0, 0.0, 0.0, 0.0, 60.0])    # 1 N·m and 10 N above the deadbands
HAND = np.array([0.0, -22.0, 0.0])                 # 12 N above the deadband


def test_closed_form_for_free_effectors():
    v = make([FOOT, 2 * FOOT, HAND, np.array([3.0, 4.0, 0.0])], enabled=[0, 0, 0, 0])
    assert np.allclose(v[0], [0, 0.05 * 1.0, 0, 0, 0, 0.0005 * 10.0])
    assert np.allclose(v[1], [0, 0.1, 0, 0, 0, 0.01])   # 0.25 rad/s, 0.035 m/s: both clamped
    assert np.allclose(v[2], [0, 0, 0, 0, -0.003 * 12.0, 0])   # yields along the force
    assert np.all(v[3] == 0.0)                                 # |f| = 5 N < 10 N deadband
    big = make([None, None, None, np.array([0.0, 0.0, 1e4])], enabled=[1, 1, 1, 0])
    assert np.allclose(big[3], [0, 0, 0, 0, 0, 0.1])          # hand clamp 0.1 m/s


def test_zero_for_enabled_effectors_and_by_default():
    v = make([FOOT, FOOT, HAND, HAND], enabled=[1, 0, 1, 0])
    assert np.all(v[[0, 2]] == 0.0) and np.any(v[1] != 0.0) and np.any(v[3] != 0.0)
    assert np.all(make([FOOT, FOOT, HAND, HAND]) == 0.0)      # unconnected mask: all enabled


def test_custom_config_slope():
    cfg = AdmittanceConfig(hand_force=AdmittanceChannel(deadband=0.0, gain=0.01, max_norm=1.0))
    for f in (1.0, 5.0, 20.0):
        v = make([None, None, np.array([f, 0.0, 0.0]), None], enabled=[1, 1, 0, 1], config=cfg)
        assert v[2, 3] == pytest.approx(0.01 * f)
