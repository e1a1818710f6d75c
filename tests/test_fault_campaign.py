"""The fault campaign's pieces (seiko_drake.fault_campaign) without simulating."""
import csv
from pathlib import Path

import pytest

from seiko_drake.fault_campaign import (
    COLUMNS, FAULT_KINDS, FaultTarget, Nominal, classify, fault_trials, make_fault,
    summarize_faults,
)

ROOT = Path(__file__).resolve().parents[1]
TARGET = FaultTarget(str(ROOT / "diagrams" / "wall_push.yaml"), ft_sensor="left_hand",
                     joint="arm_left_4_joint", onsets_s=(5.5, 14.0))


def test_every_fault_kind_builds_on_its_target_and_validates():
    trials = fault_trials([TARGET], "/tmp/unused", seeds=[3])
    assert len(trials) == 2 * len(FAULT_KINDS)
    assert [t.onset_s for t in trials[:len(FAULT_KINDS)]] == [5.5] * len(FAULT_KINDS)
    for t in trials:
        s = t.build_scenario()
        (f,) = s.station.faults
        assert type(f).__name__ == t.fault and f.start_s == t.onset_s
        assert s.station.sensors.seed == 3 and s.station.sensors.ft_force.std > 0
    assert make_fault("FtSpike", TARGET, 1.0, 0.5).duration_s == pytest.approx(0.002)
    # The digest changes with the trial, and only with it.
    assert trials[0].target() == trials[0].target() != trials[1].target()


@pytest.mark.parametrize("metrics, rms, outcome", [
    ({"fell": True, "health_events": []}, 0.0, "fell"),
    ({"error": "InputError at t = 1 s"}, 0.0, "error"),
    ({"health_events": [{"action": "fade"}]}, 1.0, "safe_stopped"),
    ({"health_events": [{"action": "drop_ft"}]}, 1.0, "degraded"),
    ({"health_events": [{"action": "report"}]}, 25.0, "degraded"),
    ({"health_events": [{"action": "report"}]}, 2.0, "tracked"),
])
def test_outcome_classes(metrics, rms, outcome):
    assert classify(metrics, rms) == outcome


def _event(t, action):
    return {"t": t, "what": "x", "target": "y", "action": action}


@pytest.mark.parametrize("events, rms, nominal, outcome", [
    # An action before the onset is the run's, not the fault's.
    ([_event(4.9, "stop_command")], 1.0, Nominal(), "tracked"),
    ([_event(5.0, "stop_command")], 1.0, Nominal(), "degraded"),
    ([_event(4.0, "fade"), _event(6.0, "report")], 1.0, Nominal(), "tracked"),
    # An action the nominal run took in the same window is the scenario's.
    ([_event(5.5, "stop_command")], 1.0, Nominal(1.0, frozenset({"stop_command"})),
     "tracked"),
    ([_event(5.5, "stop_command"), _event(5.6, "fade")], 1.0,
     Nominal(1.0, frozenset({"stop_command"})), "safe_stopped"),
    # The RMS rule: the excess over the nominal run's RMS (a transfer's lag is nominal).
    ([], 16.7, Nominal(15.0), "tracked"),
    ([], 21.0, Nominal(15.0), "degraded"),
    ([], 6.0, Nominal(0.5), "degraded"),
])
def test_outcomes_count_from_the_onset_against_the_nominal_run(events, rms, nominal,
                                                                outcome):
    assert classify({"health_events": events}, rms, 5.0, nominal) == outcome


def test_the_table_counts_outcomes_and_the_nothing_lost_checks(tmp_path):
    rows = [dict.fromkeys(COLUMNS, "") | {"fault": "FtDropout", "scenario": "wall_push",
                                          "onset_s": "5.5", "seed": str(i),
                                          "outcome": o, "servo_finite": "True",
                                          "max_command_step": str(0.1 * (i + 1))}
            for i, o in enumerate(["tracked", "degraded", "degraded"])]
    with (tmp_path / "trials.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    summary = summarize_faults(tmp_path)
    assert summary["counts"]["FtDropout wall_push"]["degraded"] == 2
    assert summary["max_command_step"] == pytest.approx(0.3) and summary["servo_finite"]
    table = (tmp_path / "table.md").read_text()
    assert "| FtDropout | wall_push | 1 | 2 | 0 | 0 | 0 |" in table
