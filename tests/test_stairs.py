"""Closed loop: diagrams/stairs_handrail.yaml (issue 20, item 5), the whole two-step climb
run once (a module fixture, noise-free, 200 s: both feet on each 10 cm step in turn, the
hand moved 30 cm along the rail between the steps, and off the rail on top) and its
outcomes asserted on it. The measured transfer rates exceed the paper's 60 N/s (a strict
xfail; docs/results.md#stairs-slope-and-handrail-issue-20)."""
from pathlib import Path

import numpy as np
import pytest

from seiko_drake import metrics
from seiko_drake.layout import EffectorLayout
from seiko_drake.robot import load_robot_description
from seiko_drake.run import run_scenario
from seiko_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "diagrams" / "stairs_handrail.yaml"
STEP_M, STEPS = 0.10, 2
#: The top tread: x from 0.50 to 0.80 m, its top at 0.20 m.
TOP_X = (0.50, 0.80)
#: The issue's bound on the measured transfer rates (the paper's 60 N/s foot rate).
RATE_LIMIT_N_PER_S = 60.0

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def climb(tmp_path_factory):
    out = tmp_path_factory.mktemp("stairs")
    scenario = load_scenario(SCENARIO)
    m = run_scenario(scenario, record_dir=out, progress=False, replay=False)
    return scenario, m, dict(np.load(out / "logs.npz"))


def test_the_stairs_are_climbed_without_a_fall(climb):
    """The base ends the two steps' height higher (within 2 cm: the posture on top is the
    Retargeting's, not the start's), both feet enabled contacts, the hand off the rail."""
    _, m, _ = climb
    assert m["error"] is None and not m["fell"]
    assert m["qp_failures"] == 0
    assert set(m["contacts_final"]) == {"left_foot", "right_foot"}
    assert m["final_base_drop_m"] == pytest.approx(-STEPS * STEP_M, abs=0.02)


def test_both_soles_end_on_the_top_step(climb):
    """The true sole frames (evaluation only): on the top tread (the soles pressed a few
    mm into it)."""
    _, _, logs = climb
    lay = EffectorLayout.from_robot(load_robot_description())
    p = logs["effector_position"][-1].reshape(-1, 3)
    for foot in ("left_foot", "right_foot"):
        x, _, z = p[lay.index(foot)]
        assert TOP_X[0] < x < TOP_X[1]
        assert z == pytest.approx(STEPS * STEP_M, abs=0.01)


@pytest.mark.xfail(strict=True, reason="measured 65-90 N/s at the starts and ends of the "
                   "releases and ~270 / 440 N/s when the hand leaves the rail between the "
                   "steps: docs/results.md#stairs-slope-and-handrail-issue-20")
def test_every_transfer_stays_within_the_rate_limit(climb):
    """Each foot's measured normal force (lambda_read) in every release and enable
    window (metrics.contact_switch_metrics, 0.5 s least-squares slopes)."""
    scenario, _, logs = climb
    cs = metrics.contact_switch_metrics(scenario, logs)
    assert len(cs["transfer_windows"]) == 8
    for foot, rate in cs["max_vertical_force_rate_n_per_s"].items():
        assert rate <= RATE_LIMIT_N_PER_S, foot
