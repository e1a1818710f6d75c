"""Live teleoperation: ``seiko-drake teleop SCENARIO.yaml`` (docs/teleop.md).

The scenario's station and SEIKO pipeline run with the scripted operator (its timeline)
replaced by a live one, :class:`~seiko_drake.systems.operator.MeshcatOperator`, whose
command state the session loop sets from an operator panel built with Meshcat's controls
(:class:`OperatorPanel`: sliders, buttons with key bindings, a gamepad). The scenario's
loads and ``!ExternalPush`` events stay.

The loop (:class:`TeleopSession`) advances the simulation in short chunks (10 ms of
simulated time: ``Simulator.AdvanceTo`` holds Python's GIL, and the panel is read between
chunks), paces it to a target real-time rate where the machine keeps up, and refreshes
the panel's readout. Commands take effect at chunk boundaries, which are multiples of
the 2 ms pipeline period: the loop advances to ``k dt - 1 us``, sets the command, and the
pipeline's update at ``k dt`` is the first to see it. :class:`SessionRecorder` turns the
sequence of commands into timeline events at those ticks (``!Velocity`` segments,
``!Contact`` at the tick of a toggle, ``!Push`` / ``!PushTo`` intervals,
``!ExternalPush``), so ``seiko-drake run DIR/session.yaml`` replays the session.

The readout is a set of inert Meshcat buttons whose labels are the text lines (a button's
label cannot be changed, so a changed line is deleted and added again, after the other
controls so the readout stays at the bottom of the panel). The operator sees the
pipeline's outputs only (the ReadModel's measured wrenches, the Retargeting's desired
ones and contact state, the QP diagnostics, the joint-torque sensor); ground truth is
used only for the fall check and the metrics written at the end.
"""
from __future__ import annotations

import copy
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from seiko_drake.diagram import BuiltScenario, build_scenario
from seiko_drake.errors import ConfigError
from seiko_drake.gc_policy import release_heap, settle_heap
from seiko_drake.layout import EffectorLayout
from seiko_drake.scenario import Scenario, dump_scenario
from seiko_drake.systems.operator import MeshcatOperator, OperatorCommand
from seiko_drake.timeline import (
    Contact, ExternalPush, Push, PushTo, Velocity, body_indices_for,
)

__all__ = ["TeleopConfig", "OperatorPanel", "SessionRecorder", "TeleopSession",
           "teleop_scenario", "run_teleop", "READOUT_PREFIX"]

#: The AdvanceTo target of a chunk is this much before its tick (see the module doc).
_BEFORE_TICK_S = 1e-6
#: Every readout line starts with this (the test client finds them by it).
READOUT_PREFIX = "| "


@dataclasses.dataclass
class TeleopConfig:
    """Settings of a session (the command line's options)."""
    realtime: float = 1.0          # target real-time rate; 0 = as fast as possible
    duration_s: float | None = None  # stop at this simulated time (None: at Stop)
    chunk_s: float = 0.01          # simulated time between two reads of the panel
    readout_period_s: float = 0.25  # wall time between two readout refreshes
    start_paused: bool = False
    torso_push_force_n: float = 40.0  # the push button: forward (+x world) on the torso
    torso_push_duration_s: float = 0.1
    push_time_constant_s: float = 0.5  # push toward a target, as !PushTo's defaults
    push_max_rate_n_per_s: float = 10.0
    gamepad_deadzone: float = 0.15


# -- the panel --------------------------------------------------------------------------

# (label, index in [w; v], decrement key, increment key)
_TWIST_AXES = (("vx [m/s]  S/W", 3, "KeyS", "KeyW"), ("vy [m/s]  D/A", 4, "KeyD", "KeyA"),
               ("vz [m/s]  F/R", 5, "KeyF", "KeyR"), ("wx [rad/s]  J/U", 0, "KeyJ", "KeyU"),
               ("wy [rad/s]  K/I", 1, "KeyK", "KeyI"), ("wz [rad/s]  L/O", 2, "KeyL", "KeyO"))
PAUSE = "Pause / resume  [Space]"
STEP = "Step 10 ms  [N]"
STOP = "Stop session"
ZERO = "Zero twist  [Z]"
CONTACT = "Toggle contact  [C]"
PUSH_RATE_ON = "Push at rate on/off  [P]"
PUSH_TARGET_ON = "Push to target on/off  [T]"
TORSO_PUSH = "Torso push  [B]"
PUSH_RATE = "push rate [N/s]  -/="
PUSH_TARGET = "push target [N]  [/]"
# Gamepad (standard mapping): A toggles the contact, LB / RB cycle the effector.
_PAD_CONTACT, _PAD_PREV, _PAD_NEXT = 0, 4, 5


def select_label(k: int, name: str) -> str:
    return f"Select {name}  [{k + 1}]"


@dataclasses.dataclass
class PanelInput:
    """What the panel reports at one poll (clicks since the previous poll)."""
    select: int | None = None      # effector index chosen (the last one clicked)
    twist: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(6))
    zero: bool = False
    contact_toggles: int = 0
    push_rate_toggles: int = 0
    push_target_toggles: int = 0
    push_rate: float = 0.0
    push_target: float = 0.0
    torso_push: bool = False
    pause_toggles: int = 0
    step: bool = False
    stop: bool = False


class OperatorPanel:
    """The operator's controls in a Meshcat (added on construction, read by :meth:`poll`)
    and the readout lines (:meth:`show`)."""

    def __init__(self, meshcat, layout: EffectorLayout, *, max_linear: float,
                 max_angular: float, max_push_rate: float, max_target: float,
                 deadzone: float = 0.15, torso_push_label: str = TORSO_PUSH):
        self.meshcat, self.layout = meshcat, layout
        self._max = np.array([max_angular] * 3 + [max_linear] * 3)
        self._deadzone = deadzone
        self._buttons: dict[str, int] = {}
        self.torso_push_label = torso_push_label
        m = meshcat
        m.DeleteAddedControls()
        for name, key in ((PAUSE, "Space"), (STEP, "KeyN"), (STOP, "")):
            self._button(name, key)
        self._select = [select_label(k, e) for k, e in enumerate(layout.names)]
        for k, label in enumerate(self._select):
            self._button(label, f"Digit{k + 1}" if k < 9 else "")
        for label, i, dec, inc in _TWIST_AXES:
            top = self._max[i]
            step = 0.005 if i >= 3 else 0.05
            m.AddSlider(label, -top, top, step, 0.0, dec, inc)
        self._button(ZERO, "KeyZ")
        self._button(CONTACT, "KeyC")
        m.AddSlider(PUSH_RATE, -max_push_rate, max_push_rate, 0.5, 0.0, "Minus", "Equal")
        m.AddSlider(PUSH_TARGET, 0.0, max_target, 1.0, min(30.0, max_target),
                    "BracketLeft", "BracketRight")
        self._button(PUSH_RATE_ON, "KeyP")
        self._button(PUSH_TARGET_ON, "KeyT")
        self._button(torso_push_label, "KeyB")
        self._shown: list[str] = []     # the readout lines shown
        self._lines: list[str] = []     # their controls' names (unique)
        self._pad_buttons = np.zeros(0)
        self.gamepad_seen = False

    def _button(self, name: str, key: str) -> None:
        self.meshcat.AddButton(name, key)
        self._buttons[name] = 0

    def _clicks(self, name: str) -> int:
        n = self.meshcat.GetButtonClicks(name)
        new, self._buttons[name] = n - self._buttons[name], n
        return max(0, new)

    def zero_twist(self) -> None:
        for label, *_ in _TWIST_AXES:
            self.meshcat.SetSliderValue(label, 0.0)

    def poll(self, selected: int) -> PanelInput:
        """Reads the controls (and the gamepad, if the browser reported one)."""
        m = self.meshcat
        p = PanelInput()
        for k, label in enumerate(self._select):
            if self._clicks(label):
                p.select = k
        p.zero = self._clicks(ZERO) > 0
        p.contact_toggles = self._clicks(CONTACT)
        p.push_rate_toggles = self._clicks(PUSH_RATE_ON)
        p.push_target_toggles = self._clicks(PUSH_TARGET_ON)
        p.torso_push = self._clicks(self.torso_push_label) > 0
        p.pause_toggles = self._clicks(PAUSE)
        p.step = self._clicks(STEP) > 0
        p.stop = self._clicks(STOP) > 0
        p.push_rate = float(m.GetSliderValue(PUSH_RATE))
        p.push_target = float(m.GetSliderValue(PUSH_TARGET))
        for label, i, *_ in _TWIST_AXES:
            p.twist[i] = float(m.GetSliderValue(label))
        self._poll_gamepad(p, selected)
        p.twist = np.clip(p.twist, -self._max, self._max)
        return p

    def _poll_gamepad(self, p: PanelInput, selected: int) -> None:
        pad = self.meshcat.GetGamepad()
        if pad.index is None:
            return
        self.gamepad_seen = True
        axes = np.zeros(4)
        a = np.asarray(pad.axes, dtype=float)[:4]
        axes[:len(a)] = np.where(np.abs(a) > self._deadzone, a, 0.0)
        # Left stick: forward / left (x, y); right stick: up (z) and yaw (wz). The
        # browser's y axes point down.
        pad_twist = np.zeros(6)
        pad_twist[3] = -axes[1] * self._max[3]
        pad_twist[4] = -axes[0] * self._max[4]
        pad_twist[5] = -axes[3] * self._max[5]
        pad_twist[2] = -axes[2] * self._max[2]
        p.twist += pad_twist
        values = np.asarray(pad.button_values, dtype=float)
        pressed = values > 0.5
        before = np.zeros(len(values), bool)
        n = min(len(self._pad_buttons), len(values))
        before[:n] = self._pad_buttons[:n] > 0.5
        edge = pressed & ~before
        self._pad_buttons = values
        ne = self.layout.count
        if len(edge) > _PAD_CONTACT and edge[_PAD_CONTACT]:
            p.contact_toggles += 1
        if len(edge) > _PAD_NEXT and edge[_PAD_NEXT]:
            p.select = (selected + 1) % ne
        if len(edge) > _PAD_PREV and edge[_PAD_PREV]:
            p.select = (selected - 1) % ne

    def show(self, lines: list[str]) -> None:
        """Replaces the readout lines (inert buttons; see the module doc)."""
        lines = [READOUT_PREFIX + s for s in lines]
        if lines == self._shown:
            return
        # Keep the order: from the first changed line on, delete and add again.
        first = next((i for i, (a, b) in enumerate(zip(lines, self._shown)) if a != b),
                     min(len(lines), len(self._shown)))
        self._shown = lines
        for name in self._lines[first:]:
            self.meshcat.DeleteButton(name, strict=False)
        kept = self._lines[:first]
        seen = set(kept)
        for name in lines[first:]:
            while name in seen:    # two equal lines would be one control
                name += " "
            seen.add(name)
            self.meshcat.AddButton(name)
            kept.append(name)
        self._lines = kept


# -- the recording ----------------------------------------------------------------------

class SessionRecorder:
    """The operator's commands, as (tick, command) at every tick the command changed,
    and their translation into exact timeline events (:meth:`events`)."""

    def __init__(self, layout: EffectorLayout, dt: float, push_body: str):
        self.layout, self.dt, self.push_body = layout, dt, push_body
        self.changes: list[tuple[int, OperatorCommand]] = []

    def note(self, tick: int, cmd: OperatorCommand) -> None:
        if self.changes and np.array_equal(self.changes[-1][1].pack(), cmd.pack()):
            return
        if self.changes and self.changes[-1][0] == tick:
            self.changes[-1] = (tick, cmd.copy())   # changed again before any update
        else:
            self.changes.append((tick, cmd.copy()))

    def events(self, end_tick: int) -> list:
        """Timeline events reproducing the commands over [0, end_tick dt], sorted by
        time. A command still on at ``end_tick`` ends one tick later, so that the
        replay's last log sample (at the end time) shows it too."""
        dt = self.dt
        segs = [(tick, (self.changes[i + 1][0] if i + 1 < len(self.changes) else end_tick),
                 cmd) for i, (tick, cmd) in enumerate(self.changes)]
        segs = [s for s in segs if s[1] > s[0] and s[0] < end_tick]
        events: list = []

        def runs(key):
            """Maximal runs of segments with an equal key (None = nothing to emit)."""
            out, cur = [], None
            for a, b, cmd in segs:
                k = key(cmd)
                if cur is not None and k == cur[2] and a == cur[1]:
                    cur[1] = b
                    continue
                if cur is not None and cur[2] is not None:
                    out.append(tuple(cur))
                cur = [a, b, k]
            if cur is not None and cur[2] is not None:
                out.append(tuple(cur))
            return out

        def end_of(b):
            return (b + 1 if b >= end_tick else b) * dt

        for k, e in enumerate(self.layout.names):
            def twist(cmd, k=k):
                v = tuple(float(x) for x in cmd.velocity[k])
                return v if any(x != 0.0 for x in v) else None
            for a, b, v in runs(twist):
                events.append(Velocity(effector=e, start_s=a * dt, end_s=end_of(b),
                                       twist=list(v)))

            def push(cmd, k=k):
                if cmd.push_mode[k] <= 0.5:
                    return None
                if cmd.push_to[k] > 0.5:
                    return ("to", float(cmd.push_target[k]), cmd.push_time_constant_s,
                            cmd.push_max_rate)
                return ("rate", float(cmd.push_rate[k]))
            for a, b, p in runs(push):
                start, end = a * dt, end_of(b)
                if p[0] == "to":
                    events.append(PushTo(effector=e, start_s=start, end_s=end, target_n=p[1],
                                         time_constant_s=p[2], max_rate_n_per_s=p[3]))
                else:
                    events.append(Push(effector=e, start_s=start, end_s=end,
                                       force_rate_n_per_s=p[1]))
            last = -1.0
            for a, _, cmd in segs:
                d = float(cmd.contact_desired[k])
                if d != last and d >= 0.0:
                    events.append(Contact(effector=e, time_s=a * dt, enable=d > 0.5))
                last = d
        seen = set()
        for _, _, cmd in segs:
            key = (cmd.ext_start_s, cmd.ext_duration_s, tuple(cmd.ext_force))
            if cmd.ext_duration_s > 0 and key not in seen:
                seen.add(key)
                events.append(ExternalPush(body=self.push_body, start_s=cmd.ext_start_s,
                                           duration_s=cmd.ext_duration_s,
                                           force=[float(x) for x in cmd.ext_force]))
        return sorted(events, key=lambda ev: getattr(ev, "start_s", getattr(ev, "time_s", 0.0)))


# -- the session ------------------------------------------------------------------------

def teleop_scenario(scenario: Scenario) -> tuple[Scenario, list]:
    """The scenario a teleop session runs: the same station and pipeline, the timeline
    reduced to its ``!ExternalPush`` events (the live operator replaces the rest).
    Returns it and the dropped events."""
    if not scenario.pipeline.enabled:
        raise ConfigError(f"scenario {scenario.name!r}: teleop needs the SEIKO pipeline "
                          "(pipeline.enabled: true)")
    s = copy.deepcopy(scenario)
    kept: list = [e for e in s.timeline if isinstance(e, ExternalPush)]
    dropped = [e for e in s.timeline if not isinstance(e, ExternalPush)]
    s.timeline = kept
    return s, dropped


class TeleopSession:
    """One live session: the Diagram with the operator, the simulator, the panel and the
    recorder. :meth:`run` is the whole loop; :meth:`poll`, :meth:`advance` and
    :meth:`refresh_readout` are its steps (tests drive them one by one)."""

    def __init__(self, scenario: Scenario, meshcat, config: TeleopConfig | None = None):
        self.config = cfg = TeleopConfig() if config is None else config
        self.scenario, self.dropped = teleop_scenario(scenario)
        self.meshcat = meshcat
        self.dt = dt = self.scenario.pipeline.period_s
        self.chunk_ticks = int(round(cfg.chunk_s / dt))
        if self.chunk_ticks < 1 or abs(self.chunk_ticks * dt - cfg.chunk_s) > 1e-9:
            raise ConfigError(f"teleop chunk_s = {cfg.chunk_s} must be a multiple of the "
                              f"pipeline period {dt}")
        if not (math.isfinite(cfg.realtime) and cfg.realtime >= 0):
            raise ConfigError(f"--realtime must be a finite rate >= 0, got {cfg.realtime}")
        self._external = list(self.scenario.timeline)

        def make_operator(station):
            lay = EffectorLayout.from_robot(station.robot)
            self._push_body = station.robot.torso_body
            idx = body_indices_for(self._external, station.plant)
            return MeshcatOperator(
                layout=lay, body_index=station.plant.GetBodyByName(self._push_body).index(),
                external_pushes=self._external, body_indices=idx,
                nq=station.plant.num_positions())

        self.built: BuiltScenario = build_scenario(self.scenario, meshcat=meshcat,
                                                   command_source=make_operator)
        self.operator: MeshcatOperator = self.built.timeline
        self.layout = lay = self.built.layout
        self.simulator = Simulator(self.built.diagram)
        self.simulator.Initialize()
        settle_heap()   # warm-up done: later GC passes skip the long-lived heap
        root = self.simulator.get_mutable_context()
        self._op_ctx = self.operator.GetMyMutableContextFromRoot(root)
        st = self.built.station
        self._plant_ctx = st.plant_context(root)
        self.h0 = st.base_height(self._plant_ctx)
        self._loads = st.pending_load_events()
        rt_cfg = self.scenario.pipeline.retargeting
        cmd_cfg, push_cfg = rt_cfg.command, rt_cfg.push
        self.panel = OperatorPanel(
            meshcat, lay, max_linear=cmd_cfg.max_linear_velocity,
            max_angular=cmd_cfg.max_angular_velocity, max_push_rate=push_cfg.max_rate,
            max_target=rt_cfg.hand_normal_max, deadzone=cfg.gamepad_deadzone,
            torso_push_label=f"Torso push {cfg.torso_push_force_n:g} N  [B]")
        self.recorder = SessionRecorder(lay, dt, self._push_body)
        self.command = OperatorCommand.idle(lay.count)
        self.command.push_time_constant_s = cfg.push_time_constant_s
        self.command.push_max_rate = cfg.push_max_rate_n_per_s
        self.selected = lay.index("left_hand") if "left_hand" in lay.names else 0
        self.tick = 0
        self.paused = cfg.start_paused
        self.stopped = False
        self.stop_reason: str | None = None
        self.error: str | None = None
        self.fell_at: float | None = None
        self.min_height, self.max_tilt = self.h0, 0.0
        self.actions = 0
        self._run_wall = 0.0                   # wall time spent running (not paused)
        self._run_t0: float | None = None
        self._pace_ref: tuple[float, float] | None = None
        self._rate_window: list[tuple[float, float]] = []
        self._last_readout = -math.inf
        self.max_torque_ratio_seen = 0.0
        self._commit()

    # -- time ------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.tick * self.dt

    @property
    def end_tick(self) -> int | None:
        d = self.config.duration_s
        return None if d is None else int(math.floor(d / self.dt + 1e-9))

    # -- commands --------------------------------------------------------------------------
    def _commit(self) -> None:
        """Sets the operator's command for the ticks from ``self.tick`` on."""
        self.operator.set_command(self._op_ctx, self.command)
        self.recorder.note(self.tick, self.command)

    def _contact_state(self) -> np.ndarray:
        rt = self.built.pipeline.retargeting
        root = self.simulator.get_context()
        return rt.GetOutputPort("contact_state").Eval(rt.GetMyContextFromRoot(root))

    def apply(self, p: PanelInput) -> None:
        """Turns one poll of the panel into the command state (and the session flags)."""
        c = self.command
        ne = self.layout.count
        if p.select is not None and p.select != self.selected:
            self.selected = p.select
            self.panel.zero_twist()
            p.twist = np.zeros(6)
            self.actions += 1
        if p.zero:
            self.panel.zero_twist()
            p.twist = np.zeros(6)
        k = self.selected
        c.velocity = np.zeros((ne, 6))
        c.velocity[k] = p.twist
        if p.contact_toggles % 2:
            enabled = self._contact_state()[k] > 0.5
            current = c.contact_desired[k] if c.contact_desired[k] >= 0 else float(enabled)
            c.contact_desired[k] = 0.0 if current > 0.5 else 1.0
            self.actions += 1
        for toggles, to in ((p.push_rate_toggles, 0.0), (p.push_target_toggles, 1.0)):
            if toggles % 2:
                on = c.push_mode[k] > 0.5 and c.push_to[k] == to
                c.push_mode[k] = 0.0 if on else 1.0
                c.push_to[k] = to
                self.actions += 1
        c.push_rate[k] = p.push_rate
        c.push_target[k] = p.push_target
        if p.torso_push:
            if not (c.ext_duration_s > 0 and self.time < c.ext_start_s + c.ext_duration_s):
                c.ext_start_s = self.time
                c.ext_duration_s = self.config.torso_push_duration_s
                c.ext_force = np.array([self.config.torso_push_force_n, 0.0, 0.0])
                self.actions += 1
        if p.pause_toggles % 2:
            self.paused = not self.paused
            self._pace_ref = None
            self._rate_window.clear()
            if self.paused:
                self._clock_stop()
        if p.stop:
            self.stopped, self.stop_reason = True, "stop button"
        self._commit()

    def poll(self) -> PanelInput:
        """Reads the panel and applies it; a Stop ends the session with the command as
        it was (the recording then ends with what the last chunk ran)."""
        p = self.panel.poll(self.selected)
        if p.stop:
            self.stopped, self.stop_reason = True, "stop button"
            return p
        self.apply(p)
        return p

    # -- simulation ------------------------------------------------------------------------
    def advance(self) -> bool:
        """Advances one chunk (to the next command tick); False when the session ends
        (duration reached, fall, simulator error)."""
        end = self.end_tick
        k_next = self.tick + self.chunk_ticks
        if end is not None:
            k_next = min(k_next, end)
        target = k_next * self.dt - _BEFORE_TICK_S
        if self._run_t0 is None:
            self._run_t0 = time.perf_counter()
        try:
            while self._loads and self._loads[0][0] <= target:
                t_load, body, mass = self._loads.pop(0)
                self.simulator.AdvanceTo(max(self.simulator.get_context().get_time(), t_load))
                self.built.station.attach_load(self._plant_ctx, body, mass)
            self.simulator.AdvanceTo(target)
        except (RuntimeError, ValueError) as e:
            t = self.simulator.get_context().get_time()
            self.error = f"{type(e).__name__} at t = {t:.3f} s: {e}"
            self.stopped, self.stop_reason = True, "simulator error"
            return False
        self.tick = k_next
        st = self.built.station
        self._plant_ctx = st.plant_context(self.simulator.get_mutable_context())
        h, tilt = st.base_height(self._plant_ctx), st.base_tilt(self._plant_ctx)
        self.min_height, self.max_tilt = min(self.min_height, h), max(self.max_tilt, tilt)
        fall = self.scenario.fall
        if self.h0 - h > fall.base_drop_m or tilt > math.radians(fall.base_tilt_deg):
            self.fell_at = self.time
            self.stopped, self.stop_reason = True, "fall"
            return False
        if end is not None and self.tick >= end:
            self.stopped, self.stop_reason = True, "duration"
            return False
        return True

    def _clock_stop(self) -> None:
        if self._run_t0 is not None:
            self._run_wall += time.perf_counter() - self._run_t0
            self._run_t0 = None

    @property
    def running_wall_s(self) -> float:
        """Wall time while running (advancing and pacing; pauses excluded)."""
        extra = 0.0 if self._run_t0 is None else time.perf_counter() - self._run_t0
        return self._run_wall + extra

    def finish(self) -> None:
        """The last AdvanceTo, to the final tick itself (as run_scenario's to its
        duration)."""
        self._clock_stop()
        release_heap()
        if self.simulator.get_context().get_time() > self.time + 1e-9:
            return     # interrupted inside a chunk (Ctrl-C): the logs run past the record
        if self.error is None:
            try:
                self.simulator.AdvanceTo(self.time)
            except (RuntimeError, ValueError) as e:
                self.error = f"{type(e).__name__} at t = {self.time:.3f} s: {e}"

    def _pace(self) -> None:
        """Sleeps so that simulated time runs at ``realtime`` x wall time, where the
        machine keeps up (a lag is not made up afterwards)."""
        now = time.perf_counter()
        self._rate_window.append((now, self.time))
        while len(self._rate_window) > 2 and now - self._rate_window[0][0] > 1.0:
            self._rate_window.pop(0)
        r = self.config.realtime
        if r <= 0:
            return
        if self._pace_ref is None:
            self._pace_ref = (now, self.time)
            return
        w0, s0 = self._pace_ref
        due = w0 + (self.time - s0) / r
        if due > now:
            time.sleep(due - now)
        elif now - due > 0.1:
            self._pace_ref = (now, self.time)   # behind: run as fast as it can

    def realtime_factor(self) -> float | None:
        """Achieved rate over the last second of running wall time."""
        w = self._rate_window
        if len(w) < 2 or w[-1][0] <= w[0][0]:
            return None
        return (w[-1][1] - w[0][1]) / (w[-1][0] - w[0][0])

    # -- the readout -----------------------------------------------------------------------
    def readout(self) -> dict:
        """What the operator sees (pipeline outputs and sensors), as numbers."""
        p = self.built.pipeline
        root = self.simulator.get_context()
        rt, ctrl, read = p.retargeting, p.controller, p.read_model
        rt_ctx = rt.GetMyContextFromRoot(root)
        cs = rt.GetOutputPort("contact_state").Eval(rt_ctx)
        lam_d = rt.GetOutputPort("lambda_d").Eval(rt_ctx)
        read_ctx = read.GetMyContextFromRoot(root)
        from seiko_drake.systems.controller import DIAGNOSTICS_NAMES as CTRL_DIAG
        rt_d = rt.GetOutputPort("diagnostics").Eval(rt_ctx)
        ct_d = ctrl.GetOutputPort("diagnostics").Eval(ctrl.GetMyContextFromRoot(root))
        failures = int(rt_d[list(rt.diagnostics_names).index("qp_num_failures")]) + \
            int(ct_d[list(CTRL_DIAG).index("qp_num_failures")])
        st = self.built.station
        tau = self.built.station_system.GetOutputPort("joint_torque").Eval(
            self.built.station_system.GetMyContextFromRoot(root))
        ratio = float(np.max(np.abs(tau) / st.robot.effort))
        self.max_torque_ratio_seen = max(self.max_torque_ratio_seen, ratio)
        ne = self.layout.count
        effectors = {}
        for slot in self.layout:
            k = slot.index
            w = read.GetOutputPort(f"wrench_{slot.name}").Eval(read_ctx)
            effectors[slot.name] = {
                "enabled": bool(cs[k] > 0.5), "disabling": bool(cs[ne + k] > 0.5),
                "pushing": bool(cs[2 * ne + k] > 0.5),
                "measured_n": float(w[-1]), "desired_n": float(lam_d[slot.normal])}
        return {"time_s": self.time, "realtime_factor": self.realtime_factor(),
                "paused": self.paused, "selected": self.layout.names[self.selected],
                "effectors": effectors, "qp_failures": failures,
                "torque_ratio": ratio, "max_torque_ratio": self.max_torque_ratio_seen}

    def readout_lines(self, r: dict | None = None) -> list[str]:
        r = self.readout() if r is None else r
        state = ("STOPPED" if self.stopped else "PAUSED" if self.paused else "RUNNING")
        rate = r["realtime_factor"]
        target = self.config.realtime
        lines = [f"{state}  t {r['time_s']:.2f} s  "
                 + (f"{rate:.2f}x real time" if rate is not None else "-- x real time")
                 + (f" (target {target:g}x)" if target > 0 else " (as fast as possible)")]
        c = self.command
        for slot in self.layout:
            e = r["effectors"][slot.name]
            k = slot.index
            mark = ">" if k == self.selected else " "
            state = ("disabling" if e["disabling"] else "contact" if e["enabled"]
                     else "free")
            if e["pushing"]:
                state += " pushing"
            req = {1.0: " (enable requested)", 0.0: " (disable requested)"}.get(
                float(c.contact_desired[k]), "")
            if (c.contact_desired[k] > 0.5) == e["enabled"] or c.contact_desired[k] < 0:
                req = ""
            if c.push_mode[k] > 0.5:
                req += (f" (push to {c.push_target[k]:g} N)" if c.push_to[k] > 0.5
                        else f" (push {c.push_rate[k]:g} N/s)")
            lines.append(f"{mark}{slot.name}: {state}{req}  Fn {e['measured_n']:.1f} / "
                         f"{e['desired_n']:.1f} N")
        lines.append(f"QP failures {r['qp_failures']}  torque ratio {r['torque_ratio']:.2f}"
                     f" (max {r['max_torque_ratio']:.2f})")
        if self.panel.gamepad_seen:
            lines.append("gamepad: sticks = twist, A = contact, LB/RB = effector")
        return lines

    def refresh_readout(self, force: bool = False) -> None:
        now = time.perf_counter()
        if force or now - self._last_readout >= self.config.readout_period_s:
            self._last_readout = now
            self.panel.show(self.readout_lines())

    # -- the loop --------------------------------------------------------------------------
    def run(self, *, on_start=None) -> None:
        """Polls, advances, paces and shows until Stop, the duration, a fall or an error
        (Ctrl-C stops it too)."""
        self.refresh_readout(force=True)
        if on_start is not None:
            on_start(self)
        try:
            while not self.stopped:
                p = self.poll()
                if self.stopped:
                    break
                if self.paused and not p.step:
                    self.refresh_readout()
                    time.sleep(0.02)
                    continue
                if not self.advance():
                    break
                if self.paused:        # a single step
                    self._clock_stop()
                else:
                    self._pace()
                self.refresh_readout()
        except KeyboardInterrupt:
            self.stopped, self.stop_reason = True, "interrupted"
        self.finish()
        self.refresh_readout(force=True)

    # -- results ---------------------------------------------------------------------------
    def session_scenario(self) -> Scenario:
        """The scenario that replays this session (``seiko-drake run``)."""
        s = copy.deepcopy(self.scenario)
        s.timeline = list(self._external) + self.recorder.events(self.tick)
        s.duration_s = self.time if self.tick > 0 else self.dt
        s.description = (f"Teleop session of {self.scenario.name!r} recorded by "
                         f"seiko-drake teleop ({self.actions} operator actions); "
                         "replay: seiko-drake run session.yaml")
        return s

    def results(self) -> tuple[dict, dict]:
        """(metrics, logs) of the session: run's metrics (for the recorded scenario) and
        a ``teleop`` section."""
        from seiko_drake.logs import collect_logs
        from seiko_drake.run import LoopOutcome
        from seiko_drake.run_metrics import run_metrics
        root = self.simulator.get_context()
        built = dataclasses.replace(self.built, scenario=self.session_scenario())
        logs = collect_logs(built, root)
        outcome = LoopOutcome(t=self.time, wall=self.running_wall_s, error=self.error,
                              fell_at=self.fell_at, h0=self.h0, min_height=self.min_height,
                              max_tilt=self.max_tilt)
        metrics = run_metrics(built, root, logs, outcome)
        r = self.readout()
        metrics["teleop"] = {
            "stop_reason": self.stop_reason,
            "realtime_target": self.config.realtime,
            "realtime_factor": (self.time / self.running_wall_s
                                if self.running_wall_s > 0 else None),
            "operator_actions": self.actions,
            "command_changes": len(self.recorder.changes),
            "events_recorded": len(self.session_scenario().timeline) - len(self._external),
            "dropped_scenario_events": len(self.dropped),
            "gamepad_seen": self.panel.gamepad_seen,
            "final_readout": r,
        }
        return metrics, logs

    def write(self, out: str | Path, metrics: dict, logs: dict) -> None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "session.yaml").write_text(dump_scenario(self.session_scenario()))
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        np.savez_compressed(out / "logs.npz", **logs)


def run_teleop(scenario: Scenario, *, port: int | None = None, host: str = "localhost",
               config: TeleopConfig | None = None, record_dir: str | Path | None = None,
               on_start=None, print_fn=print) -> dict:
    """Serves the panel, runs the session until it ends and returns its metrics (with
    ``record_dir``: also writes session.yaml, metrics.json and logs.npz there)."""
    from pydrake.geometry import Meshcat, MeshcatParams
    params = MeshcatParams(host=host)
    if port is not None:
        params.port = port
    meshcat = Meshcat(params)
    # From behind the robot, on its left: a front view would look through the props (a
    # wall in front of the hands) and hide what the operator drives.
    meshcat.SetCameraPose(np.array([-0.6, 2.1, 1.5]), np.array([0.35, 0.0, 0.8]))
    session = TeleopSession(scenario, meshcat, config)
    if session.dropped:
        print_fn(f"teleop: the live operator replaces {len(session.dropped)} scripted "
                 "event(s) of the scenario's timeline (its external pushes and loads stay)")
    print_fn(f"teleop: Meshcat at {meshcat.web_url()}  (keys: docs/teleop.md)")
    session.run(on_start=on_start)
    metrics, logs = session.results()
    if record_dir is not None:
        session.write(record_dir, metrics, logs)
    return metrics
