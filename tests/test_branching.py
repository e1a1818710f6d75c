"""Branching from a checkpoint (seiko_drake.branching): a fault campaign's trial run as a
branch of the shared prefix is the same run as the trial simulated from t = 0."""
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from seiko_drake.diagram import add_posture_hold
from seiko_drake.branching import BRANCH_LEAD_S, _load_warm, _save_warm
from seiko_drake.fault_campaign import (
    FaultGroup, FaultTarget, FaultTrial, run_fault_group, run_fault_trial,
)
from seiko_drake.faults import FtBias, ServoStuck, arm_faults
from seiko_drake.qp.diagnostics import kDiagnosticsNames
from seiko_drake.station import RobotStation, StationConfig

ROOT = Path(__file__).resolve().parents[1]
ONSET_S, AFTER_S = 1.0, 0.3
# The wall push's feet: a sensor fault (F/T bias) and a servo fault (stuck knee), during
# the Retargeting's start-up ramp (the shortest prefix with the whole pipeline running).
SPEC = FaultTarget(str(ROOT / "diagrams" / "wall_push.yaml"), ft_sensor="left_foot",
                   joint="leg_left_4_joint", onsets_s=(ONSET_S,))
TRIALS = tuple(FaultTrial(kind, SPEC, ONSET_S, seed=3, out="", after_s=AFTER_S)
               for kind in ("FtBias", "ServoStuck"))
# Wall-clock entries of the QP diagnostics (the only logged values a rerun changes).
_WALL_CLOCK = [kDiagnosticsNames.index(n) for n in ("solve_time", "max_solve_time")]


def _station_diagram(*faults):
    station = RobotStation(StationConfig(faults=list(faults)))
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    add_posture_hold(builder, station, st)
    return station, st, builder.Build()


def test_a_disarmed_fault_passes_the_reading_through_and_an_armed_one_acts():
    bias = FtBias(ft_sensor="left_foot", start_s=0.0, force=[0, 0, 30.0])
    stuck = ServoStuck(joint="leg_left_4_joint", start_s=0.0)
    station, st, diagram = _station_diagram(bias, stuck)
    root = diagram.CreateDefaultContext()
    sctx, stctx = station.sensors.GetMyContextFromRoot(root), st.GetMyContextFromRoot(root)
    raw = np.array(station.sensors.GetOutputPort("wrench_left_foot").Eval(sctx))
    read = st.GetOutputPort("wrench_left_foot")
    assert np.array_equal(read.Eval(stctx), raw + [0, 0, 0, 0, 0, 30.0])   # default: armed
    arm_faults([station.sensor_faults, station.servo_faults], root, [False, True])
    assert np.array_equal(read.Eval(stctx), raw)
    arm_faults([station.sensor_faults, station.servo_faults], root, [True, False])
    assert np.array_equal(read.Eval(stctx), raw + [0, 0, 0, 0, 0, 30.0])


def test_warm_starts_are_copied_not_shared():
    class Strategy:
        def __init__(self):
            self._lam, self._x_prev, self.name = np.ones(3), None, "daqp"
    s = Strategy()
    saved = _save_warm([s])
    s._lam[:] = 7.0
    s._x_prev = np.zeros(2)
    _load_warm([s], saved)
    assert np.array_equal(s._lam, np.ones(3)) and s._x_prev is None and s.name == "daqp"


@pytest.fixture(scope="module")
def branched_and_direct():
    """(rows, logs) of the two trials run as branches of one prefix, and run from 0."""
    branched, direct = {}, {}
    rows_b = run_fault_group(FaultGroup(SPEC, 3, TRIALS), keep=branched)
    rows_d = [run_fault_trial(t, keep=direct) for t in TRIALS]
    return rows_b, branched, rows_d, direct


@pytest.mark.slow
def test_a_branch_is_the_trial_run_from_zero(branched_and_direct):
    rows_b, branched, rows_d, direct = branched_and_direct
    for rb, rd in zip(rows_b, rows_d):
        # Every column but the wall time: the digest, outcome, events, checks.
        assert {k: v for k, v in rb.items() if k != "wall_s"} == \
            {k: v for k, v in rd.items() if k != "wall_s"}
    for trial in TRIALS:
        b, d = branched[trial.key], direct[trial.key]
        assert set(b) == set(d)
        t = d["time"]
        assert t[-1] == pytest.approx(ONSET_S + AFTER_S) and np.sum(t >= ONSET_S) == 31
        for name in d:
            x, y = b[name], d[name]
            if name.endswith("_diagnostics"):   # (both start with kDiagnosticsNames)
                cols = [c for c in range(x.shape[1]) if c not in _WALL_CLOCK]
                x, y = x[:, cols], y[:, cols]
            assert x.shape == y.shape and np.array_equal(x, y, equal_nan=True), name


@pytest.mark.slow
def test_each_branch_has_its_own_fault_only(branched_and_direct):
    _, branched, _, _ = branched_and_direct
    bias, stuck = (branched[t.key] for t in TRIALS)
    t = bias["time"]
    before, at = t < ONSET_S - BRANCH_LEAD_S, np.flatnonzero(t >= ONSET_S)[0]
    # The same prefix; at the onset's sample only the F/T reading differs (the bias).
    for name in bias:
        assert np.array_equal(bias[name][before], stuck[name][before], equal_nan=True) \
            or name.endswith("_diagnostics"), name
    dz = bias["wrench_left_foot"][at] - stuck["wrench_left_foot"][at]
    assert dz == pytest.approx([0, 0, 0, 0, 0, 30.0], abs=1e-9)
    # The stuck knee: the servo holds its onset command, the measured knee stops
    # following the posture the bias branch's knee follows.
    knee = RobotStation().robot.joint_names.index("leg_left_4_joint")
    q_b, q_s = bias["joint_position"][:, knee], stuck["joint_position"][:, knee]
    assert np.max(np.abs(q_b[t > ONSET_S] - q_s[t > ONSET_S])) > 0.0


def test_the_campaign_resumes_by_trial_and_stops_at_its_wall_clock_limit(tmp_path):
    import csv
    import time
    from seiko_drake.fault_campaign import COLUMNS, run_fault_campaign
    done = {c: "" for c in COLUMNS} | {
        "fault": "FtBias", "scenario": "wall_push", "onset_s": ONSET_S, "seed": 3,
        "outcome": "tracked", "servo_finite": "True", "max_command_step": "0.1",
        **TRIALS[0].target_columns()}
    with (tmp_path / "trials.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerow(done)
    result = run_fault_campaign(TRIALS, tmp_path, progress=False, stop_at=time.time() - 1)
    assert (result.total, result.skipped, result.ran, result.remaining) == (2, 1, 0, 1)
    assert result.summary["trials"] == 1
