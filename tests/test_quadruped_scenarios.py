"""A quadruped: the Unitree Go1 (models/go1.yaml) on four point feet (no plane contact,
no CoP box) and its closed-loop scenarios (diagrams/quadruped/*.yaml; docs/robots.md#go1).

Go1 has no F/T sensor: the acceptance is checked on the simulator's true contact forces
(the station's weld reactions rotated with the true state; evaluation only). The slow
tests run each scenario once (module cache) and assert several outcomes on it; the
payload runs add an unmodelled 1.5 kg on the trunk (station.model_errors)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seiko_drake.layout import EffectorLayout
from seiko_drake.model import WholeBodyModel
from seiko_drake.robot import load_robot_description
from seiko_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FEET = ("front_left_foot", "front_right_foot", "rear_left_foot", "rear_right_foot")
#: The unmodelled payload of item 4 (docs/robots.md#go1-results): 11 % of Go1's mass.
PAYLOAD = ("station: {model_errors: {torso_extra_mass_kg: 1.5, "
           "torso_mass_offset_m: [0.05, 0.0, 0.06]}}")


@pytest.fixture(scope="module")
def go1():
    return load_robot_description("go1")


def test_go1_robot_file(go1):
    """12 joints, the URDF's mass, four point feet (role foot) and a wall contact on the
    front-left ball (role hand); the layout's support is a point foot."""
    lay = EffectorLayout.from_robot(go1)
    assert go1.n == 12
    assert lay.foot_names() == FEET
    assert not lay.is_plane.any()
    assert lay.slot("front_left_wall").role == "hand"
    assert lay.support_name() == "front_left_foot"
    assert go1.point_root("FL_foot_wall_point") == go1.point_root("FL_foot_point") == "FL_foot"
    assert go1.ball_radius("FL_foot_point") == go1.ball_radius("RR_foot_point") == 0.02
    m = WholeBodyModel(go1)
    assert m.total_mass == pytest.approx(13.1005, abs=1e-3)


def test_go1_starts_level_on_its_four_balls(go1):
    """The station's start: trunk level, the four balls' lowest points on the ground;
    the model's world origin at the support ball's centre, base level."""
    from seiko_drake.station import RobotStation, StationConfig
    st = RobotStation(StationConfig(robot_file="go1"))
    ctx = st.plant.CreateDefaultContext()
    assert np.allclose(st.X_WB_default.rotation().matrix(), np.eye(3))
    for e in FEET:
        p = st.plant.GetFrameByName(go1.effector(e).frame).CalcPoseInWorld(ctx).translation()
        assert p[2] - 0.02 == pytest.approx(0.0, abs=1e-9)
    m = WholeBodyModel(go1)
    q = m.default_configuration()
    assert np.allclose(q[0:4], [1, 0, 0, 0])
    m.set_configuration(q)
    assert np.allclose(m.effector_pose("front_left_foot")[1], 0.0, atol=1e-12)
    X_WM = st.model_world_in_scene(m)
    assert np.allclose(X_WM[:3, 3], [0.1881, 0.12675, 0.02], atol=1e-4)


def _static(m, q, contacts):
    from seiko_drake.static_solve import solve_static_equilibrium
    return solve_static_equilibrium(m, q, list(contacts), torque_limit_ratio=None)


def test_estimator_on_point_feet_and_a_shared_ball(go1):
    """Quasi-static joint torques -> the feet's forces: on four feet; and on three feet
    plus the wall contact, where the free front-left foot shares the wall contact's
    ball and must not take part of its force."""
    from seiko_drake.wrench_estimator import JointTorqueWrenchEstimator
    m = WholeBodyModel(go1)
    lay = EffectorLayout.from_robot(go1)
    est = JointTorqueWrenchEstimator(m, lay, [True] * lay.count)
    q = m.default_configuration()
    for contacts in (FEET, FEET[1:] + ("front_left_wall",)):
        sol = _static(m, q, contacts)
        enabled = np.array([e in contacts for e in lay.names])
        lam = est.estimate(q, sol.tau, enabled)
        for e in lay.names:
            want = sol.wrench(m, e) if e in contacts else np.zeros(3)
            assert np.allclose(lam[lay.slot(e).wrench], want, atol=0.05), e
    # The weight is carried: the normal forces (contact frames = world) sum to m g.
    sol = _static(m, q, FEET)
    lam = est.estimate(q, sol.tau, np.array([e in FEET for e in lay.names]))
    assert sum(lam[lay.slot(e).normal] for e in FEET) == pytest.approx(
        m.total_mass * 9.81, rel=1e-3)


def test_read_model_fits_the_enabled_point_feet(go1):
    """Point feet only: the read configuration's enabled feet have the centroid of their
    q_d positions and the best-fit orientation; a moved free leg changes nothing."""
    from seiko_drake.systems.read_model import ReadModel
    m = WholeBodyModel(go1)
    rm = ReadModel(model=m)
    lay = rm.layout
    q_d = m.default_configuration()
    enabled = np.array([e in FEET[:1] + FEET[2:] for e in lay.names])   # FR lifted
    theta = q_d[m.q_index].copy()
    fr = [go1.joint_names.index(j) for j in ("FR_hip_joint", "FR_thigh_joint",
                                              "FR_calf_joint")]
    theta[fr] += [0.2, -0.3, 0.4]
    assert np.allclose(rm.read_configuration(theta, q_d, enabled)[:7], q_d[:7], atol=1e-12)
    rng = np.random.default_rng(0)
    theta = q_d[m.q_index] + rng.normal(scale=0.01, size=m.n)
    q = rm.read_configuration(theta, q_d, enabled)
    _, p_d = m.effector_poses_at(q_d)
    _, p = m.effector_poses_at(q)
    on = np.flatnonzero(enabled)
    assert np.allclose(p[on].mean(axis=0), p_d[on].mean(axis=0), atol=1e-12)
    assert np.max(np.linalg.norm(p[on] - p_d[on], axis=1)) < 0.005


def test_dae_visuals_become_the_urdf_primitives(go1):
    """Go1's visuals are COLLADA (Drake cannot read them): each becomes its link's
    primitive collision shape; no .dae is left in the adapted URDF."""
    from seiko_drake.urdf_adapter import adapted_urdf
    text = adapted_urdf(go1)
    assert ".dae" not in text and "<collision" not in text
    assert text.count("<visual") > 20


def test_views_draw_the_four_feet_and_their_support_polygon():
    """Posture hold 0.3 s, raw F/T views: an arrow up from each ball's lowest point, the
    support polygon through the four balls, the CoM projection inside it."""
    from seiko_drake.station import StationConfig
    from seiko_drake.views import convex_hull_2d
    from test_views import run_standing_views
    _, m = run_standing_views(StationConfig(robot_file="go1"), 0.3)
    for foot in FEET:
        X = m.world_pose(f"/seiko/forces/measured/{foot}")
        # up within 18 deg (measured 10 deg: the held legs' deflection loads friction)
        assert X.rotation().col(2)[2] > 0.95 and abs(X.translation()[2]) < 0.003
    shown = [p.rsplit("/", 1)[0] for p in m.objects if p.startswith("/seiko/support/")
             and m.visible(p.rsplit("/", 1)[0])]
    assert len(set(shown)) == 4                     # the quadrilateral of the four balls
    mid = np.array([m.world_pose(p).translation()[:2] for p in set(shown)])
    assert np.allclose(np.sort(np.abs(mid), axis=0).max(axis=0), [0.188, 0.127], atol=0.003)
    com = m.world_pose("/seiko/com").translation()
    hull = convex_hull_2d(mid)
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        assert (b[0] - a[0]) * (com[1] - a[1]) - (b[1] - a[1]) * (com[0] - a[0]) > 0


# -- closed loop (slow) ----------------------------------------------------------------------
def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "seiko_drake.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=3600)


_RUNS: dict = {}


def _run(name: str, tmp_path_factory, *, no_controller: bool = False,
         payload: bool = False) -> tuple[dict, Path]:
    key = (name, no_controller, payload)
    if key not in _RUNS:
        tag = f"{'ol' if no_controller else 'cl'}{'_payload' if payload else ''}"
        out = tmp_path_factory.mktemp(f"go1_{name}_{tag}") / name
        r = _cli("run", str(ROOT / "diagrams" / "quadruped" / f"{name}.yaml"), "--record",
                 str(out), "--quiet", *(["--no-controller"] if no_controller else []),
                 *(["--set", PAYLOAD] if payload else []), cwd=out.parent)
        assert r.returncode == 0, r.stderr
        m = json.loads((out / "metrics.json").read_text())
        assert m["error"] is None and m["qp_failures"] == 0
        _RUNS[key] = (m, out)
    return _RUNS[key]


def _support_margin(out: Path, t0: float, t1: float) -> float:
    """The smallest distance (m) of the TRUE CoM's ground projection inside the triangle
    of the three support feet (front-right lifted), over [t0, t1]; < 0: outside."""
    from seiko_drake.station import RobotStation, StationConfig
    logs = np.load(out / "logs.npz")
    sc = load_scenario(out / "config.yaml")
    st = RobotStation(StationConfig(robot_file="go1",
                                    model_errors=sc.station.model_errors))
    plant, ctx = st.plant, st.plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(st.robot.effector(e).frame)
              for e in ("front_left_foot", "rear_left_foot", "rear_right_foot")]
    t, x = logs["time"], logs["plant_state"]
    worst = np.inf
    for i in np.flatnonzero((t >= t0) & (t <= t1))[::10]:
        plant.SetPositions(ctx, x[i, :plant.num_positions()])
        c = plant.CalcCenterOfMassPositionInWorld(ctx)[:2]
        tri = [f.CalcPoseInWorld(ctx).translation()[:2] for f in frames]
        for a, b, o in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
            e = tri[b] - tri[a]
            n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
            n = n if n @ (tri[o] - tri[a]) > 0 else -n       # inward normal
            worst = min(worst, float(n @ (c - tri[a])))
    return worst


def _lift_leg_checks(m: dict, out: Path) -> None:
    assert m["fell"] is False
    switched = [(s["effector"], s["enabled"]) for s in m["contact_switches"]]
    assert switched == [("front_right_foot", False), ("front_right_foot", True)]
    # the TRUE load transfer rate of every foot, removal and reload windows
    assert max(m["max_vertical_force_rate_n_per_s_true"].values()) <= 60.0
    logs = dict(np.load(out / "logs.npz"))
    t, p = logs["time"], logs["effector_position"]
    k = EffectorLayout.from_robot(load_robot_description("go1")).index("front_right_foot")
    p_fr = p[:, 3 * k:3 * k + 3]
    lifted = p_fr[(t >= 5.5) & (t <= 10.0), 2] - p_fr[np.searchsorted(t, 1.0), 2]
    assert lifted.min() > 0.04                     # held up (5 cm commanded) for 4.5 s
    back = np.linalg.norm(p_fr[-1] - p_fr[np.searchsorted(t, 1.0)])
    assert back <= 0.01                            # the foot returns within 1 cm
    # the Retargeting kept the CoM over the support triangle while the foot was up
    assert _support_margin(out, 4.0, 11.0) > 0.005


@pytest.mark.slow
def test_go1_lift_leg(tmp_path_factory):
    """Front-right foot off at 20 N/s, lifted 5 cm, held 5 s, put back: no fall, true
    transfer rates <= 60 N/s, the foot back within 1 cm, the true CoM inside the support
    triangle (docs/robots.md#go1-results for the measured values)."""
    _lift_leg_checks(*_run("lift_leg", tmp_path_factory))


@pytest.mark.slow
def test_go1_lift_leg_with_an_unmodelled_payload(tmp_path_factory):
    """The same with 1.5 kg on the trunk that the model does not know."""
    _lift_leg_checks(*_run("lift_leg", tmp_path_factory, payload=True))


@pytest.mark.slow
@pytest.mark.parametrize("payload", [False, True], ids=["model", "payload"])
def test_go1_leg_push(tmp_path_factory, payload):
    """10 N plateau of the front-left foot on the wall: with the Controller <= 3 N RMS
    (estimate and true force), without it at least twice worse (measured, true force:
    0.66 / 9.94 N; with the payload 1.89 / 4.80 N)."""
    cl, _ = _run("leg_push", tmp_path_factory, payload=payload)
    ol, _ = _run("leg_push", tmp_path_factory, no_controller=True, payload=payload)
    assert cl["fell"] is False and ol["fell"] is False
    assert cl["push_effector"] == "front_left_wall"
    assert cl["push_force_target_n"] == pytest.approx(10.0)
    assert cl["push_force_plateau_s"] > 3.0
    assert cl["push_force_rms_error_n"] <= 3.0
    assert cl["push_force_rms_error_true_n"] <= 3.0
    assert ol["push_force_rms_error_true_n"] >= 2.0 * cl["push_force_rms_error_true_n"]

