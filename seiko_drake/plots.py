"""The plots of a recorded run (``DIR/*.png``), from the arrays of :mod:`seiko_drake.logs`.

Without the pipeline: measured sole forces and torque ratios (``forces.png``). With it:
desired vs measured normal forces of every contact that was enabled (``forces.png``),
torque ratios (``torque_ratios.png``), the feet's sagittal forces
(``feet_tangential.png``), one plot per pushing effector (``push_<effector>.png``) and
the effectors moved by velocity commands (``effector_positions.png``). Scenarios with
external pushes add the sagittal gyroscope rate (``imu.png``).
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from seiko_drake.metrics import sagittal_rate
from seiko_drake.layout import EffectorLayout
from seiko_drake.timeline import ExternalPush, Push, PushTo, Velocity

if TYPE_CHECKING:  # pragma: no cover
    from seiko_drake.diagram import BuiltScenario

__all__ = ["write_plots"]


def write_plots(out: Path, built: BuiltScenario, logs: dict) -> None:
    """Writes every plot of the run into the directory ``out``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenario = built.scenario
    if built.pipeline is None:
        _posture_hold_forces_plot(out, built.station, logs, plt)
    else:
        lay = built.layout
        _normal_forces_plot(out, scenario, logs, lay, plt)
        _torque_plot(out, built.station, logs, scenario.pipeline, plt)
        _feet_tangential_plot(out, logs, lay, plt)
        _push_plots(out, scenario, logs, lay, plt)
        _effector_positions_plot(out, scenario, logs, lay, plt)
    if any(isinstance(e, ExternalPush) for e in scenario.timeline):
        _imu_plot(out, scenario, logs, plt)


def _save(fig, path: Path, plt) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _posture_hold_forces_plot(out, station, logs, plt) -> None:
    t = logs["time"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for eff in station.robot.effector_names:
        axes[0].plot(t, logs[f"wrench_{eff}"][:, 5], label=f"{eff} f_z")
    axes[0].set_ylabel("measured normal force [N]")
    axes[0].legend(loc="best", fontsize=8)
    _torque_axes(axes[1], station, logs, None)
    _save(fig, out / "forces.png", plt)


def _normal_forces_plot(out, scenario, logs, lay: EffectorLayout, plt) -> None:
    """Desired vs measured normal force of every contact that was enabled."""
    cs = logs["contact_state"]
    used = [k for k in range(lay.count) if np.any(cs[:, k] > 0.5)]
    fig, axes = plt.subplots(len(used), 1, figsize=(9, 2.4 * len(used) + 0.6), sharex=True,
                             squeeze=False)
    for ax, k in zip(axes[:, 0], used):
        _normal_force_axes(ax, lay.slot(k), logs)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{scenario.name}: normal forces (contact frames)", fontsize=10)
    _save(fig, out / "forces.png", plt)


def _torque_plot(out, station, logs, pipeline_cfg, plt) -> None:
    fig, ax = plt.subplots(1, 1, figsize=(9, 4))
    _torque_axes(ax, station, logs, pipeline_cfg)
    _save(fig, out / "torque_ratios.png", plt)


def _feet_tangential_plot(out, logs, lay: EffectorLayout, plt) -> None:
    """Feet (plane contacts) tangential sagittal forces: the lean of a hand push."""
    t = logs["time"]
    feet = [slot for slot in lay if slot.is_plane]
    fig, axes = plt.subplots(len(feet), 1, figsize=(9, 5), sharex=True, squeeze=False)
    for ax, slot in zip(axes[:, 0], feet):
        j = slot.offset + 3
        ax.plot(t, logs["lambda_d"][:, j], label="lambda_d f_x")
        ax.plot(t, logs["lambda_read"][:, j], label="measured f_x", alpha=0.8)
        ax.set_ylabel(f"{slot.name} f_x [N]")
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, out / "feet_tangential.png", plt)


def _push_plots(out, scenario, logs, lay: EffectorLayout, plt) -> None:
    """Each pushing effector: its normal force vs lambda_d and the pushing flag."""
    t = logs["time"]
    cs = logs["contact_state"]
    pushed = sorted({lay.index(e.effector) for e in scenario.timeline
                     if isinstance(e, (Push, PushTo))})
    for k in pushed:
        fig, ax = plt.subplots(1, 1, figsize=(9, 4))
        _normal_force_axes(ax, lay.slot(k), logs)
        push = cs[:, 2 * lay.count + k] > 0.5
        if push.any():
            ax.fill_between(t, 0, 1, where=push, transform=ax.get_xaxis_transform(),
                            color="orange", alpha=0.12, label="pushing mode")
        ax.legend(loc="best", fontsize=8)
        ax.set_xlabel("time [s]")
        _save(fig, out / f"push_{lay.names[k]}.png", plt)


def _effector_positions_plot(out, scenario, logs, lay: EffectorLayout, plt) -> None:
    """Effectors moved by velocity commands: desired vs measured displacement from the
    initial position (station world frame)."""
    t = logs["time"]
    moved = sorted({lay.index(e.effector) for e in scenario.timeline
                    if isinstance(e, Velocity)})
    if not moved:
        return
    fig, axes = plt.subplots(len(moved), 1, figsize=(9, 2.8 * len(moved) + 0.4),
                             sharex=True, squeeze=False)
    for ax, k in zip(axes[:, 0], moved):
        cols = slice(3 * k, 3 * k + 3)
        p0 = logs["effector_position"][0, cols]
        for c, axis in enumerate("xyz"):
            line, = ax.plot(t, logs["effector_position_d"][:, cols][:, c] - p0[c],
                            label=f"desired {axis}")
            ax.plot(t, logs["effector_position"][:, cols][:, c] - p0[c], "--",
                    color=line.get_color(), label=f"measured {axis}")
        ax.set_ylabel(f"{lay.names[k]} - start [m]")
        ax.legend(loc="best", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, out / "effector_positions.png", plt)


def _normal_force_axes(ax, slot, logs):
    t = logs["time"]
    k, j = slot.index, slot.normal
    ax.plot(t, logs["lambda_d"][:, j], label="lambda_d (desired)")
    ax.plot(t, logs["lambda_read"][:, j], label="measured", alpha=0.8)
    ax.plot(t, logs["lambda_flex"][:, j], ":", label="lambda_flex")
    on = logs["contact_state"][:, k] > 0.5
    ax.fill_between(t, 0, 1, where=on, transform=ax.get_xaxis_transform(), color="green",
                    alpha=0.06, label="enabled")
    ax.set_ylabel(f"{slot.name} f_n [N]")
    ax.legend(loc="best", fontsize=7)


def _torque_axes(ax, station, logs, pipeline_cfg):
    t = logs["time"]
    ratio = np.abs(logs["joint_torque"]) / station.robot.effort[None, :]
    ax.plot(t, ratio.max(axis=1), "k", label="max |tau|/tau_max")
    top = np.argsort(ratio.max(axis=0))[::-1][:4]
    for j in top:
        ax.plot(t, ratio[:, j], lw=0.8, label=station.robot.joint_names[j])
    if pipeline_cfg is not None and pipeline_cfg.controller.enabled:
        ax.axhline(pipeline_cfg.controller.torque_trigger_ratio, color="r", ls="--", lw=0.8,
                   label=f"trigger r = {pipeline_cfg.controller.torque_trigger_ratio}")
    ax.set_ylabel("torque ratio")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=7)


def _imu_plot(out, scenario, logs, plt):
    t = logs["time"]
    fig, ax = plt.subplots(1, 1, figsize=(9, 4))
    ax.plot(t, sagittal_rate(logs), lw=0.8, label="gyro, world y (sagittal)")
    for e in scenario.timeline:
        if isinstance(e, ExternalPush):
            ax.axvspan(e.start_s, e.start_s + e.duration_s, color="red", alpha=0.2)
    ax.set_ylabel("angular velocity [rad/s]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=8)
    _save(fig, out / "imu.png", plt)
