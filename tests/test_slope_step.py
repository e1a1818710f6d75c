"""Closed loop: diagrams/slope_step.yaml (issue 20, item 5), run once (a module fixture)
and several outcomes asserted on it. Measured (noise-free, deterministic): released at
17.92 s, enabled at 24.58 s, no fall, no QP failure, at 38 s the right foot carries 174 N
(20 % of the weight), the soles 885.2 N of 885.6 N; the release's measured rates 57.4 /
55.1 N/s (left / right foot) with lambda_d at 30 N/s."""
import math
from pathlib import Path

import numpy as np
import pytest

from seiko_drake.metrics import _max_rate_in_windows
from seiko_drake.run import run_scenario
from seiko_drake.scenario import load_scenario
from seiko_drake.station import RobotStation

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "diagrams" / "slope_step.yaml"
SLOPE_DEG = 15.0
#: The issue's bound on the measured transfer rates (the paper's 60 N/s foot rate).
RATE_LIMIT_N_PER_S = 60.0

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def slope_step(tmp_path_factory):
    out = tmp_path_factory.mktemp("slope_step")
    metrics = run_scenario(load_scenario(SCENARIO), record_dir=out, progress=False,
                           replay=False)
    return metrics, dict(np.load(out / "logs.npz"))


def test_the_foot_is_placed_and_the_weight_shared(slope_step):
    m, _ = slope_step
    assert m["error"] is None and not m["fell"]
    assert m["qp_failures"] == 0
    assert set(m["contacts_final"]) == {"left_foot", "right_foot"}
    # Shared: the right foot carries a real part of the weight (measured 19 %; the
    # Retargeting's distribution with that foot 33 cm ahead, not one half), and the
    # soles carry the whole weight (within 2 %: the force sensors read the soles).
    right = m["normal_force_tracking"]["right_foot"]["measured_final_n"]
    assert right > 0.15 * m["robot_weight_n"]
    assert m["sole_normal_force_sum_n_final"] == pytest.approx(m["robot_weight_n"], rel=0.02)


def test_the_sole_lies_in_the_slope_frame(slope_step):
    """The right sole at the end (the plant's true pose, evaluation only): its z within
    1 deg of the slope's normal (a 1 deg tilt lifts an edge of the 13 cm sole 2.3 mm, about
    the 3 mm it is pressed in)."""
    _, logs = slope_step
    station = RobotStation(load_scenario(SCENARIO).station)
    plant = station.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, logs["plant_state"][-1])
    frame = plant.GetFrameByName(station.robot.effector("right_foot").frame)
    z = frame.CalcPoseInWorld(ctx).rotation().col(2)
    a = math.radians(SLOPE_DEG)
    angle = math.degrees(math.acos(np.clip(z @ [-math.sin(a), 0.0, math.cos(a)], -1, 1)))
    assert angle < 1.0


def test_the_release_stays_within_the_rate_limit(slope_step):
    """The issue's 60 N/s on both feet while the right foot is released (at 45 N/s it
    measured 80 N/s: docs/decisions.md#slope-step)."""
    m, logs = slope_step
    t = logs["time"]
    windows = [dict(w, i=(int(np.searchsorted(t, w["start_s"])),
                          int(np.searchsorted(t, w["end_s"]))))
               for w in m["transfer_windows"] if not w["enable"]]
    assert windows
    for j in (5, 11):   # the feet's normal rows
        assert _max_rate_in_windows(t, logs["lambda_read"][:, j], windows,
                                    0.5) <= RATE_LIMIT_N_PER_S
