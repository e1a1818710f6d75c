#!/usr/bin/env python3
"""Paper Fig. 6 (docs/decisions.md#far-reach-command): far reach with a 9 kg unmodelled hand load.

    python examples/fig6_far_reach.py [--trials 1] [--workers 2] [--out out/fig6_far_reach]

Double support, the right hand driven 44 cm forward, +9 kg on it at t = 3 s (not in the
model), torque-law trigger ratio 0.6; with vs without the Controller. Writes
``OUT/fig6_far_reach.png`` (joint torque ratios |tau|/tau_max: the largest and the arm
and hips; the feet's normal force, desired and measured) and ``OUT/summary.json``
(fell, max_torque_ratio, hand_reach_m, ...) and one record folder per run.
"""
import sys
from pathlib import Path

import numpy as np

from seiko_drake import experiments as ex
from seiko_drake.robot import load_robot_description

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "diagrams" / "far_reach.yaml"
CONDITIONS = [
    ex.Condition("controller", "Retargeting + Controller (torque law r = 0.6)"),
    ex.Condition("open_loop", "Retargeting only", (("pipeline.controller.enabled", False),)),
]
KEYS = ("hand_reach_m", "max_torque_ratio", "fell_at_s", "controller_min_torque_limit_ratio",
        "max_base_tilt_deg")
JOINTS = ("arm_right_2_joint", "leg_left_3_joint", "leg_right_3_joint")
FEET_N = {"left foot": 5, "right foot": 11}


def main(argv=None) -> int:
    """Runs the trials, then writes the figure and the summary (``figure`` below)."""
    return ex.figure_main(argv, description=__doc__.splitlines()[0], name="fig6_far_reach",
                          scenario=SCENARIO, conditions=CONDITIONS, keys=KEYS,
                          figure=figure, trials=1)


def figure(results, path: Path) -> None:
    robot = load_robot_description()
    names = list(robot.joint_names)
    effort = np.asarray(robot.effort)
    groups, fig, axes = ex.condition_axes(results, rows=3, height=8.5)
    for col, rs in enumerate(groups.values()):
        ax = axes[0, col]

        def ratio(L):
            return np.abs(L["joint_torque"]) / effort
        ex.plot_trials(ax, rs, lambda L: ratio(L).max(axis=1), label="max over joints",
                       color="k")
        for j, c in zip(JOINTS, ("tab:blue", "tab:orange", "tab:green")):
            i = names.index(j)
            ex.plot_trials(ax, rs, lambda L, i=i: ratio(L)[:, i], label=j, color=c)
        ax.axhline(0.6, color="r", ls="--", lw=0.8, label="trigger r = 0.6")
        ax.set_ylabel("|tau| / tau_max")
        ax.set_title(rs[0].condition.label)
        ax.legend(loc="upper left", fontsize=7)
        for row, (name, j) in enumerate(FEET_N.items(), start=1):
            ax = axes[row, col]
            ex.plot_wrench_tracking(ax, rs, j, color="tab:orange")
            ax.set_ylabel(f"{name} f_z [N]")
            ax.legend(loc="lower left", fontsize=7)
        axes[-1, col].set_xlabel("time [s]")
    ex.save_figure(fig, path, "Far reach with a 9 kg unmodelled load (paper Fig. 6)")


if __name__ == "__main__":
    sys.exit(main())
