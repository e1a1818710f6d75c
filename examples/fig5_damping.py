#!/usr/bin/env python3
"""Paper Fig. 5 (docs/results.md#how-kd-adds-damping): whole-body damping for Kd in {0, 0.01, 0.05}.

    python examples/fig5_damping.py [--trials 1] [--workers 2] [--out out/fig5_damping]

Double support, Controller on, ten short torso pushes per run; the unfiltered sagittal
angular velocity of the pelvis IMU after each push. Writes ``OUT/fig5_damping.png``
(per Kd: the median and the 20-80 % band over the pushes of the rate after the push,
and the log decrement per push) and ``OUT/summary.json`` (log_decrement per Kd:
median over the pushes, per push in each run's metrics.json).
"""
import sys
from pathlib import Path

import numpy as np

from seiko_drake import experiments as ex
from seiko_drake.metrics import sagittal_rate
from seiko_drake.timeline import ExternalPush

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "diagrams" / "damping.yaml"
KDS = (0.0, 0.01, 0.05)   # paper Fig. 5
CONDITIONS = [ex.Condition(f"kd_{kd:g}", f"Kd = {kd:g}",
                           (("pipeline.controller.Kd", kd),)) for kd in KDS]
KEYS = ("log_decrement", "log_decrement_p20", "log_decrement_p80", "damping_ratio_median",
        "max_base_tilt_deg")
WINDOW_S = 3.0


def main(argv=None) -> int:
    """Runs the trials, then writes the figure and the summary (``figure`` below)."""
    return ex.figure_main(argv, description=__doc__.splitlines()[0], name="fig5_damping",
                          scenario=SCENARIO, conditions=CONDITIONS, keys=KEYS,
                          figure=figure, trials=1)


def push_windows(result):
    """The sagittal rate in the WINDOW_S after the end of each push (equal lengths)."""
    L = result.logs
    t = L["time"]
    w = sagittal_rate(L)
    pushes = [e for e in result.scenario.timeline if isinstance(e, ExternalPush)]
    dt = float(np.median(np.diff(t)))
    n = int(round(WINDOW_S / dt))
    out = []
    for e in pushes:
        i0 = int(np.searchsorted(t, e.start_s + e.duration_s))
        if i0 + n <= len(t):
            out.append(w[i0:i0 + n])
    return np.arange(n) * dt, out


def figure(results, path: Path) -> None:
    plt = ex.pyplot()
    groups = ex.by_condition(results)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [2, 1]})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, rs in enumerate(groups.values()):
        windows, tw = [], None
        for r in rs:
            tw, ws = push_windows(r)
            windows += ws
        if windows:
            med, lo, hi = ex.band(windows)
            axes[0].plot(tw, med, color=colors[i], label=rs[0].condition.label)
            axes[0].fill_between(tw, lo, hi, color=colors[i], alpha=0.2)
        deltas = [d for r in rs for d in r.metrics.get("log_decrement_per_push", [])]
        kd = KDS[i]
        axes[1].plot(np.full(len(deltas), kd), deltas, "o", color=colors[i], alpha=0.6)
        if deltas:
            axes[1].plot([kd], [np.median(deltas)], "k_", ms=20, mew=2)
    axes[0].set_xlabel("time after the push [s]")
    axes[0].set_ylabel("sagittal IMU rate [rad/s]")
    axes[0].set_title("median and 20-80 % band over the pushes")
    if axes[0].lines:   # (a run shorter than the first push has none)
        axes[0].legend(fontsize=8)
    axes[1].set_xlabel("Kd")
    axes[1].set_ylabel("log decrement per push (bar: median)")
    ex.save_figure(fig, path, "Whole-body damping (paper Fig. 5)")


if __name__ == "__main__":
    sys.exit(main())
