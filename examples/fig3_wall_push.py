#!/usr/bin/env python3
"""Paper Fig. 3: wall push to 75 N, with vs without the Controller
(docs/decisions.md#wall-push-geometry).

    python examples/fig3_wall_push.py [--trials 5] [--workers 2] [--out out/fig3_wall_push]

The paper compares 5 trials with the Controller and 5 without; here the trials differ by
the sensors' noise seed (seiko_drake.experiments.SENSOR_NOISE). Writes
``OUT/fig3_wall_push.png`` (the left hand's normal force, desired and measured, and the
left foot's sagittal tangential force, per condition), ``OUT/summary.json`` (the
metrics per trial: push_force_rms_error_n over the 75 N plateau, over the whole push,
foot_tangential_rms_error_n, ...) and one record folder per run (trial 0 with a Meshcat
``replay.html``).
"""
import sys
from pathlib import Path

from seiko_drake import experiments as ex

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "diagrams" / "wall_push.yaml"
CONDITIONS = [
    ex.Condition("controller", "Retargeting + Controller"),
    ex.Condition("open_loop", "Retargeting only", (("pipeline.controller.enabled", False),)),
]
KEYS = ("push_force_rms_error_n", "push_force_rms_error_whole_push_n",
        "push_force_plateau_mean_measured_n", "foot_tangential_rms_error_n",
        "max_torque_ratio", "realtime_factor")
HAND_N, LEFT_FOOT_FX = 14, 3   # indices in the stacked 18-vector lambda


def main(argv=None) -> int:
    """Runs the trials, then writes the figure and the summary (``figure`` below)."""
    return ex.figure_main(argv, description=__doc__.splitlines()[0], name="fig3_wall_push",
                          scenario=SCENARIO, conditions=CONDITIONS, keys=KEYS,
                          figure=figure, trials=5)


def figure(results, path: Path) -> None:
    groups, fig, axes = ex.condition_axes(results, rows=2, height=6.5)
    for col, rs in enumerate(groups.values()):
        ax = axes[0, col]
        ex.plot_wrench_tracking(ax, rs, HAND_N, color="tab:orange")
        ax.set_title(rs[0].condition.label)
        ax.set_ylabel("left hand normal force [N]")
        ax.legend(loc="upper left", fontsize=8)
        ax = axes[1, col]
        ex.plot_wrench_tracking(ax, rs, LEFT_FOOT_FX, color="tab:blue")
        ax.set_ylabel("left foot sagittal f_x [N]")
        ax.set_xlabel("time [s]")
        ax.legend(loc="lower left", fontsize=8)
    ex.save_figure(fig, path,
                   "Wall push (paper Fig. 3): hand normal force and foot tangential force")


if __name__ == "__main__":
    sys.exit(main())
