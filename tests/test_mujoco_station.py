"""The MuJoCo station (seiko_drake.mujoco_station, issue #25): its model against the Drake
plant of the same robot, its ports against RobotStation's, standing and F/T checks in
MuJoCo, and (slow) the wall push and the contact switch in closed loop on MuJoCo."""
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from seiko_drake.diagram import add_posture_hold
from seiko_drake.errors import ConfigError
from seiko_drake.scenario import load_scenario
from seiko_drake.station import RobotStation, StationConfig, make_station

mujoco = pytest.importorskip("mujoco")
from seiko_drake.mujoco_station import MujocoStation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def station():
    return make_station(StationConfig(engine="mujoco"))


@pytest.fixture(scope="module")
def standing(station):
    """1 s of posture hold on MuJoCo: (station, its system, its context)."""
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    add_posture_hold(b, station, st)
    sim = Simulator(b.Build())
    sim.Initialize()
    sim.AdvanceTo(1.0)
    return station, st, sim.get_mutable_context()


def test_engine_selects_the_station(station):
    assert isinstance(station, MujocoStation)
    assert type(make_station(StationConfig())) is RobotStation


def test_bad_engine_and_mujoco_parameters_are_config_errors():
    with pytest.raises(ConfigError, match="station.engine"):
        make_station(StationConfig(engine="bullet"))
    cfg = StationConfig(engine="mujoco")
    cfg.mujoco.solref = [0.0, 1.0]
    with pytest.raises(ConfigError, match="station.mujoco.solref"):
        make_station(cfg)
    cfg = StationConfig(engine="mujoco")
    cfg.mujoco.solimp = [0.9, 2.0]
    with pytest.raises(ConfigError, match="station.mujoco.solimp"):
        make_station(cfg)


def test_scenario_selects_the_engine():
    sc = load_scenario(ROOT / "diagrams" / "stand.yaml",
                       overrides="station: {engine: mujoco, mujoco: {solref: [0.004, 1.0]}}")
    assert sc.station.engine == "mujoco" and sc.station.mujoco.solref == [0.004, 1.0]
    assert load_scenario(ROOT / "diagrams" / "stand.yaml").station.engine == "drake"


def test_grid_trials_take_the_engine():
    """`seiko-drake grid ... --engine mujoco` sets station.engine in every trial."""
    from seiko_drake.grid import load_grid_config
    from seiko_drake.grid_trials import enumerate_trials, trial_scenario
    cfg, base = load_grid_config(ROOT / "diagrams" / "grids" / "grid.yaml", quick=True)
    assert trial_scenario(enumerate_trials(cfg, base)[0]).station.engine == "drake"
    cfg.engine = "mujoco"
    assert {trial_scenario(t).station.engine for t in enumerate_trials(cfg, base)} == {"mujoco"}
    cfg.engine = "bullet"
    with pytest.raises(ConfigError, match="grid config: engine"):
        cfg.validate()


def test_same_ports_as_the_drake_station(station):
    drake = RobotStation(StationConfig())

    def ports(d):
        return ({d.get_input_port(i).get_name(): d.get_input_port(i).size()
                 for i in range(d.num_input_ports())},
                {d.get_output_port(i).get_name() for i in range(d.num_output_ports())})
    assert ports(station.diagram) == ports(drake.diagram)


def test_faults_wrap_the_mujoco_station():
    """Sensor and servo faults sit on the MuJoCo station's ports as on the Drake one's: a
    dropped-out F/T reads zero while the standing feet's read the weight."""
    from seiko_drake.faults import FtDropout, ServoStuck
    st = make_station(StationConfig(engine="mujoco", faults=[
        FtDropout(ft_sensor="left_foot", start_s=0.0), ServoStuck(joint="arm_left_4_joint")]))
    assert st.sensor_faults is not None and st.servo_faults is not None
    b = DiagramBuilder()
    sys_ = b.AddSystem(st.diagram)
    add_posture_hold(b, st, sys_)
    sim = Simulator(b.Build())
    sim.AdvanceTo(0.1)
    ctx = sys_.GetMyContextFromRoot(sim.get_context())
    assert np.all(sys_.GetOutputPort("wrench_left_foot").Eval(ctx) == 0.0)
    assert sys_.GetOutputPort("wrench_right_foot").Eval(ctx)[5] > 300.0


def test_hand_load_attached_during_the_run_reaches_mujoco():
    """A hand load attached at 0.3 s (the grid's unmodelled mass) changes MuJoCo's model:
    at 1 s the feet carry the robot plus the load (1 %), the hand's F/T does not see it
    (it hangs upstream of the sensor, as in the Drake station)."""
    from seiko_drake.station import HandLoad, ModelErrors
    st = make_station(StationConfig(engine="mujoco", model_errors=ModelErrors(
        hand_loads=[HandLoad(effector="right_hand", mass_kg=6.0, time_s=0.3, at="wrist")])))
    b = DiagramBuilder()
    sys_ = b.AddSystem(st.diagram)
    add_posture_hold(b, st, sys_)
    sim = Simulator(b.Build())
    root = sim.get_mutable_context()
    (t_load, body, mass), = st.pending_load_events()
    weight0 = st.plant.CalcTotalMass(st.plant_context(root)) * 9.81
    sim.AdvanceTo(t_load)
    st.attach_load(st.plant_context(root), body, mass)
    sim.AdvanceTo(1.0)
    ctx = sys_.GetMyContextFromRoot(root)
    fz = sum(sys_.GetOutputPort(f"wrench_{e}").Eval(ctx)[5] for e in ("left_foot", "right_foot"))
    assert st.model.body(body.name()).mass[0] == 6.0
    assert fz == pytest.approx(weight0 + 6.0 * 9.81, rel=0.01)
    assert st.plant.CalcTotalMass(st.plant_context(root)) * 9.81 == pytest.approx(
        weight0 + 6.0 * 9.81)
    assert abs(sys_.GetOutputPort("wrench_right_hand").Eval(ctx)[5]) < 1.0


def test_state_map_round_trip_and_kinematics(station):
    """Random Drake states survive Drake -> MuJoCo -> Drake, and MuJoCo's body poses at
    a random configuration are the Drake plant's (same URDF, same frames): 1e-9 m."""
    plant, m = station.plant, station.model
    d = mujoco.MjData(m)
    sm = station.mujoco_plant._map
    rng = np.random.default_rng(0)
    ctx = plant.CreateDefaultContext()
    for _ in range(3):
        q = plant.GetPositions(ctx).copy()
        q[:4] = rng.normal(size=4)
        q[:4] /= np.linalg.norm(q[:4])
        q[4:] += rng.uniform(-0.3, 0.3, size=q.size - 4)
        x = np.concatenate([q, rng.normal(size=plant.num_velocities())])
        sm.drake_to_mujoco(x, d)
        np.testing.assert_allclose(sm.mujoco_to_drake(d.qpos, d.qvel), x, atol=1e-12)
        plant.SetPositionsAndVelocities(ctx, x)
        mujoco.mj_kinematics(m, d)
        for name in ("left_sole_link", "right_hand_frame", "imu_link", "torso_load"):
            X = plant.GetBodyByName(name).EvalPoseInWorld(ctx)
            np.testing.assert_allclose(d.xpos[m.body(name).id], X.translation(), atol=1e-9)
            np.testing.assert_allclose(d.xmat[m.body(name).id].reshape(3, 3),
                                       X.rotation().matrix(), atol=1e-9)


def test_servo_is_the_drake_pd_law_with_its_effort_limit(station):
    """force = K (theta_cmd - theta) + d (rate_cmd - theta_dot), clamped at the effort."""
    m, robot = station.model, station.robot
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    K, D, effort = robot.K, robot.damping, robot.effort
    act = station.mujoco_plant._actuator
    dof = station.mujoco_plant._map.joint_dof
    theta_cmd = np.full(robot.n, 0.001)
    theta_cmd[0] = 1.0                                    # far enough to saturate
    rate_cmd = np.full(robot.n, 0.01)
    d.qvel[dof] = 0.02
    d.ctrl[act] = K * theta_cmd + D * rate_cmd
    mujoco.mj_forward(m, d)
    theta = d.qpos[station.mujoco_plant._map.joint_qpos]
    expected = np.clip(K * (theta_cmd - theta) + D * (rate_cmd - 0.02), -effort, effort)
    np.testing.assert_allclose(d.actuator_force[act], expected, rtol=1e-12, atol=1e-9)
    assert abs(expected[0]) == effort[0]


def test_standing_normal_forces_carry_the_weight(standing):
    """After 1 s of posture hold the soles' F/T normal forces sum to the robot's weight
    (1 %: the residual sway's inertial forces; measured 0.1 N of 886 N) and the base is
    within 5 mm of its start height (measured 1.3 mm lower, the servos' sag under the
    weight: the Drake station's is the same, 1.049255 m against 1.049231 m here)."""
    station, st, root = standing
    ctx = st.GetMyContextFromRoot(root)
    fz = sum(st.GetOutputPort(f"wrench_{e}").Eval(ctx)[5] for e in ("left_foot", "right_foot"))
    weight = station.plant.CalcTotalMass(station.plant_context(root)) * 9.81
    assert fz == pytest.approx(weight, rel=0.01)
    h0 = station.X_WB_default.translation()[2]
    assert abs(station.base_height(station.plant_context(root)) - h0) < 5e-3
    assert np.all(np.isfinite(st.GetOutputPort("joint_torque").Eval(ctx)))


def test_ft_matches_mujoco_contact_forces(standing):
    """Each effector's F/T reading (the force its weld carries, tared) is MuJoCo's contact
    wrench on its contact geom (rotated to the world): both are the same step's forces;
    they differ by the effector link's inertial forces only (1 N, 0.5 N m)."""
    station, st, root = standing
    ctx = st.GetMyContextFromRoot(root)
    contact = st.GetOutputPort("contact_results").Eval(ctx).reshape(-1, 6)
    pctx = station.plant_context(root)
    for k, e in enumerate(station.robot.effector_names):
        w_E = st.GetOutputPort(f"wrench_{e}").Eval(ctx)
        R_WE = station.plant.GetBodyByName(station.robot.effector(e).frame) \
            .EvalPoseInWorld(pctx).rotation().matrix()
        np.testing.assert_allclose(R_WE @ w_E[3:], contact[k, 3:], atol=1.0)
        np.testing.assert_allclose(R_WE @ w_E[:3], contact[k, :3], atol=0.5)
    assert contact[0, 5] > 300 and contact[1, 5] > 300     # the feet carry the robot


def test_cli_runs_a_scenario_on_mujoco_with_its_replay(tmp_path):
    """`seiko-drake run ... --set "station: {engine: mujoco}"`: the run, its metrics and
    the replay (the MuJoCo state drawn through the Drake plant's geometry)."""
    import json
    import subprocess
    import sys
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "seiko_drake.cli", "run",
                        str(ROOT / "diagrams" / "wall_push.yaml"), "--set",
                        "station: {engine: mujoco}", "--duration", "0.3", "--quiet",
                        "--record", str(out)], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["sim_time_s"] == pytest.approx(0.3) and not metrics["fell"]
    assert "engine: mujoco" in (out / "config.yaml").read_text()
    assert (out / "replay.html").stat().st_size > 100_000


# -- closed loop on MuJoCo (slow) ----------------------------------------------------------
def _run(name: str, *overrides: str, duration_s: float) -> dict:
    from seiko_drake.run import run_scenario
    scenario = load_scenario(ROOT / "diagrams" / f"{name}.yaml",
                             overrides=["station: {engine: mujoco}", *overrides])
    return run_scenario(scenario, progress=False, duration_s=duration_s)


#: The wall push to 16 s: the ramp to 75 N ends at ~13.5 s, so 2.5 s of the plateau
#: (the full 30 s run, measured: plateau RMS 0.91 N over 6.7 s with the Controller).
_WALL_PUSH_S = 16.0


@pytest.mark.slow
def test_mujoco_wall_push_tracks_the_plateau_within_3_n():
    m = _run("wall_push", duration_s=_WALL_PUSH_S)
    assert not m["fell"] and m["qp_failures"] == 0
    assert m["push_force_plateau_s"] > 2.0
    assert m["push_force_rms_error_n"] <= 3.0


@pytest.mark.slow
def test_mujoco_wall_push_without_controller_is_at_least_2x_worse():
    """Open loop the plateau error is >= 6 N: twice the 3 N bound the Controller's run
    meets in the test above, so at least 2x its error (two tests: they run in parallel)."""
    m = _run("wall_push", "pipeline: {controller: {enabled: false}}", duration_s=_WALL_PUSH_S)
    assert not m["fell"]
    assert m["push_force_plateau_s"] > 2.0
    assert m["push_force_rms_error_n"] >= 6.0


@pytest.mark.slow
def test_mujoco_contact_switch_transfers_within_60_n_per_s():
    """Fig. 4 on MuJoCo, the whole scenario (removal and re-enable): the measured 0.5 s
    slopes of both feet's normal forces stay within 60 N/s (measured 55.5 / 56.9 N/s;
    Drake: 55 N/s), the right foot leaves and rejoins the contact set and touches down."""
    m = _run("contact_switch", duration_s=36.0)
    assert not m["fell"] and m["qp_failures"] == 0
    switched = [(s["effector"], s["enabled"]) for s in m["contact_switches"]]
    assert switched == [("right_foot", False), ("right_foot", True)]
    rates = m["max_vertical_force_rate_n_per_s"]
    assert rates["left_foot"] <= 60.0 and rates["right_foot"] <= 60.0
    assert m["touchdown_peak_force_n"]["right_foot"] > 20.0
