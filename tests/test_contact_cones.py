"""Linearised contact-stability rows C lambda + c >= 0 (seiko_drake.contact_cones)."""
import dataclasses

import numpy as np
import pytest

from seiko_drake.contact_cones import (PLANE_ROW_GROUPS, POINT_ROW_GROUPS, ContactConeParams,
                                       foot_cone_params, hand_cone_params, plane_contact_rows,
                                       point_contact_rows, stacked_contact_rows)
from seiko_drake.errors import ConfigError

MU, X, Y = 0.6, 0.04, 0.03


def _violated_groups(rows, groups, lam):
    m = rows.margins(lam)
    return {name for name, sl in groups if np.any(m[sl] < 0)}


def test_shapes_and_defaults():
    P = plane_contact_rows()
    assert P.C.shape == (18, 6) and P.c.shape == (18,)
    H = point_contact_rows()
    assert H.C.shape == (6, 3) and H.c.shape == (6,)
    assert foot_cone_params() == ContactConeParams(mu=0.6, cop_x=0.04, cop_y=0.03,
                                                   f_min=100.0, f_max=1000.0)
    h = hand_cone_params()
    assert (h.f_min, h.f_max, h.mu) == (10.0, 150.0, 0.6)
    A, lb, ub = P.bounds()
    np.testing.assert_array_equal(lb, -P.c)
    assert np.all(np.isinf(ub))


def test_plane_interior_accepted_and_each_violation_rejected():
    rows = plane_contact_rows(foot_cone_params())
    fz = 400.0
    interior = np.array([1.0, -2.0, 0.5, 20.0, -30.0, fz])
    assert rows.satisfied(interior)
    assert _violated_groups(rows, PLANE_ROW_GROUPS, interior) == set()
    cases = {
        "normal_min": np.array([0, 0, 0, 0, 0, 50.0]),
        "normal_max": np.array([0, 0, 0, 0, 0, 1100.0]),
        "friction_x": np.array([0, 0, 0, 0.61 * fz, 0, fz]),
        "friction_y": np.array([0, 0, 0, 0, -0.61 * fz, fz]),
        "cop_x": np.array([0, 1.01 * X * fz, 0, 0, 0, fz]),     # CoP x = -tau_y/fz = -0.0404
        "cop_y": np.array([-1.01 * Y * fz, 0, 0, 0, 0, fz]),    # CoP y = tau_x/fz = -0.0303
        "yaw_max": np.array([0, 0, 1.01 * MU * (X + Y) * fz, 0, 0, fz]),
        "yaw_min": np.array([0, 0, -1.01 * MU * (X + Y) * fz, 0, 0, fz]),
    }
    for group, lam in cases.items():
        assert not rows.satisfied(lam), group
        assert _violated_groups(rows, PLANE_ROW_GROUPS, lam) == {group}, group


def test_point_interior_accepted_and_each_violation_rejected():
    rows = point_contact_rows(hand_cone_params())
    assert rows.satisfied(np.array([5.0, -5.0, 50.0]))
    cases = {
        "normal_min": np.array([0.0, 0.0, 5.0]),
        "normal_max": np.array([0.0, 0.0, 200.0]),
        "friction_x": np.array([-31.0, 0.0, 50.0]),
        "friction_y": np.array([0.0, 31.0, 50.0]),
    }
    for group, lam in cases.items():
        assert _violated_groups(rows, POINT_ROW_GROUPS, lam) == {group}, group


def test_f_min_override_for_contact_switching():
    lam = np.array([0, 0, 0, 0, 0, 5.0])
    assert not plane_contact_rows(foot_cone_params()).satisfied(lam)
    assert plane_contact_rows(dataclasses.replace(foot_cone_params(), f_min=0.0)).satisfied(lam)
    assert point_contact_rows(hand_cone_params(f_min=0.0)).satisfied(np.array([0, 0, 1.0]))


def test_yaw_rows_equal_caron_formula():
    rows = plane_contact_rows(ContactConeParams(f_min=0.0, f_max=1e9))
    rng = np.random.default_rng(11)
    n_in = 0
    for _ in range(2000):
        fz = rng.uniform(10, 500)
        tx, ty = rng.uniform(-1.2, 1.2, 2) * np.array([Y, X]) * fz
        fx, fy = rng.uniform(-1.0, 1.0, 2) * MU * fz
        tz = rng.uniform(-1.0, 1.0) * MU * (X + Y) * fz
        lam = np.array([tx, ty, tz, fx, fy, fz])
        tz_min = -MU * (X + Y) * fz + abs(Y * fx - MU * tx) + abs(X * fy - MU * ty)
        tz_max = MU * (X + Y) * fz - abs(Y * fx + MU * tx) - abs(X * fy + MU * ty)
        ok = tz_min <= tz <= tz_max
        n_in += ok
        assert bool(np.all(rows.margins(lam)[10:18] >= 0)) == ok
    assert 50 < n_in < 1950   # both outcomes exercised


def test_wrenches_of_corner_forces_satisfy_all_rows():
    """Any wrench made of friction-pyramid forces at the corners of the X x Y box is
    stable (the rows are the contact wrench cone of that rectangle, Caron et al. 2015)."""
    rows = plane_contact_rows(ContactConeParams(f_min=0.0, f_max=1e9))
    rng = np.random.default_rng(12)
    corners = [np.array([sx * X, sy * Y, 0.0]) for sx in (1, -1) for sy in (1, -1)]
    for _ in range(500):
        w = np.zeros(6)
        for c in corners:
            fz = rng.uniform(0, 100) * (rng.uniform() < 0.8)
            f = np.array([*(rng.uniform(-1, 1, 2) * MU * fz), fz])
            w[:3] += np.cross(c, f)
            w[3:] += f
        margins = rows.margins(w)
        assert np.all(margins >= -1e-9 * max(1.0, w[5]))
    # Each row 2..17 is tight for some sum of pyramid-edge forces at the corners (with
    # each corner off or on one of its 4 edges: 5^4 combinations), so no row is slack.
    per_corner = []
    for c in corners:
        opts = [np.zeros(6)]
        for ex in (-1.0, 1.0):
            for ey in (-1.0, 1.0):
                f = np.array([ex * MU, ey * MU, 1.0])
                opts.append(np.r_[np.cross(c, f), f])
        per_corner.append(np.array(opts))
    W = np.zeros((1, 6))
    for opts in per_corner:
        W = (W[:, None, :] + opts[None, :, :]).reshape(-1, 6)
    W = W[W[:, 5] > 0]
    ratio = (W @ rows.C.T + rows.c) / W[:, 5:6]
    assert np.all(ratio >= -1e-12)
    assert np.all(ratio[:, 2:].min(axis=0) < 1e-12), ratio[:, 2:].min(axis=0)


def test_stacked_rows_are_block_diagonal():
    rows = stacked_contact_rows(["plane", "point"], [foot_cone_params(), hand_cone_params()])
    assert rows.C.shape == (24, 9)
    np.testing.assert_array_equal(rows.C[:18, 6:], 0.0)
    np.testing.assert_array_equal(rows.C[18:, :6], 0.0)
    lam = np.r_[0, 0, 0, 0, 0, 400.0, 0, 0, 50.0]
    assert rows.satisfied(lam)
    lam[8] = 200.0
    assert not rows.satisfied(lam)


def test_bad_parameters_raise():
    with pytest.raises(ConfigError, match="mu"):
        ContactConeParams(mu=0.0)
    with pytest.raises(ConfigError, match="f_min"):
        ContactConeParams(f_min=10.0, f_max=5.0)
    with pytest.raises(ConfigError, match="cop_x"):
        ContactConeParams(cop_x=float("nan"))
    with pytest.raises(ConfigError, match="contact_type"):
        stacked_contact_rows(["line"])
    with pytest.raises(ConfigError, match="lambda_"):
        plane_contact_rows().margins(np.zeros(3))
