"""Simulate a scenario's Diagram and write the run's outputs.

The Diagram is built by :mod:`seiko_drake.diagram`; this module runs it (in chunks, with
scheduled load events, fall detection and a progress bar), then gathers the logs
(:mod:`seiko_drake.logs`), the metrics (:mod:`seiko_drake.run_metrics`) and the plots
(:mod:`seiko_drake.plots`).

Outputs of ``run_scenario(..., record_dir=DIR)``:
``DIR/metrics.json``, ``DIR/config.yaml`` (the effective scenario), ``DIR/logs.npz``
(sensor signals, SEIKO signals and ground truth, one row per log sample; see
:data:`seiko_drake.logs.LOG_DESCRIPTIONS`), ``DIR/*.png`` plots and ``DIR/replay.html``
(a self-contained Meshcat replay that needs no server).

``build_scenario``, ``graphviz``, ``BuiltScenario``, ``StepTimer``, ``SENSOR_LOGS`` and
``LOG_DESCRIPTIONS`` are re-exported here from the modules that define them.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from seiko_drake.diagram import BuiltScenario, StepTimer, build_scenario, graphviz
from seiko_drake.gc_policy import release_heap, settle_heap
from seiko_drake.logs import LOG_DESCRIPTIONS, SENSOR_LOGS, collect_logs
from seiko_drake.plots import write_plots
from seiko_drake.run_metrics import run_metrics
from seiko_drake.scenario import Scenario, dump_scenario
from seiko_drake.views import set_default_camera, set_page_title

__all__ = [
    "run_scenario", "LoopOutcome", "LoopState", "start_loop", "build_scenario", "graphviz",
    "BuiltScenario", "StepTimer", "SENSOR_LOGS", "LOG_DESCRIPTIONS",
]

#: Simulated seconds between two checks of the robot (fall, progress bar).
_CHUNK_S = 0.05


@dataclass
class LoopOutcome:
    """What the simulation loop saw: where it stopped and the base's extremes."""
    t: float                  # simulated time reached [s]
    wall: float               # wall-clock time of the loop [s]
    error: str | None         # the simulator's error that stopped the run, if any
    fell_at: float | None     # time the fall was detected [s] (the loop stops there)
    h0: float                 # initial base height [m]
    min_height: float         # lowest base height seen at a check [m]
    max_tilt: float           # largest base tilt seen at a check [rad]


def _progress_bar(scenario: Scenario, duration: float):
    from tqdm import tqdm
    return tqdm(total=duration, unit="sim s", desc=scenario.name,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")


class _ProgressCallback:
    """A bar-like object (``update(dt)``, ``close()``) calling ``fn(t, duration)``."""

    def __init__(self, fn: typing.Callable[[float, float], None], duration: float):
        self._fn, self._duration, self._t = fn, duration, 0.0

    def update(self, dt: float) -> None:
        self._t += dt
        self._fn(self._t, self._duration)

    def close(self) -> None:
        pass


@dataclass
class LoopState:
    """Where :func:`_simulate`'s loop is, to resume it (the fault campaign's branches,
    :mod:`seiko_drake.branching`): the last chunk end passed, the load events not yet
    attached and the outcome so far. A pause (``pause_s``) between two chunk ends keeps
    the chunk grid (and so the fall checks) of an uninterrupted run."""
    t: float
    events: list
    outcome: LoopOutcome

    def copy(self) -> "LoopState":
        return LoopState(self.t, list(self.events), dataclasses.replace(self.outcome))


def start_loop(built: BuiltScenario, simulator) -> LoopState:
    """The loop state at the start of a run (the base's initial height)."""
    plant_ctx = built.station.plant_context(simulator.get_mutable_context())
    h0 = built.station.base_height(plant_ctx)
    o = LoopOutcome(t=0.0, wall=0.0, error=None, fell_at=None, h0=h0, min_height=h0,
                    max_tilt=0.0)
    return LoopState(0.0, built.station.pending_load_events(), o)


def _simulate(built: BuiltScenario, simulator, duration: float, bar, *,
              loop: LoopState | None = None, pause_s: float | None = None) -> LoopOutcome:
    """Advances ``simulator`` to ``duration`` in chunks; attaches the station's loads at
    their times; stops early on a fall or a simulator error (keeping what was logged).
    ``loop``: resume that loop state (updated in place; default: a new run); ``pause_s``:
    stop there (the simulator's time; no fall check) if it comes before ``duration``."""
    scenario, station = built.scenario, built.station
    root = simulator.get_mutable_context()
    fall = scenario.fall
    loop = loop if loop is not None else start_loop(built, simulator)
    o, events = loop.outcome, loop.events
    wall0 = time.perf_counter()
    t, pause = loop.t, False
    while t < duration - 1e-12:
        t_next = min(duration, t + _CHUNK_S)
        if t_next > duration - 1e-9:
            t_next = duration   # not 1e-16 short of it (t sums chunks): the last sample
        if events and events[0][0] <= t_next:
            t_next = max(t, events[0][0])
        pause = pause_s is not None and pause_s < t_next
        try:
            simulator.AdvanceTo(pause_s if pause else t_next)
        except (RuntimeError, ValueError) as e:
            # Keep what was logged up to here: the outputs are written, the error reported.
            o.error = f"{type(e).__name__} at t = {root.get_time():.3f} s: {e}"
            t = root.get_time()
            break
        if pause:
            break   # (resumed by a call with this loop: on to t_next)
        while events and events[0][0] <= t_next + 1e-12:
            _, body, mass = events.pop(0)
            station.attach_load(station.plant_context(root), body, mass)
        if bar is not None:
            bar.update(t_next - t)
        t = t_next
        plant_ctx = station.plant_context(root)  # (the MuJoCo station's is a copy)
        h = station.base_height(plant_ctx)
        tilt = station.base_tilt(plant_ctx)
        o.min_height, o.max_tilt = min(o.min_height, h), max(o.max_tilt, tilt)
        if o.h0 - h > fall.base_drop_m or tilt > math.radians(fall.base_tilt_deg):
            o.fell_at = t
            break  # nothing useful happens after a fall
    loop.t = t
    o.t = pause_s if pause and pause_s is not None else t
    o.wall += time.perf_counter() - wall0
    return o


def _write_outputs(out: Path, built: BuiltScenario, metrics: dict, logs: dict,
                   meshcat) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    (out / "config.yaml").write_text(dump_scenario(built.scenario))
    np.savez_compressed(out / "logs.npz", **logs)
    write_plots(out, built, logs, metrics)
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        (out / "replay.html").write_text(set_page_title(meshcat.StaticHtml(),
                                                        built.scenario.name))


def run_scenario(scenario: Scenario, *, meshcat=None, record_dir: str | Path | None = None,
                 progress: bool = True, duration_s: float | None = None,
                 replay: bool = True,
                 sim_progress: typing.Callable[[float, float], None] | None = None) -> dict:
    """Simulates the scenario and returns its metrics (also written to record_dir, with
    the logs, plots and, if ``replay``, a Meshcat ``replay.html``). ``sim_progress``
    (without ``progress``): called with (simulated time, duration) as the run advances
    (a campaign's trial reports its progress so, :mod:`seiko_drake.trial_progress`)."""
    if record_dir is not None and meshcat is None and replay:
        # Only for replay.html: Meshcat.StaticHtml needs a Meshcat, and pydrake's always
        # runs a server. Bind it to loopback on an ephemeral port (not 7000+, the live
        # view's) and drop its "listening" log line: nobody is meant to connect.
        import logging
        from pydrake.geometry import Meshcat, MeshcatParams
        drake_log, level = logging.getLogger("drake"), logging.getLogger("drake").level
        drake_log.setLevel(logging.WARNING)
        try:
            meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
        finally:
            drake_log.setLevel(level)
    built = build_scenario(scenario, meshcat=meshcat)
    if meshcat is not None:
        # Looking at the pelvis from the open side of the props (seiko_drake.views).
        set_default_camera(meshcat, built)
    duration = float(duration_s if duration_s is not None else scenario.duration_s)

    simulator = Simulator(built.diagram)
    simulator.Initialize()
    settle_heap()   # warm-up done: later GC passes skip the long-lived heap (gc_policy)
    if meshcat is not None and record_dir is not None:
        meshcat.StartRecording(frames_per_second=1.0 / scenario.publish_period_s,
                               set_visualizations_while_recording=True)
    bar: typing.Any = _progress_bar(scenario, duration) if progress else None
    if bar is None and sim_progress is not None:
        bar = _ProgressCallback(sim_progress, duration)
    try:
        outcome = _simulate(built, simulator, duration, bar)
    finally:
        release_heap()
    if bar is not None:
        bar.close()

    root = simulator.get_mutable_context()
    logs = collect_logs(built, root)
    metrics = run_metrics(built, root, logs, outcome)
    if record_dir is not None:
        _write_outputs(Path(record_dir), built, metrics, logs, meshcat)
    return metrics
