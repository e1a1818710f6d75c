#!/usr/bin/env python3
"""Stair climbing with a handrail (paper abstract, Fig. 1, video), with vs without Controller.

    python examples/stairs.py [--scenario diagrams/stairs_handrail.yaml] [--trials 1]
                              [--workers 2] [--out out/stairs]

Runs the scenario (default ``diagrams/stairs_handrail.yaml``: two 10 cm steps, the right
hand on a handrail; ``diagrams/stairs_20cm.yaml`` for 20 cm steps) with the full pipeline
and with the Retargeting alone. Writes ``OUT/stairs.png``: per condition, every
contact's desired (lambda_d) and measured normal force through the sequence, the base
height, and the largest |tau| / tau_max of the arm and of the leg joints;
``OUT/summary.json`` (fall, final base rise, transfer rates, torque ratios) and one
record folder per run (``replay.html``: the Meshcat replay, camera on the robot).
"""
import sys
from pathlib import Path

import numpy as np

from seiko_drake import experiments as ex
from seiko_drake.robot import load_robot_description

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "diagrams" / "stairs_handrail.yaml"
CONDITIONS = [
    ex.Condition("controller", "Retargeting + Controller + admittance"),
    ex.Condition("no_controller", "Retargeting only (no Controller)",
                 (("pipeline.controller.enabled", False),)),
]
KEYS = ("fell_at_s", "final_base_drop_m", "max_torque_ratio", "max_base_tilt_deg",
        "max_vertical_force_rate_n_per_s.left_foot",
        "max_vertical_force_rate_n_per_s.right_foot", "realtime_factor")
#: Rows of the normal forces in the stacked wrench (feet f_z, hands f_C z).
NORMAL = {"left foot": 5, "right foot": 11, "left hand": 14, "right hand": 17}


def _scenario(argv) -> tuple[Path, list]:
    """--scenario PATH (taken out of argv; the rest is the shared example parser's)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--scenario" in argv:
        i = argv.index("--scenario")
        path = Path(argv[i + 1])
        del argv[i:i + 2]
        return path, argv
    return SCENARIO, argv


def main(argv=None) -> int:
    scenario, rest = _scenario(argv)
    name = "stairs" if scenario == SCENARIO else f"stairs_{scenario.stem}"
    return ex.figure_main(rest, description=__doc__.splitlines()[0], name=name,
                          scenario=scenario, conditions=CONDITIONS, keys=KEYS,
                          figure=figure, trials=1)


def _torque_ratio(logs, joints) -> np.ndarray:
    robot = load_robot_description()
    effort = np.asarray([j.effort for j in robot.joints])
    names = list(robot.joint_names)
    cols = [names.index(j) for j in joints]
    return np.max(np.abs(logs["joint_torque"][:, cols]) / effort[cols], axis=1)


def figure(results, path: Path) -> None:
    robot = load_robot_description()
    arms = [j for j in robot.joint_names if j.startswith("arm_")]
    legs = [j for j in robot.joint_names if j.startswith("leg_")]
    rows = len(NORMAL) + 2
    groups, fig, axes = ex.condition_axes(results, rows=rows, height=2.0 * rows + 0.6)
    for col, rs in enumerate(groups.values()):
        ex.plot_normal_force_rows(axes, col, rs, NORMAL)
        ax = axes[-2, col]
        ex.plot_trials(ax, rs, lambda L: L["plant_state"][:, 6] - L["plant_state"][0, 6],
                       label="base height - start (true)", color="tab:green")
        ax.set_ylabel("base z [m]")
        ax.legend(loc="best", fontsize=7)
        ax = axes[-1, col]
        ex.plot_trials(ax, rs, lambda L: _torque_ratio(L, arms), label="arms", color="tab:red")
        ex.plot_trials(ax, rs, lambda L: _torque_ratio(L, legs), label="legs",
                       color="tab:blue")
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_ylabel("max |tau| / tau_max")
        ax.set_xlabel("time [s]")
        ax.legend(loc="best", fontsize=7)
    ex.save_figure(fig, path, f"Stair climbing ({results[0].scenario.name})"
                   if results else "Stair climbing")


if __name__ == "__main__":
    sys.exit(main())
