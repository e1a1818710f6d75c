"""The plots of a recorded run (``DIR/*.png``), from the arrays of :mod:`seiko_drake.logs`.

Without the pipeline: measured sole forces and torque ratios (``forces.png``). With it:
desired vs measured normal forces of every contact that was enabled (``forces.png``),
torque ratios (``torque_ratios.png``), the feet's sagittal forces
(``feet_tangential.png``), one plot per pushing effector (``push_<effector>.png``) and
the effectors moved by velocity commands (``effector_positions.png``). Scenarios with
external pushes add the sagittal gyroscope rate (``imu.png``).

Every figure has a title (the scenario and what it shows); axis labels name the frame of
their quantity; each force panel has a tracking-error panel (measured - lambda_d) under
it; the times a hand load is attached (``station.model_errors.hand_loads``) and the time
of a fall (``metrics["fell_at_s"]``) are marked on every time axis.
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


def write_plots(out: Path, built: BuiltScenario, logs: dict,
                metrics: dict | None = None) -> None:
    """Writes every plot of the run into the directory ``out`` (``metrics``: the run's,
    for the time of a fall)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenario = built.scenario
    events = _events(scenario, metrics)
    if built.pipeline is None:
        _posture_hold_forces_plot(out, built.station, scenario, logs, events, plt)
    else:
        lay = built.layout
        _normal_forces_plot(out, scenario, logs, lay, events, plt)
        _torque_plot(out, built.station, scenario, logs, events, plt)
        _feet_tangential_plot(out, scenario, logs, lay, events, plt)
        _push_plots(out, scenario, logs, lay, events, plt)
        _effector_positions_plot(out, scenario, logs, lay, events, plt)
    if any(isinstance(e, ExternalPush) for e in scenario.timeline):
        _imu_plot(out, scenario, logs, events, plt)


def _events(scenario, metrics: dict | None) -> list[tuple[float, str, str]]:
    """(time, label, colour) of the marked events: hand loads attached after the start,
    and the fall."""
    events = [(load.time_s, f"{load.mass_kg:g} kg on {load.effector}", "purple")
              for load in scenario.station.model_errors.hand_loads if load.time_s > 0]
    fell = (metrics or {}).get("fell_at_s")
    if fell is not None:
        events.append((float(fell), "fall detected", "red"))
    return events


def _mark_events(axes, events, *, legend: bool = True) -> None:
    """Vertical lines at the events on every axis (labelled on the first for its legend);
    the caller draws the legend."""
    for i, ax in enumerate(np.ravel(axes)):
        for t, label, color in events:
            ax.axvline(t, color=color, ls="-.", lw=1.0,
                       label=label if (i == 0 and legend) else None)


def _save(fig, path: Path, plt, title: str) -> None:
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _posture_hold_forces_plot(out, station, scenario, logs, events, plt) -> None:
    t = logs["time"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for eff in station.robot.effector_names:
        axes[0].plot(t, logs[f"wrench_{eff}"][:, 5], label=f"{eff} f_z")
    axes[0].set_ylabel("measured f_z, effector frame [N]")
    _torque_axes(axes[1], station, logs, None)
    _mark_events(axes, events)
    axes[0].legend(loc="best", fontsize=8)
    axes[1].legend(loc="best", fontsize=7)
    _save(fig, out / "forces.png", plt,
          f"{scenario.name}: raw F/T normal forces and joint torque ratios (posture hold)")


def _normal_forces_plot(out, scenario, logs, lay: EffectorLayout, events, plt) -> None:
    """Desired vs measured normal force of every contact that was enabled, each with its
    tracking error in a panel below (the error is a few newtons on forces of hundreds)."""
    cs = logs["contact_state"]
    used = [k for k in range(lay.count) if np.any(cs[:, k] > 0.5)]
    fig, axes = plt.subplots(2 * len(used), 1, figsize=(9, 3.3 * len(used) + 0.7),
                             sharex=True, squeeze=False,
                             gridspec_kw={"height_ratios": [2.2, 1] * len(used)})
    for i, k in enumerate(used):
        slot = lay.slot(k)
        _normal_force_axes(axes[2 * i, 0], slot, logs)
        _error_axes(axes[2 * i + 1, 0], slot, logs)
    _mark_events(axes[:, 0], events)
    for ax in axes[:, 0]:
        ax.legend(loc="best", fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, out / "forces.png", plt,
          f"{scenario.name}: normal forces, desired vs measured (contact frames)")


def _torque_plot(out, station, scenario, logs, events, plt) -> None:
    fig, ax = plt.subplots(1, 1, figsize=(9, 4))
    _torque_axes(ax, station, logs, scenario.pipeline)
    _mark_events(ax, events)
    ax.legend(loc="best", fontsize=7)
    _save(fig, out / "torque_ratios.png", plt,
          f"{scenario.name}: joint torque ratios |tau| / tau_max (measured)")


def _feet_tangential_plot(out, scenario, logs, lay: EffectorLayout, events, plt) -> None:
    """Feet tangential sagittal forces (f_x of a sole's [torque; force] or of a point
    foot's contact-frame force): the lean of a hand push."""
    t = logs["time"]
    feet = [slot for slot in lay if slot.is_foot]
    fig, axes = plt.subplots(len(feet), 1, figsize=(9, 5), sharex=True, squeeze=False)
    for ax, slot in zip(axes[:, 0], feet):
        j = slot.force.start     # f_x, sole or contact frame
        ax.plot(t, logs["lambda_d"][:, j], label="lambda_d f_x")
        ax.plot(t, logs["lambda_read"][:, j], label="measured f_x", alpha=0.8)
        ax.set_ylabel(f"{slot.name} f_x, {_frame_name(slot)} [N]")
    _mark_events(axes[:, 0], events)
    for ax in axes[:, 0]:
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, out / "feet_tangential.png", plt,
          f"{scenario.name}: feet tangential (sagittal) forces, desired vs measured")


def _push_plots(out, scenario, logs, lay: EffectorLayout, events, plt) -> None:
    """Each pushing effector: its normal force vs lambda_d and the pushing flag, with the
    tracking error below."""
    t = logs["time"]
    cs = logs["contact_state"]
    pushed = sorted({lay.index(e.effector) for e in scenario.timeline
                     if isinstance(e, (Push, PushTo))})
    for k in pushed:
        fig, axes = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True,
                                 gridspec_kw={"height_ratios": [2.2, 1]})
        _normal_force_axes(axes[0], lay.slot(k), logs)
        _error_axes(axes[1], lay.slot(k), logs)
        push = cs[:, 2 * lay.count + k] > 0.5
        if push.any():
            for ax in axes:
                ax.fill_between(t, 0, 1, where=push, transform=ax.get_xaxis_transform(),
                                color="orange", alpha=0.12,
                                label="pushing mode" if ax is axes[0] else None)
        _mark_events(axes, events)
        for ax in axes:
            ax.legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("time [s]")
        _save(fig, out / f"push_{lay.names[k]}.png", plt,
              f"{scenario.name}: {lay.names[k]} pushing, normal force (contact frame)")


def _effector_positions_plot(out, scenario, logs, lay: EffectorLayout, events,
                             plt) -> None:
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
        ax.set_ylabel(f"{lay.names[k]} - start, world frame [m]")
    _mark_events(axes[:, 0], events)
    for ax in axes[:, 0]:
        ax.legend(loc="best", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, out / "effector_positions.png", plt,
          f"{scenario.name}: commanded effectors, desired vs measured displacement")


def _frame_name(slot) -> str:
    return "sole frame" if slot.is_plane else "contact frame"


def _normal_force_axes(ax, slot, logs):
    t = logs["time"]
    k, j = slot.index, slot.normal
    ax.plot(t, logs["lambda_d"][:, j], label="lambda_d (desired)")
    ax.plot(t, logs["lambda_read"][:, j], label="measured", alpha=0.8)
    ax.plot(t, logs["lambda_flex"][:, j], ":", label="lambda_flex")
    on = logs["contact_state"][:, k] > 0.5
    ax.fill_between(t, 0, 1, where=on, transform=ax.get_xaxis_transform(), color="green",
                    alpha=0.06, label="enabled")
    ax.set_ylabel(f"{slot.name} f_n\nin {_frame_name(slot)} [N]")


def _error_axes(ax, slot, logs):
    """The normal-force tracking error, measured - lambda_d, while the contact is
    enabled."""
    t = logs["time"]
    j = slot.normal
    on = logs["contact_state"][:, slot.index] > 0.5
    error = np.where(on, logs["lambda_read"][:, j] - logs["lambda_d"][:, j], np.nan)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.plot(t, error, color="tab:red", lw=0.9, label="measured - lambda_d (enabled)")
    finite = error[np.isfinite(error)]
    if finite.size:   # the bulk of the error, not the touch-down spikes
        lo, hi = np.percentile(finite, [1, 99])
        pad = max(0.15 * (hi - lo), 1.0)
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_ylabel(f"{slot.name} error\nf_n, {_frame_name(slot)} [N]")


def _torque_axes(ax, station, logs, pipeline_cfg):
    t = logs["time"]
    ratio = np.abs(logs["joint_torque"]) / station.robot.effort[None, :]
    top = np.argsort(ratio.max(axis=0))[::-1][:4]
    for j in top:
        ax.plot(t, ratio[:, j], lw=0.8, label=station.robot.joint_names[j])
    # Last, on top, dashed and thicker: it coincides with one joint's line most of the time.
    ax.plot(t, ratio.max(axis=1), color="k", ls="--", lw=2.0, zorder=5,
            label="max over joints")
    if pipeline_cfg is not None and pipeline_cfg.controller.enabled:
        ax.axhline(pipeline_cfg.controller.torque_trigger_ratio, color="r", ls=":", lw=1.0,
                   label=f"trigger r = {pipeline_cfg.controller.torque_trigger_ratio}")
    ax.set_ylabel("|tau| / tau_max (measured)")
    ax.set_xlabel("time [s]")


def _imu_plot(out, scenario, logs, events, plt):
    t = logs["time"]
    fig, ax = plt.subplots(1, 1, figsize=(9, 4))
    ax.plot(t, sagittal_rate(logs), lw=0.8, label="gyro, world y (sagittal)")
    for e in scenario.timeline:
        if isinstance(e, ExternalPush):
            ax.axvspan(e.start_s, e.start_s + e.duration_s, color="red", alpha=0.2)
    ax.set_ylabel("gyro rate about world y [rad/s]")
    ax.set_xlabel("time [s]")
    _mark_events(ax, events)
    ax.legend(loc="best", fontsize=8)
    _save(fig, out / "imu.png", plt,
          f"{scenario.name}: sagittal angular velocity (red bands: external pushes)")
