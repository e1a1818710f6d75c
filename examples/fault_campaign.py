"""Fault campaign (issue 21): every injected fault x {wall_push, contact_switch} x 3 onset
times x 5 seeds, with the health monitor, through the resumable campaign runner.

    nice python examples/fault_campaign.py --out examples/results/faults [--limit N]
        [--workers W] [--seeds 0 1 2 3 4] [--stop-after-min M]

Each trial: one fault from its onset for 0.5 s (an !FtSpike: 2 ms), the scenario cut at
onset + 2 s. The trials of a (scenario, seed) share one prefix: it is simulated once
and each trial branches from a checkpoint 0.25 ms before its onset
(seiko_drake.branching; a branch is the trial run from t = 0, tests/test_branching.py).
Trials run seed-major and shortest onset first, so a partial run covers every fault
once before it repeats one; rerun the same command to resume (finished trials are kept
in OUT/trials.csv; --limit N runs the next N, by (scenario, seed) groups; --workers W
runs W groups at a time). OUT/table.md: outcome counts per fault x scenario and the
nothing-lost checks (seiko_drake.fault_campaign).
"""
import argparse
import time
from pathlib import Path

from seiko_drake.fault_campaign import (
    FAULT_KINDS, FaultTarget, fault_trials, run_fault_campaign,
)

ROOT = Path(__file__).resolve().parents[1]
TARGETS = (
    # The pushing hand's F/T and elbow; onsets: 0.5 s after the contact is enabled, on
    # the ramp (~40 N) and on the 75 N plateau.
    FaultTarget(str(ROOT / "diagrams" / "wall_push.yaml"), ft_sensor="left_hand",
                joint="arm_left_4_joint", onsets_s=(5.5, 10.0, 14.0)),
    # The switching foot's F/T and knee; onsets: during the load transfer, the foot
    # lifted, 0.5 s after it is re-enabled.
    FaultTarget(str(ROOT / "diagrams" / "contact_switch.yaml"), ft_sensor="right_foot",
                joint="leg_right_4_joint", onsets_s=(5.0, 15.0, 23.5)),
)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "examples" / "results" / "faults"))
    p.add_argument("--limit", type=int, default=None, help="run at most N more trials")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--faults", nargs="+", default=list(FAULT_KINDS), choices=FAULT_KINDS)
    p.add_argument("--stop-after-min", type=float, default=None,
                   help="start no trial after M minutes (resume later for the rest)")
    a = p.parse_args(argv)
    trials = fault_trials(TARGETS, a.out, kinds=a.faults, seeds=a.seeds)
    stop_at = None if a.stop_after_min is None else time.time() + 60.0 * a.stop_after_min
    result = run_fault_campaign(trials, a.out, workers=a.workers, limit=a.limit,
                                stop_at=stop_at)
    print(result.as_dict())


if __name__ == "__main__":
    main()
