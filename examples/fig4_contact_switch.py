#!/usr/bin/env python3
"""Fig. 4 (paper Fig. 4): right-foot contact switch, with vs without Controller.

    python examples/fig4_contact_switch.py [--trials 1] [--workers 2]
                                           [--out out/fig4_contact_switch]

Both feet and the right hand (on a side wall) start in contact; the right foot is
disabled (its load ramps down at <= 60 N/s), lifted, lowered and re-enabled. The paper
compares the full pipeline with the Retargeting alone, without the Controller and
without the admittance (14). Writes ``OUT/fig4_contact_switch.png`` (vertical lambda_d
vs measured per contact, and the right foot's desired and measured height),
``OUT/summary.json`` (max_vertical_force_rate_n_per_s per foot in the transfer windows,
touchdown_peak_force_n, ...) and one record folder per run.
"""
import sys
from pathlib import Path

from seiko_drake import experiments as ex

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "diagrams" / "contact_switch.yaml"
CONDITIONS = [
    ex.Condition("controller", "Retargeting + Controller + admittance"),
    ex.Condition("open_loop", "Retargeting only (no Controller, no admittance)",
                 (("pipeline.controller.enabled", False), ("pipeline.use_admittance", False))),
]
KEYS = ("max_vertical_force_rate_n_per_s.left_foot", "max_vertical_force_rate_n_per_s.right_foot",
        "touchdown_peak_force_n.right_foot", "max_base_tilt_deg", "max_torque_ratio",
        "realtime_factor")
NORMAL = {"left foot": 5, "right foot": 11, "right hand": 17}
RIGHT_FOOT_Z = 5   # effector_position columns: 3 k + 2, k = 1


def main(argv=None) -> int:
    """Runs the trials, then writes the figure and the summary (``figure`` below)."""
    return ex.figure_main(argv, description=__doc__.splitlines()[0], name="fig4_contact_switch",
                          scenario=SCENARIO, conditions=CONDITIONS, keys=KEYS,
                          figure=figure, trials=1)


def figure(results, path: Path) -> None:
    rows = len(NORMAL) + 1
    groups, fig, axes = ex.condition_axes(results, rows=rows, height=2.3 * rows + 0.6)
    for col, rs in enumerate(groups.values()):
        ex.plot_normal_force_rows(axes, col, rs, NORMAL)
        ax = axes[-1, col]

        def z0(L):
            return L["effector_position"][0, RIGHT_FOOT_Z]
        ex.plot_trials(ax, rs, lambda L: L["effector_position"][:, RIGHT_FOOT_Z] - z0(L),
                       label="measured", color="tab:green",
                       desired=lambda L: L["effector_position_d"][:, RIGHT_FOOT_Z]
                       - L["effector_position_d"][0, RIGHT_FOOT_Z])
        ax.set_ylabel("right foot z - start [m]")
        ax.set_xlabel("time [s]")
        ax.legend(loc="best", fontsize=7)
    ex.save_figure(fig, path, "Contact switch of the right foot (paper Fig. 4)")


if __name__ == "__main__":
    sys.exit(main())
