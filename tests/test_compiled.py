"""The compiled (numba) kernels agree with the numpy formulas they replace."""
import numpy as np
import pytest

from seiko_drake import compiled
from seiko_drake import filters as F
from seiko_drake.model import WholeBodyModel

EFFECTORS = ["left_foot", "right_foot", "left_hand", "right_hand"]


@pytest.fixture(scope="module")
def models():
    return WholeBodyModel(), WholeBodyModel(compiled=False)


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(b).max(), 1e-300)


def test_model_kernels_match_numpy_on_random_configurations(models):
    fast, ref = models
    assert fast.compiled and not ref.compiled
    rng = np.random.default_rng(3)
    layouts = [(EFFECTORS, 18), (["right_hand", "left_foot"], 9), (["left_hand"], 3),
               (["right_foot"], 6)]
    worst = {}
    for _ in range(100):
        q = ref.random_configuration(rng)
        for m in models:
            m.set_configuration(q)
        checks = {
            "g": lambda m: m.gravity_vector(),
            "J_C": lambda m: m.contact_jacobians(),
            "J_W": lambda m: m.frame_jacobians(),
            "A_G": lambda m: m.centroidal_momentum_matrix(),
            "p_WE": lambda m: m.effector_poses()[1],
            "R_WE": lambda m: m.effector_poses()[0],
            "p_WG": lambda m: m.com_position(),
        }
        for contacts, size in layouts:
            lam = rng.normal(size=size) * 200.0
            checks[f"D{len(contacts)}{size}"] = \
                lambda m, c=contacts, lam=lam: m.equilibrium_derivative(c, lam)
        for name, f in checks.items():
            worst[name] = max(worst.get(name, 0.0), _rel(f(fast), f(ref)))
    # measured <= 1e-14 (rounding of reordered sums)
    assert max(worst.values()) < 1e-12, worst


def test_compiled_derivative_matches_autodiff(models):
    """The kernel against the independent Drake AutoDiffXd reference, not only numpy."""
    fast, _ = models
    rng = np.random.default_rng(4)
    q = fast.random_configuration(rng)
    lam = rng.normal(size=18) * 100.0
    D = fast.equilibrium_derivative(EFFECTORS, lam, q=q)
    D_ad = fast.equilibrium_derivative_autodiff(EFFECTORS, lam, q=q)
    assert _rel(D, D_ad) < 1e-10


def _random_rotation(rng, angle):
    w = rng.normal(size=3)
    return F.rotvec_exp(angle * w / np.linalg.norm(w))


def test_command_kernel_matches_reference_chain_tick_by_tick():
    """Random commands, desired poses that jump (anchor outside the ball, pulled back)
    and rest phases: every tick from the same state gives the same state to 1e-12."""
    cp = F.CommandProcessor()
    rng = np.random.default_rng(5)
    X0 = F.pose(_random_rotation(rng, 0.5), [0.3, 0.1, 0.9])
    s = cp.reset(X0)
    worst, rest_ticks = 0.0, 0
    for k in range(6000):   # per 3000 ticks: 600 commanded, 300 jumping X_d, then rest
        phase = k % 3000
        nu = rng.normal(size=6) * (0.8 if phase < 600 else 0.0)
        X_d = X0.copy()
        if phase < 900:
            X_d[:3, :3] = _random_rotation(rng, 0.25) @ X0[:3, :3]
            X_d[:3, 3] += rng.normal(size=3) * 0.03
        new_ref, X_ref = cp.step_reference(s, X_d, nu)
        new, X = cp.step(s, X_d, nu)
        rest_ticks += cp.at_rest(s) and not nu.any()
        worst = max(worst, np.abs(new - new_ref).max(), np.abs(X - X_ref).max())
        s = new_ref
    assert worst < 1e-12
    assert rest_ticks > 10   # the settled shortcut was exercised too


def test_command_kernel_admittance_and_input_checks():
    cp = F.CommandProcessor()
    X0 = F.pose(np.eye(3), [0.2, 0.3, 1.0])
    s = cp.reset(X0)
    nu = np.array([0.1, 0.0, 0.3, 0.05, 0.0, -0.02])
    a, _ = cp.step(s, X0, nu_op=nu, nu_adm=nu)
    b, _ = cp.step_reference(s, X0, nu_op=nu, nu_adm=nu)
    assert np.abs(a - b).max() < 1e-15 or np.allclose(a, b, atol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        cp.step(np.zeros(41), X0)
    with pytest.raises(ValueError, match="4x4"):
        cp.step(s, np.eye(3))


@pytest.mark.parametrize("angle", [0.0, 1e-8, 0.3, 2.0, 3.0, np.pi - 1e-6, np.pi])
def test_kernel_log_exp_match_numpy_including_near_pi(angle):
    rng = np.random.default_rng(int(angle * 1000))
    for _ in range(20):
        w = rng.normal(size=3)
        w *= angle / np.linalg.norm(w)
        R = F.rotvec_exp(w)
        E = np.empty((3, 3))
        compiled._exp(w[0], w[1], w[2], E)
        assert np.abs(E - R).max() < 1e-15
        out = np.empty(3)
        compiled._log(R, out)
        assert np.abs(out - F.rotvec_log(R)).max() < 1e-12


def test_kernel_log_exp_match_se3_on_random_rotations():
    """The numba twins against seiko_drake.se3 (the one implementation of the rule) on
    random rotations of every branch: angles log-uniform in [1e-12, 1e-3] (both sides of
    the 1e-6 thresholds), uniform in [0, pi], and within [1e-9, 0.5] of pi (both sides
    of the symmetric-part switch at cos = -0.9)."""
    from seiko_drake import se3
    rng = np.random.default_rng(21)
    angles = np.concatenate([10.0 ** rng.uniform(-12, -3, 300), rng.uniform(0, np.pi, 300),
                             np.pi - 10.0 ** rng.uniform(-9, np.log10(0.5), 300)])
    E, out = np.empty((3, 3)), np.empty(3)
    worst_exp = worst_log = 0.0
    for angle in angles:
        w = rng.normal(size=3)
        w *= angle / np.linalg.norm(w)
        compiled._exp(w[0], w[1], w[2], E)
        R = se3.so3_exp(w)
        worst_exp = max(worst_exp, np.abs(E - R).max())
        compiled._log(R, out)
        worst_log = max(worst_log, np.abs(out - se3.so3_log(R, zero_below=0.0)).max())
    assert worst_exp < 1e-15
    assert worst_log < 2e-15   # measured 4.4e-16 (the near-pi axis normalisation)


def test_compiled_forward_kinematics_matches_drake(models):
    """The kernel's body poses against Drake's EvalBodyPoseInWorld (random q, joints
    beyond their limits and random base poses included)."""
    fast, ref = models
    assert fast._k_fk
    plant, ctx = ref.plant, ref.plant.CreateDefaultContext()
    rng = np.random.default_rng(6)
    worst = 0.0
    for _ in range(100):
        q = ref.random_configuration(rng)
        q[ref.q_index] += rng.normal(size=ref.n)
        plant.SetPositions(ctx, q)
        X_drake = np.array([plant.EvalBodyPoseInWorld(ctx, b).GetAsMatrix34()
                            for b in ref._mob_bodies])
        X = fast._body_poses(q, fast.plant.CreateDefaultContext())
        worst = max(worst, np.abs(X - X_drake).max() / max(1.0, np.abs(X_drake).max()))
        R, p = fast.effector_poses_at(q)
        R_ref, p_ref = ref.effector_poses_at(q)
        worst = max(worst, np.abs(R - R_ref).max(), np.abs(p - p_ref).max())
    assert worst < 1e-13   # measured 9e-16


def test_command_kernel_nan_state_is_not_at_rest():
    """A NaN in a settled-looking state must not be hidden by the rest shortcut: both
    paths then return a non-finite target (found in review: abs(a - b) > tol is False
    for NaN)."""
    cp = F.CommandProcessor()
    for i in range(24):
        x = cp.reset(np.eye(4))
        x[i] = np.nan
        assert not np.isfinite(cp.step(x, np.eye(4))[1]).all(), i
        assert not np.isfinite(cp.step_reference(x, np.eye(4))[1]).all(), i


def test_kernel_inputs_of_other_layouts_use_the_compiled_version(models):
    """Read-only / strided inputs are normalised, so no new numba version is compiled
    (a compile inside a control tick would take seconds)."""
    fast, _ = models
    cp = F.CommandProcessor(config=F.CommandFilterConfig(max_linear_velocity=1))
    kernels = [compiled.command_step, compiled.derivative]
    before = [len(k.signatures) for k in kernels]
    x = cp.reset(np.eye(4))
    x.flags.writeable = False
    X = np.eye(4)
    X.flags.writeable = False
    cp.step(x, X, np.ones(6))
    lam = np.zeros(36)[::2]
    lam.flags.writeable = False
    fast.equilibrium_derivative(EFFECTORS, lam)
    assert [len(k.signatures) for k in kernels] == before
