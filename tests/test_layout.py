"""The effector layout, the contact objects and the state codec."""
import numpy as np
import pytest

from seiko_drake.contact_cones import ContactConeParams
from seiko_drake.contacts import PlaneContact, PointContact, make_contacts
from seiko_drake.errors import ConfigError
from seiko_drake.layout import EffectorLayout, default_layout
from seiko_drake.robot import load_robot_description
from seiko_drake.state import Field, StateCodec


def test_talos_layout_from_its_robot_file():
    lay = default_layout()
    assert lay == EffectorLayout.from_robot(load_robot_description())
    assert lay.names == ("left_foot", "right_foot", "left_hand", "right_hand")
    assert lay.wrench_size == 18 and list(lay.sizes) == [6, 6, 3, 3]
    assert list(lay.offsets) == [0, 6, 12, 15]
    assert list(lay.normal_index) == [5, 11, 14, 17]
    assert list(lay.is_plane) == [True, True, False, False]
    assert lay.plane_names() == ("left_foot", "right_foot")
    assert lay.slot("left_hand").wrench == slice(12, 15)


def test_any_layout_and_its_errors():
    lay = EffectorLayout([("a", "point"), ("b", "plane"), ("c", "point")])
    assert lay.wrench_size == 12 and list(lay.normal_index) == [2, 8, 11]
    np.testing.assert_array_equal(lay.axes([True, False, True]),
                                  [1, 1, 1] + [0] * 6 + [1, 1, 1])
    assert [lay.slot(k).wrench for k in range(3)] == [slice(0, 3), slice(3, 9), slice(9, 12)]
    # the force rows [f_x f_y f_z]: after a plane contact's torque, a point contact's all
    assert [lay.slot(k).force for k in range(3)] == [slice(0, 3), slice(6, 9), slice(9, 12)]
    with pytest.raises(ConfigError, match="known: \\['a', 'b', 'c'\\]"):
        lay.index("d")
    with pytest.raises(ConfigError, match="kind 'line'"):
        EffectorLayout([("a", "line")])
    with pytest.raises(ConfigError, match="duplicate"):
        EffectorLayout([("a", "point"), ("a", "plane")])
    with pytest.raises(ConfigError, match="at least one"):
        EffectorLayout([])


def test_contacts_own_their_rows():
    lay = EffectorLayout([("hand", "point"), ("foot", "plane")])
    contacts = make_contacts(lay, lambda s: ContactConeParams(f_min=0.0, f_max=100.0),
                             nv=10, dt=0.002)
    hand, foot = contacts
    assert isinstance(hand, PointContact) and isinstance(foot, PlaneContact)
    assert (hand.cone_size, foot.cone_size) == (6, 18)
    assert (hand.fixed_size, foot.fixed_size) == (3, 6)
    assert hand.columns == slice(10, 13) and foot.columns == slice(13, 19)
    assert foot.normal_column == 18 and hand.normal == 2
    A, lb = np.zeros((24, 19)), np.zeros(24)
    lam = np.r_[1.0, 2.0, 30.0, np.zeros(5), 400.0]
    row = foot.add_cone_rows(A, lb, hand.add_cone_rows(A, lb, 0, lam, 5.0), lam, 50.0)
    assert row == 24
    assert lb[0] == pytest.approx(-(30.0 - 5.0))    # f_z >= f_min on lambda + dt w
    assert lb[6] == pytest.approx(-(400.0 - 50.0))
    np.testing.assert_allclose(A[6:, 13:19], 0.002 * foot.cone.C)


def test_state_codec_round_trip_with_flags_and_shapes():
    import dataclasses

    @dataclasses.dataclass
    class S:
        x: np.ndarray
        on: np.ndarray
        rows: np.ndarray

    codec = StateCodec(S, [Field("x", 2), Field("on", 3, flag=True),
                           Field("rows", 6, (3, 2))])
    s = S(np.array([1.0, 2.0]), np.array([True, False, True]), np.arange(6.0).reshape(3, 2))
    v = codec.pack(s)
    np.testing.assert_array_equal(v, [1, 2, 1, 0, 1, 0, 1, 2, 3, 4, 5])
    back = codec.unpack(v)
    assert back.on.dtype == bool and list(back.on) == [True, False, True]
    assert back.rows.shape == (3, 2) and back.rows[2, 1] == 5.0
    view = codec.view(v)
    v[0] = 9.0
    assert view.x[0] == 9.0 and back.x[0] == 1.0      # views vs copies
    with pytest.raises(ValueError, match="shape"):
        StateCodec(S, [Field("rows", 5, (3, 2))])
