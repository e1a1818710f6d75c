"""Pure-numpy filters of the SEIKO pipeline (no pydrake systems).

What is here (paper eqs. (8), (13), (14); docs/algorithm.md):

* first-order low-pass on vectors and on rotations (slerp),
  docs/algorithm.md#command-processing step 3;
* the time-optimal bang-bang filter on vectors and on rotations,
  docs/algorithm.md#command-processing step 4;
* the reference ("anchor") integration inside the clamp ball,
  docs/algorithm.md#command-processing step 2;
* :class:`CommandProcessor`, the per-effector chain of eq. (8), and
  :class:`PushForceFilter`, the push-mode normal-force chain of docs/algorithm.md#pushing-mode;
* the complementary wrench filter, eq. (13), and :class:`WrenchDerivative`,
  docs/algorithm.md#wrench-derivative;
* the effector admittance, eq. (14), docs/algorithm.md#admittance.

State design: **pure functions**, ``(state, input) -> new state``. Filter objects
(:class:`CommandProcessor`, :class:`PushForceFilter`, :class:`WrenchDerivative`)
hold parameters only and never mutate themselves; their state is a flat
``np.ndarray`` (``state_size`` entries) created by ``reset``/``initial_state``,
passed to ``step`` and returned anew, so a LeafSystem can keep it as numeric
discrete state. Structured views are given by ``unpack``/``pack``. Rotation
matrices inside flat states are stored row-major (9 entries) and re-orthonormalised
on unpack.

Conventions: spatial vectors are [angular; linear] (twists [ω; v], wrenches
[torque; force]), all in world frame unless stated; poses are 4×4 homogeneous
matrices X = [[R, p], [0, 1]] (``RigidTransform.GetAsMatrix4()``). Rotation
increments are applied by left multiplication R ← exp([δ]×) R
(docs/algorithm.md#coordinates-and-integration).
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from seiko_drake import compiled, se3
from seiko_drake.errors import ConfigError
from seiko_drake.timing import PERIOD_S

#: The pipeline period Δt, the default of the functions below (seiko_drake.timing).
DT: float = PERIOD_S


# --------------------------------------------------------------------------- helpers
def _require(cond: bool, field: str, msg: str, value) -> None:
    if not cond:
        raise ConfigError(f"{field} {msg} (got {value!r})")


def _positive(obj, *names: str) -> None:
    cls = type(obj).__name__
    for name in names:
        value = getattr(obj, name)
        _require(
            isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
            f"{cls}.{name}", "must be a finite number > 0", value)


def _nonnegative(obj, *names: str) -> None:
    cls = type(obj).__name__
    for name in names:
        value = getattr(obj, name)
        _require(
            isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
            f"{cls}.{name}", "must be a finite number >= 0", value)


def skew(w) -> np.ndarray:
    """[w]×, so that skew(w) @ x == cross(w, x)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotvec_exp(w) -> np.ndarray:
    """exp([w]×) (:func:`seiko_drake.se3.so3_exp_unchecked`: Rodrigues, series near 0)."""
    return se3.so3_exp_unchecked(w)


def rotvec_log(R) -> np.ndarray:
    """log(R)^∨, the rotation vector of R (angle in [0, π]), by
    :func:`seiko_drake.se3.so3_log_unchecked` with ``zero_below=0``: below 1e-6 rad the
    first-order value (R − Rᵀ)^∨/2 is returned instead of the reference's zero, so that
    the filters converge all the way."""
    return se3.so3_log_unchecked(np.asarray(R, dtype=float), 0.0)


def orthonormalize(R) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition by SVD)."""
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=float))
    M = U @ Vt
    if np.linalg.det(M) < 0.0:
        U[:, -1] = -U[:, -1]
        M = U @ Vt
    return M


def _renormalize(R) -> np.ndarray:
    """One Newton step of the polar decomposition, R(3I − RᵀR)/2: removes the
    rounding drift of a nearly orthonormal R (quadratic convergence)."""
    return 1.5 * R - 0.5 * R @ (R.T @ R)


def _renormalize_stack(R: np.ndarray) -> np.ndarray:
    """:func:`_renormalize` of a stack (k, 3, 3) of rotations."""
    return 1.5 * R - 0.5 * R @ (R.transpose(0, 2, 1) @ R)


def pose(R, p) -> np.ndarray:
    """4×4 homogeneous matrix from R (3×3) and p (3)."""
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


# --------------------------------------------------------------------------- low-pass
def lowpass_alpha(cutoff_hz: float, dt: float = DT) -> float:
    """α = (1 − ωΔt/2)/(1 + ωΔt/2), ω = 2π f_c (docs/algorithm.md#command-processing,
    step 3).

    At Δt = 0.002 s: 2 Hz → 0.97518, 0.2 Hz → 0.997490, 10 Hz → 0.88177 (reference values).
    """
    h = math.pi * cutoff_hz * dt  # ωΔt/2
    return (1.0 - h) / (1.0 + h)


def lowpass_step(y, x, alpha: float) -> np.ndarray:
    """y ← α y + (1 − α) x (first order, docs/algorithm.md#command-processing step 3).
    Closed form for constant x: y_k = x + α^k (y_0 − x)."""
    return alpha * np.asarray(y, dtype=float) + (1.0 - alpha) * np.asarray(x, dtype=float)


def slerp(R_a, R_b, fraction: float) -> np.ndarray:
    """Geodesic interpolation exp(f·log(R_b R_aᵀ)) R_a (= quaternion slerp, shortest arc)."""
    R_a = np.asarray(R_a, dtype=float)
    return rotvec_exp(fraction * rotvec_log(np.asarray(R_b) @ R_a.T)) @ R_a


def lowpass_rotation_step(R_y, R_x, alpha: float) -> np.ndarray:
    """Rotation low-pass: slerp from R_y toward R_x with fraction 1 − α (command step 3)."""
    return slerp(R_y, R_x, 1.0 - alpha)


# --------------------------------------------------------------------------- bang-bang
def _bangbang_plan(p0: float, v0: float, target: float, v_max: float, a_max: float):
    """Minimum-time plan from (p0, v0) to (target, 0), |v| ≤ v_max, |a| ≤ a_max (scalar):
    (s, D, u0, vc, t1, t2, t3, x1). One implementation, compiled, shared with the
    compiled command chain: :func:`seiko_drake.compiled.bangbang_plan` (the formulas and
    their derivation are documented there)."""
    return compiled.bangbang_plan(float(p0), float(v0), float(target), float(v_max),
                                  float(a_max))


def _bangbang_scalar(p0, v0, target, v_max, a_max, dt):
    """(position, velocity) after dt of :func:`_bangbang_plan`
    (:func:`seiko_drake.compiled.bangbang_scalar`)."""
    return compiled.bangbang_scalar(float(p0), float(v0), float(target), float(v_max),
                                    float(a_max), float(dt))


def bangbang_min_time(pos, vel, target, v_max: float, a_max: float) -> np.ndarray:
    """Duration of the minimum-time trajectory of :func:`bangbang_step` (per component)."""
    pos, vel, target = np.broadcast_arrays(*(np.asarray(a, dtype=float)
                                             for a in (pos, vel, target)))
    out = np.empty(pos.shape)
    for i in np.ndindex(pos.shape):
        _, _, _, _, t1, t2, t3, _ = _bangbang_plan(
            float(pos[i]), float(vel[i]), float(target[i]), v_max, a_max)
        out[i] = t1 + t2 + t3
    return out


def bangbang_step(pos, vel, target, v_max: float, a_max: float, dt: float = DT):
    """Time-optimal bang-bang filter, per component (docs/algorithm.md#command-processing step 4).

    Plans the minimum-time trajectory from (pos, vel) to (target, 0) under
    |v| ≤ v_max, |a| ≤ a_max and returns its (position, velocity) at t = dt.
    Re-planning every tick from the returned state follows the same optimal
    trajectory, so the target is reached at the first tick after the minimum time,
    exactly and at rest. Returns new arrays (pos, vel) of the broadcast shape.
    """
    pos, vel, target = (np.asarray(a, dtype=float) for a in (pos, vel, target))
    if not pos.shape == vel.shape == target.shape:
        pos, vel, target = np.broadcast_arrays(pos, vel, target)
    new_pos, new_vel = _bangbang_lists(pos.ravel().tolist(), vel.ravel().tolist(),
                                       target.ravel().tolist(), v_max, a_max, dt)
    return np.array(new_pos).reshape(pos.shape), np.array(new_vel).reshape(pos.shape)


def _bangbang_lists(pos: list, vel: list, target: list, v_max: float, a_max: float,
                    dt: float) -> tuple[list, list]:
    """:func:`bangbang_step` on lists of Python floats (the scalar plans, no numpy)."""
    out = [_bangbang_scalar(p, v, t, v_max, a_max, dt) for p, v, t in zip(pos, vel, target)]
    return [x for x, _ in out], [u for _, u in out]


def bangbang_rotation_step(R_state, omega, R_in, w_max: float, dw_max: float,
                           dt: float = DT):
    """Rotation bang-bang (command processing, step 4): the scalar filter runs on each component of
    Δ* = log(R_in R_stateᵀ) starting from 0 with velocity ω; then
    R_state ← exp(Δ) R_state. Returns (R_state, ω) new."""
    R_state = np.asarray(R_state, dtype=float)
    target = rotvec_log(np.asarray(R_in) @ R_state.T).tolist()
    omega = np.asarray(omega, dtype=float).ravel().tolist()
    delta, omega_new = _bangbang_lists([0.0, 0.0, 0.0], omega, target, w_max, dw_max, dt)
    return rotvec_exp(delta) @ R_state, np.array(omega_new)


# --------------------------------------------------------------------------- anchor
def _ball_step(e, delta, radius):
    """Signed step length along delta/|delta| for the clamp ball of the command processing, step 2.

    e = anchor − centre. Intersect e + s·u with |·| = radius; step = min(|δ|, s_far).
    Returns None when there is nothing to do (δ = 0 or no intersection)."""
    step, u = _ball_step_lists(np.asarray(e, dtype=float).tolist(),
                               np.asarray(delta, dtype=float).tolist(), radius)
    return (None, None) if step is None else (step, np.array(u))


def _ball_step_lists(e: list, delta: list, radius: float):
    """:func:`_ball_step` on 3-lists of Python floats (u returned as a list): the
    filters run it every tick, where numpy's per-call overhead would dominate."""
    dx, dy, dz = delta
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n <= 0.0:
        return None, None
    ux, uy, uz = dx / n, dy / n, dz / n
    ex, ey, ez = e
    b = ux * ex + uy * ey + uz * ez
    disc = b * b - ((ex * ex + ey * ey + ez * ez) - radius * radius)
    if disc < 0.0:
        return None, None  # line misses the sphere: no move
    s_far = -b + math.sqrt(disc)
    return min(n, s_far), [ux, uy, uz]


def anchor_step_position(p_anchor, p_center, delta, radius: float) -> np.ndarray:
    """Anchor position update with the clamp ball (docs/algorithm.md#command-processing step 2).

    Moves by δ = Δt·v, clipped to the far intersection of the line with the sphere of
    ``radius`` around the current desired position: a move that would leave the ball
    stops on it; an anchor outside and moving away is pulled back onto the sphere;
    no intersection → no move.
    """
    return np.array(_anchor_step_position_lists(
        np.asarray(p_anchor, dtype=float).tolist(), np.asarray(p_center, dtype=float).tolist(),
        np.asarray(delta, dtype=float).tolist(), radius))


def _anchor_step_position_lists(p_anchor: list, p_center: list, delta: list,
                                radius: float) -> list:
    """:func:`anchor_step_position` on 3-lists of Python floats."""
    step, u = _ball_step_lists([a - c for a, c in zip(p_anchor, p_center)], delta, radius)
    if step is None:
        return list(p_anchor)
    return [a + step * ui for a, ui in zip(p_anchor, u)]


def anchor_step_rotation(R_anchor, R_center, delta, radius: float) -> np.ndarray:
    """Anchor orientation update with the clamp ball (command processing, step 2).

    The distance is ‖log(R_anchor R_dᵀ)‖; the line–sphere rule of
    :func:`anchor_step_position` is applied to e = log(R_anchor R_dᵀ) and the step is
    applied by left multiplication R ← exp(step·û) R. Since exp(a)exp(e) ≠ exp(a+e)
    beyond first order, an anchor that started inside the ball and would end slightly
    outside is put back on the sphere (same direction), so it never leaves the ball.
    """
    R_anchor = np.asarray(R_anchor, dtype=float)
    R_center = np.asarray(R_center, dtype=float)
    e = rotvec_log(R_anchor @ R_center.T)
    step, u = _ball_step(e, delta, radius)
    if step is None:
        return R_anchor.copy()
    R_new = rotvec_exp(step * u) @ R_anchor
    if math.sqrt(float(e @ e)) <= radius:
        e_new = rotvec_log(R_new @ R_center.T)
        n_new = math.sqrt(float(e_new @ e_new))
        if n_new > radius:
            R_new = rotvec_exp(e_new * (radius / n_new)) @ R_center
    return R_new


# --------------------------------------------------------------------------- eq. (8)
@dataclasses.dataclass
class CommandFilterConfig:
    """Limits of the free-effector command filters of paper eq. (8)
    (docs/algorithm.md#commandfilterconfig). :meth:`validate` checks it for a period."""

    max_linear_velocity: float = 0.2        # m/s, bang-bang (docs/algorithm.md#commandfilterconfig)
    max_linear_acceleration: float = 2.0    # m/s²
    max_angular_velocity: float = 1.0       # rad/s
    max_angular_acceleration: float = 3.0   # rad/s²
    lowpass_cutoff_hz: float = 2.0          # α = 0.97518 at 500 Hz
    anchor_radius_position: float = 0.03    # m, ball about the current desired pose X^d
    anchor_radius_rotation: float = 0.2     # rad

    def validate(self, dt: float = PERIOD_S) -> None:
        """Raises ConfigError naming the first bad field (for the pipeline period dt)."""
        _positive(self, "max_linear_velocity", "max_linear_acceleration",
                  "max_angular_velocity", "max_angular_acceleration",
                  "lowpass_cutoff_hz", "anchor_radius_position", "anchor_radius_rotation")
        _require(self.anchor_radius_rotation < math.pi,
                 "CommandFilterConfig.anchor_radius_rotation", "must be < π",
                 self.anchor_radius_rotation)
        _require(math.pi * self.lowpass_cutoff_hz * dt < 1.0,
                 "CommandFilterConfig.lowpass_cutoff_hz", f"must be < 1/(π dt), dt = {dt}",
                 self.lowpass_cutoff_hz)


class CommandState(NamedTuple):
    """Structured view of a :class:`CommandProcessor` state (42 entries, this order)."""

    anchor_p: np.ndarray     # 3
    anchor_R: np.ndarray     # 3×3 (9, row-major)
    lowpass_p: np.ndarray    # 3
    lowpass_R: np.ndarray    # 3×3
    bangbang_p: np.ndarray   # 3, the output position
    bangbang_v: np.ndarray   # 3
    bangbang_R: np.ndarray   # 3×3, the output orientation
    bangbang_w: np.ndarray   # 3, rates of the log components


#: Entries of the three rotations in a CommandProcessor state (see CommandState).
_COMMAND_ROTATIONS = np.r_[3:12, 15:24, 30:39]


class CommandProcessor:
    """Per-effector command chain of paper eq. (8) (docs/algorithm.md#command-processing).

    Each tick for a free effector: ν = ν_op + ν_adm ([ω; v], world) → anchor
    integration in the clamp ball about X^d (step 2) → 2 Hz low-pass (step 4) →
    bang-bang (step 5) → X_target. The VR clutch offset (step 3) is identity
    (velocity-only devices). For enabled contacts call :meth:`reset` with the stored
    target every tick instead of :meth:`step` (commands are ignored in contact).

    Pure: ``state`` is a flat array of :attr:`state_size`; see :class:`CommandState`.
    """

    state_size = 42

    def __init__(self, *, config: CommandFilterConfig | None = None, dt: float = PERIOD_S):
        config = CommandFilterConfig() if config is None else config
        if not isinstance(config, CommandFilterConfig):
            raise ConfigError(f"config must be a CommandFilterConfig (got {type(config).__name__})")
        _require(math.isfinite(dt) and dt > 0, "CommandProcessor dt", "must be > 0", dt)
        config.validate(dt)
        self.config = config
        self.dt = float(dt)
        self.alpha = lowpass_alpha(config.lowpass_cutoff_hz, dt)
        # Python floats (an int field would make numba compile another version).
        self._kernel_params = tuple(float(v) for v in (
            dt, self.alpha, config.anchor_radius_position,
            config.anchor_radius_rotation, config.max_linear_velocity,
            config.max_linear_acceleration, config.max_angular_velocity,
            config.max_angular_acceleration))
        compiled.warm_up()

    # state packing
    @staticmethod
    def pack(s: CommandState) -> np.ndarray:
        out = np.empty(CommandProcessor.state_size)
        out[0:3], out[12:15], out[24:27], out[27:30], out[39:42] = (
            s.anchor_p, s.lowpass_p, s.bangbang_p, s.bangbang_v, s.bangbang_w)
        out[3:12] = np.ravel(s.anchor_R)
        out[15:24] = np.ravel(s.lowpass_R)
        out[30:39] = np.ravel(s.bangbang_R)
        return out

    @staticmethod
    def unpack(state) -> CommandState:
        x = np.asarray(state, dtype=float)
        if x.shape != (CommandProcessor.state_size,):
            raise ValueError(f"CommandProcessor state must have shape (42,), got {x.shape}")
        # The three rotations (anchor, low-pass, bang-bang) renormalised in one batch.
        R = _renormalize_stack(x[_COMMAND_ROTATIONS].reshape(3, 3, 3))
        return CommandState(x[0:3].copy(), R[0], x[12:15].copy(), R[1],
                            x[24:27].copy(), x[27:30].copy(), R[2], x[39:42].copy())

    def reset(self, X) -> np.ndarray:
        """State with anchor, low-pass and bang-bang at pose X, zero velocities."""
        X = np.asarray(X, dtype=float)
        out = np.zeros(self.state_size)    # velocities bangbang_v, bangbang_w = 0
        out[0:3] = out[12:15] = out[24:27] = X[:3, 3]
        out[3:12] = out[15:24] = out[30:39] = X[:3, :3].ravel()
        return out

    #: Anchor, low-pass and bang-bang within this of each other (m, and rotation-matrix
    #: entries) with zero bang-bang velocities = settled (:meth:`at_rest`).
    rest_tolerance = 1e-12

    @classmethod
    def at_rest(cls, state) -> bool:
        """The chain is settled: zero bang-bang velocities, anchor = low-pass = bang-bang
        (to :attr:`rest_tolerance`); with no command its output then stays the same."""
        x = state
        if x[27:30].any() or x[39:42].any():
            return False
        tol = cls.rest_tolerance
        return bool(np.abs(x[12:24] - x[0:12]).max() <= tol
                    and np.abs(x[24:27] - x[12:15]).max() <= tol
                    and np.abs(x[30:39] - x[15:24]).max() <= tol)

    @staticmethod
    def target(state) -> np.ndarray:
        """X_target (4×4) held in a state."""
        s = CommandProcessor.unpack(state)
        return pose(s.bangbang_R, s.bangbang_p)

    def step(self, state, X_desired, nu_op=None, nu_adm=None):
        """One tick; returns (new state, X_target 4×4).

        X_desired: current desired pose of the effector in the goal model (ball centre).
        nu_op, nu_adm: operator and admittance twists [ω; v] in world (None = 0).

        Runs the compiled kernel :func:`seiko_drake.compiled.command_step` (~5 us
        instead of ~60 us); :meth:`step_reference` is the same chain written with the
        public numpy functions of this module, and the two agree to rounding
        (tests/test_compiled.py).
        """
        x, X_desired, nu = self._step_inputs(state, X_desired, nu_op, nu_adm)
        return compiled.command_step(x, X_desired, nu, *self._kernel_params,
                                     self.rest_tolerance)

    def _step_inputs(self, state, X_desired, nu_op, nu_adm):
        nu = np.zeros(6)
        if nu_op is not None:
            nu = nu + np.asarray(nu_op, dtype=float)
        if nu_adm is not None:
            nu = nu + np.asarray(nu_adm, dtype=float)
        # Contiguous, writeable float64 (what the kernel was compiled for; a read-only
        # array, e.g. a Drake state vector, is copied instead of compiling anew).
        x = np.require(state, dtype=float, requirements=["C", "W"])
        if x.shape != (self.state_size,):
            raise ValueError(f"CommandProcessor state must have shape (42,), got {x.shape}")
        X_desired = np.require(X_desired, dtype=float, requirements=["C", "W"])
        if X_desired.shape != (4, 4) or nu.shape != (6,):
            raise ValueError(f"CommandProcessor.step: X_desired must be 4x4 and the twists "
                             f"6-vectors (got {X_desired.shape}, {nu.shape})")
        return x, X_desired, nu

    def step_reference(self, state, X_desired, nu_op=None, nu_adm=None):
        """:meth:`step` written with this module's public numpy functions (the readable
        definition of the chain and the test reference of the compiled kernel)."""
        c, alpha = self.config, self.alpha
        x, X_desired, nu = self._step_inputs(state, X_desired, nu_op, nu_adm)
        if not nu.any() and self.at_rest(x):
            # No command and the chain settled: the anchor does not move without a
            # velocity (step 2), and a low-pass and a bang-bang at their input stay there.
            return x.copy(), self.target(x)
        s = self.unpack(x)
        R_d, p_d = X_desired[:3, :3], X_desired[:3, 3]
        # The position chain runs on Python floats (the same operations as the public
        # numpy functions named in the comments, without numpy's per-call overhead).
        # step 2: anchor (anchor_step_position, anchor_step_rotation)
        a_p = _anchor_step_position_lists(s.anchor_p.tolist(), p_d.tolist(),
                                          (self.dt * nu[3:]).tolist(), c.anchor_radius_position)
        a_R = anchor_step_rotation(s.anchor_R, R_d, self.dt * nu[:3], c.anchor_radius_rotation)
        # step 4: low-pass (lowpass_step, lowpass_rotation_step)
        l_p = [alpha * y + (1.0 - alpha) * x for y, x in zip(s.lowpass_p.tolist(), a_p)]
        l_R = lowpass_rotation_step(s.lowpass_R, a_R, alpha)
        # step 5: bang-bang (bangbang_step, bangbang_rotation_step)
        b_p, b_v = _bangbang_lists(s.bangbang_p.tolist(), s.bangbang_v.tolist(), l_p,
                                   c.max_linear_velocity, c.max_linear_acceleration, self.dt)
        b_R, b_w = bangbang_rotation_step(s.bangbang_R, s.bangbang_w, l_R,
                                          c.max_angular_velocity,
                                          c.max_angular_acceleration, self.dt)
        new = self.pack(CommandState(a_p, a_R, l_p, l_R, b_p, b_v, b_R, b_w))
        return new, pose(b_R, b_p)


# --------------------------------------------------------------------------- push force
@dataclasses.dataclass
class PushForceConfig:
    """Push-mode normal-force command filter — docs/algorithm.md#pushforceconfig."""

    clamp: float = 5.0           # N, about the current normal force
    cutoff_hz: float = 2.0       # low-pass
    max_rate: float = 10.0       # N/s, bang-bang velocity limit
    max_rate_change: float = 100.0  # N/s², bang-bang acceleration limit

    def validate(self, dt: float = PERIOD_S) -> None:
        """Raises ConfigError naming the first bad field (for the pipeline period dt)."""
        _positive(self, "clamp", "cutoff_hz", "max_rate", "max_rate_change")
        _require(math.pi * self.cutoff_hz * dt < 1.0, "PushForceConfig.cutoff_hz",
                 f"must be < 1/(π dt), dt = {dt}", self.cutoff_hz)


class PushForceFilter:
    """Scalar push-force chain of docs/algorithm.md#pushing-mode.

    λ_cmd ← clip(λ_cmd + Δt·λ̇_op, λ_n − 5, λ_n + 5) (λ_n = current normal force),
    then 2 Hz low-pass, then bang-bang (10 N/s, 100 N/s²); the output is the
    bang-bang position. State = [λ_cmd, low-pass, bang-bang position, bang-bang rate].
    """

    state_size = 4

    def __init__(self, *, config: PushForceConfig | None = None, dt: float = PERIOD_S):
        config = PushForceConfig() if config is None else config
        if not isinstance(config, PushForceConfig):
            raise ConfigError(f"config must be a PushForceConfig (got {type(config).__name__})")
        config.validate(dt)
        self.config = config
        self.dt = float(dt)
        self.alpha = lowpass_alpha(config.cutoff_hz, dt)

    def reset(self, normal_force: float) -> np.ndarray:
        """State at push activation: everything at the current normal force, rate 0."""
        f = float(normal_force)
        return np.array([f, f, f, 0.0])

    def step(self, state, rate_op: float, normal_force: float):
        """One tick; returns (new state, filtered normal-force target)."""
        c = self.config
        cmd, lp, bp, bv = (float(v) for v in state)
        cmd = min(max(cmd + self.dt * float(rate_op), normal_force - c.clamp),
                  normal_force + c.clamp)
        lp = self.alpha * lp + (1.0 - self.alpha) * cmd
        bp, bv = bangbang_step(bp, bv, lp, c.max_rate, c.max_rate_change, self.dt)
        new = np.array([cmd, lp, float(bp), float(bv)])
        return new, new[2]


# --------------------------------------------------------------------------- wrench estimation
@dataclasses.dataclass
class WrenchFilterConfig:
    """Measured-wrench estimation — docs/algorithm.md#wrenchfilterconfig."""

    complementary_cutoff_hz: float = 0.2   # eq. (13): α = 0.997490 at 500 Hz
    derivative_window: float = 0.05        # s, finite-difference horizon τ
    derivative_buffer_size: int = 100      # ring-buffer samples
    # Low-pass of lambda_dot_read: 2 Hz (α = 0.97518), the reference's 10 Hz gave the Kd
    # term too little lag to damp (docs/decisions.md#wrench-derivative-low-pass).
    derivative_cutoff_hz: float = 2.0

    def validate(self, dt: float = PERIOD_S) -> None:
        """Raises ConfigError naming the first bad field (for the pipeline period dt)."""
        _positive(self, "complementary_cutoff_hz", "derivative_window",
                  "derivative_cutoff_hz")
        for f in ("complementary_cutoff_hz", "derivative_cutoff_hz"):
            _require(math.pi * getattr(self, f) * dt < 1.0, f"WrenchFilterConfig.{f}",
                     f"must be < 1/(π dt), dt = {dt}", getattr(self, f))
        n = self.derivative_buffer_size
        _require(isinstance(n, int) and not isinstance(n, bool),
                 "WrenchFilterConfig.derivative_buffer_size", "must be an int", n)
        lag = derivative_lag(self.derivative_window, dt)
        _require(n > lag, "WrenchFilterConfig.derivative_buffer_size",
                 f"must exceed derivative_window/dt = {lag} samples", n)


def derivative_lag(window: float, dt: float) -> int:
    """Number of ticks L so that the sample L ticks old is the newest one at least
    ``window`` old: L = ceil(window/dt) (25 at 0.05 s / 0.002 s), tolerant to rounding."""
    return max(1, int(math.ceil(window / dt - 1e-9)))


def complementary_step(lam_tilde, lam_read, w_prev, active, alpha: float,
                       dt: float = DT) -> np.ndarray:
    """Complementary filter, paper eq. (13), docs/algorithm.md#complementary-filter.

    λ̃ ← α(λ̃ + Δt·w_prev) + (1 − α) λ_read where ``active`` (contact enabled and
    controller integrating), else λ̃ = λ_read. ``active`` broadcasts per component.
    Constant λ_read, w_prev = 0: λ̃_k = λ_read + α^k (λ̃_0 − λ_read).
    """
    lam_read = np.asarray(lam_read, dtype=float)
    filt = alpha * (np.asarray(lam_tilde, dtype=float) + dt * np.asarray(w_prev, dtype=float)) \
        + (1.0 - alpha) * lam_read
    return np.where(np.asarray(active, dtype=bool), filt, lam_read)


class WrenchDerivative:
    """Measured-wrench derivative (docs/algorithm.md#wrench-derivative), for ``size`` components.

    raw = (λ(t) − λ(t−τ))/τ, with t−τ the newest sample at least ``window`` old
    (L = 25 ticks), or the oldest one available right after a reset (τ = 0 → 0);
    then a first-order low-pass (``derivative_cutoff_hz``). Samples are equally spaced
    by dt (the forced Δt), so ages are counted in ticks. State (flat) = [rate (size),
    head, count, ring buffer (buffer_size × size)]; all zeros = freshly reset.
    """

    def __init__(self, size: int, *, config: WrenchFilterConfig | None = None,
                 dt: float = PERIOD_S):
        config = WrenchFilterConfig() if config is None else config
        if not isinstance(config, WrenchFilterConfig):
            raise ConfigError(f"config must be a WrenchFilterConfig (got {type(config).__name__})")
        config.validate(dt)
        self.size = int(size)
        self.config = config
        self.dt = float(dt)
        self.buffer_size = config.derivative_buffer_size
        self.lag = derivative_lag(config.derivative_window, dt)
        self.alpha = lowpass_alpha(config.derivative_cutoff_hz, dt)
        self.state_size = self.size * (1 + self.buffer_size) + 2

    def initial_state(self) -> np.ndarray:
        """Empty buffer, zero rate (the reset state)."""
        return np.zeros(self.state_size)

    def _split(self, state):
        m = self.size
        x = np.asarray(state, dtype=float)
        return x[:m], int(x[m]), int(x[m + 1]), x[m + 2:].reshape(self.buffer_size, m)

    @staticmethod
    def _raw(head, count, buf, lag, dt):
        if count < 2:
            return np.zeros(buf.shape[1])
        k = min(lag, count - 1)
        newest = buf[head]
        old = buf[(head - k) % buf.shape[0]]
        return (newest - old) / (k * dt)

    def raw_rate(self, state) -> np.ndarray:
        """Finite difference before the low-pass, for the samples held in ``state``."""
        _, head, count, buf = self._split(state)
        return self._raw(head, count, buf, self.lag, self.dt)

    def rate(self, state) -> np.ndarray:
        """Filtered derivative λ̇_read held in ``state``."""
        return np.array(np.asarray(state, dtype=float)[:self.size])

    def step(self, state, lam_read):
        """Push one sample; returns (new state, filtered rate)."""
        rate, head, count, buf = self._split(state)
        buf = buf.copy()
        head = (head + 1) % self.buffer_size if count > 0 else 0
        buf[head] = np.asarray(lam_read, dtype=float)
        count = min(count + 1, self.buffer_size)
        raw = self._raw(head, count, buf, self.lag, self.dt)
        rate = self.alpha * rate + (1.0 - self.alpha) * raw
        new = np.concatenate([rate, [float(head), float(count)], buf.ravel()])
        return new, rate.copy()


# --------------------------------------------------------------------------- eq. (14)
@dataclasses.dataclass
class AdmittanceChannel:
    """One channel of eq. (14): deadband on the norm, gain, clamp on the output norm."""

    deadband: float = 0.0
    gain: float = 0.0
    max_norm: float = 1.0

    def validate(self) -> None:
        """Raises ConfigError naming the first bad field."""
        _nonnegative(self, "deadband", "gain")
        _positive(self, "max_norm")


@dataclasses.dataclass
class AdmittanceConfig:
    """Effector admittance gains — paper eq. (14), docs/algorithm.md#admittanceconfig."""

    hand_force: AdmittanceChannel = dataclasses.field(       # N, m/(N·s), m/s
        default_factory=lambda: AdmittanceChannel(10.0, 0.003, 0.1))
    foot_force: AdmittanceChannel = dataclasses.field(       # N, m/(N·s), m/s
        default_factory=lambda: AdmittanceChannel(50.0, 0.0005, 0.01))
    foot_torque: AdmittanceChannel = dataclasses.field(      # N·m, rad/(N·m·s), rad/s
        default_factory=lambda: AdmittanceChannel(3.0, 0.05, 0.1))

    def validate(self) -> None:
        """Raises ConfigError naming the first bad field."""
        for f in ("hand_force", "foot_force", "foot_torque"):
            v = getattr(self, f)
            _require(isinstance(v, AdmittanceChannel), f"AdmittanceConfig.{f}",
                     "must be an AdmittanceChannel", v)
            try:
                v.validate()
            except ConfigError as e:
                raise ConfigError(f"AdmittanceConfig.{f}: {e}") from e


def deadband_gain_clamp(x, channel: AdmittanceChannel) -> np.ndarray:
    """Eq. (14) on one vector: g·(‖x‖ − d)·x̂ if ‖x‖ > d else 0, norm clamped to max."""
    x = np.asarray(x, dtype=float)
    n = float(np.linalg.norm(x))
    if n <= channel.deadband:
        return np.zeros_like(x)
    out = (channel.gain * (n - channel.deadband) / n) * x
    m = float(np.linalg.norm(out))
    if m > channel.max_norm:
        out *= channel.max_norm / m
    return out


def admittance_velocity(wrench_W, config: AdmittanceConfig | None = None) -> np.ndarray:
    """Admittance twist [ω; v] (6, world) of a free effector, paper eq. (14),
    docs/algorithm.md#admittance.

    ``wrench_W``: wrench applied by the environment on the robot, in world frame —
    [torque; force] (6) for a foot (both channels), force (3) for a hand (force
    only, ω = 0). The velocity is along that wrench, so the effector yields.
    """
    config = AdmittanceConfig() if config is None else config
    w = np.asarray(wrench_W, dtype=float)
    out = np.zeros(6)
    if w.shape == (6,):
        out[:3] = deadband_gain_clamp(w[:3], config.foot_torque)
        out[3:] = deadband_gain_clamp(w[3:], config.foot_force)
    elif w.shape == (3,):
        out[3:] = deadband_gain_clamp(w, config.hand_force)
    else:
        raise ValueError(f"wrench_W must have 6 (foot) or 3 (hand) entries, got {w.shape}")
    return out
