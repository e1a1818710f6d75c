"""Closed loop: diagrams/stairs_handrail.yaml (issue 20, item 5), its first step run once
(a module fixture, to 92 s: both feet on the first 10 cm step and loaded, the hand moved
30 cm along the rail, just before the right foot's release for step 2) and its outcomes
asserted on it. The whole two-step climb does not complete yet
(docs/results.md#stairs-slope-and-handrail-issue-20); the measured transfer rates exceed
the paper's 60 N/s (a strict xfail)."""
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
STEP_M = 0.10
#: Measured (noise-free): both feet on step 1 at 70.5 s, the hand released from the rail
#: at 82.5 s and put back 30 cm ahead, the right foot's step-2 release at 92.24 s.
FIRST_STEP_S = 92.0
#: The issue's bound on the measured transfer rates (the paper's 60 N/s foot rate).
RATE_LIMIT_N_PER_S = 60.0

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def first_step(tmp_path_factory):
    out = tmp_path_factory.mktemp("stairs")
    scenario = load_scenario(SCENARIO)
    m = run_scenario(scenario, record_dir=out, progress=False, replay=False,
                     duration_s=FIRST_STEP_S)
    return scenario, m, dict(np.load(out / "logs.npz"))


def test_the_first_step_is_climbed_without_a_fall(first_step):
    """The base ends the step's height higher (within 2 cm: the posture on top is the
    Retargeting's, not the start's; measured +8.8 cm), both feet enabled contacts."""
    _, m, _ = first_step
    assert m["error"] is None and not m["fell"]
    assert m["qp_failures"] == 0
    assert {"left_foot", "right_foot"} <= set(m["contacts_final"])
    assert m["final_base_drop_m"] == pytest.approx(-STEP_M, abs=0.02)


def test_both_soles_end_on_the_first_step(first_step):
    """The true sole frames (evaluation only): on the first tread (x in [0.20, 0.50] m,
    its top at 0.10 m; the soles pressed a few mm into it)."""
    _, _, logs = first_step
    lay = EffectorLayout.from_robot(load_robot_description())
    p = logs["effector_position"][-1].reshape(-1, 3)
    for foot in ("left_foot", "right_foot"):
        x, _, z = p[lay.index(foot)]
        assert 0.20 < x < 0.50
        assert z == pytest.approx(STEP_M, abs=0.01)


@pytest.mark.xfail(strict=True, reason="measured 88 / 110 N/s (left / right foot) while the "
                   "right foot on the step takes its load, 539 / 639 N/s when the hand leaves "
                   "the rail: docs/decisions.md#stairs-sequencing")
def test_every_transfer_stays_within_the_rate_limit(first_step):
    """Each foot's measured normal force (lambda_read) in every release and enable
    window (metrics.contact_switch_metrics, 0.5 s least-squares slopes)."""
    scenario, _, logs = first_step
    cs = metrics.contact_switch_metrics(scenario, logs)
    assert len(cs["transfer_windows"]) == 4
    for foot, rate in cs["max_vertical_force_rate_n_per_s"].items():
        assert rate <= RATE_LIMIT_N_PER_S, foot
