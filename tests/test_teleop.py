"""Live teleoperation (seiko_drake.teleop): the operator system, the panel, the recording
and its exact replay, and a headless session driven over Meshcat's websocket."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seiko_drake.layout import default_layout

ROOT = Path(__file__).resolve().parents[1]
DT = 0.002


def _meshcat():
    import logging
    from pydrake.geometry import Meshcat, MeshcatParams
    logging.getLogger("drake").setLevel(logging.WARNING)
    return Meshcat(MeshcatParams(host="localhost", port=0))


def _inject(meshcat, **msg):
    import umsgpack
    meshcat._InjectWebsocketMessage(umsgpack.packb(msg))


# -- the operator system and the recorder (no simulation) -------------------------------

def _command_sequence(ne):
    """(tick, command) changes exercising every kind of command."""
    from seiko_drake.systems.operator import OperatorCommand
    c = OperatorCommand.idle(ne)
    seq = [(0, c.copy())]

    def at(tick, **changes):
        c = seq[-1][1].copy()
        for name, value in changes.items():
            getattr(c, name)[value[0]] = value[1]
        seq.append((tick, c))
    at(5, velocity=(2, np.array([0, 0, 0, 0.04, 0.0, 0.0])))
    at(9, velocity=(2, np.array([0.1, 0, 0, 0.04, -0.02, 0.0])))
    at(14, velocity=(2, np.zeros(6)), contact_desired=(2, 1.0))
    at(15, push_mode=(2, 1.0), push_rate=(2, 3.5))
    at(21, push_rate=(2, -2.0))
    at(24, push_to=(2, 1.0), push_target=(2, 30.0))
    at(30, contact_desired=(3, 0.0), velocity=(3, np.array([0, 0, 0.2, 0, 0, 0.01])))
    c = seq[-1][1].copy()
    c.ext_start_s, c.ext_duration_s, c.ext_force = 32 * DT, 0.01, np.array([40.0, 0, 0])
    seq.append((32, c))
    at(36, push_mode=(2, 0.0), contact_desired=(2, 0.0))
    return seq


def test_recorded_timeline_gives_the_operators_outputs_exactly():
    from pydrake.multibody.tree import BodyIndex
    from seiko_drake.systems.operator import MeshcatOperator
    from seiko_drake.teleop import SessionRecorder
    from seiko_drake.timeline import CommandTimeline
    lay = default_layout()
    seq = _command_sequence(lay.count)
    rec = SessionRecorder(lay, DT, "torso_2_link")
    for tick, cmd in seq:
        rec.note(tick, cmd)
    end = 40
    events = rec.events(end)
    kinds = sorted({type(e).__name__ for e in events})
    assert kinds == ["Contact", "ExternalPush", "Push", "PushTo", "Velocity"], kinds
    op = MeshcatOperator(layout=lay, body_index=BodyIndex(7))
    tl = CommandTimeline(events, body_indices={"torso_2_link": BodyIndex(7)}, layout=lay)
    op_ctx, tl_ctx = op.CreateDefaultContext(), tl.CreateDefaultContext()
    lam = np.linspace(0.0, 50.0, lay.wrench_size)
    op.GetInputPort("lambda_d").FixValue(op_ctx, lam)
    tl.GetInputPort("lambda_d").FixValue(tl_ctx, lam)
    current = 0
    for tick in range(end + 1):
        while current + 1 < len(seq) and seq[current + 1][0] <= tick:
            current += 1
        op.set_command(op_ctx, seq[current][1])
        # the update times of a simulation are k dt up to rounding
        t = tick * DT * (1 + 1e-15 * (-1) ** tick)
        op_ctx.SetTime(t)
        tl_ctx.SetTime(t)
        for port in ("velocity_command", "contact_desired", "push_mode", "push_force_rate"):
            a = op.GetOutputPort(port).Eval(op_ctx)
            b = tl.GetOutputPort(port).Eval(tl_ctx)
            assert np.array_equal(a, b), (tick, port, a, b)
        fa = op.GetOutputPort("applied_spatial_force").Eval(op_ctx)
        fb = tl.GetOutputPort("applied_spatial_force").Eval(tl_ctx)
        assert len(fa) == len(fb) == (1 if 32 <= tick < 37 else 0), tick
        for x, y in zip(fa, fb):
            assert x.body_index == y.body_index
            assert np.array_equal(x.F_Bq_W.get_coeffs(), y.F_Bq_W.get_coeffs())


def test_operator_rejects_a_non_finite_command():
    from seiko_drake.errors import ConfigError
    from seiko_drake.systems.operator import MeshcatOperator, OperatorCommand
    lay = default_layout()
    op = MeshcatOperator(layout=lay)
    ctx = op.CreateDefaultContext()
    c = OperatorCommand.idle(lay.count)
    c.velocity[2, 3] = np.nan
    with pytest.raises(ConfigError, match="finite"):
        op.set_command(ctx, c)
    assert np.array_equal(op.GetOutputPort("velocity_command").Eval(ctx),
                          np.zeros(6 * lay.count))
    x = OperatorCommand.idle(lay.count)
    x.push_target[1] = 12.5
    x.ext_force = np.array([1.0, 2.0, 3.0])
    assert np.array_equal(OperatorCommand.unpack(x.pack(), lay.count).pack(), x.pack())


# -- the panel (messages injected as the browser would send them) -----------------------

def test_panel_reads_sliders_buttons_and_the_gamepad():
    from seiko_drake import teleop as T
    lay = default_layout()
    m = _meshcat()
    panel = T.OperatorPanel(m, lay, max_linear=0.2, max_angular=1.0, max_push_rate=10.0,
                            max_target=150.0)
    p = panel.poll(selected=0)
    assert p.select is None and not p.stop and np.array_equal(p.twist, np.zeros(6))
    _inject(m, type="button", name=T.select_label(2, "left_hand"))
    _inject(m, type="slider", name="vx [m/s]  S/W", value=0.05)
    _inject(m, type="slider", name="wz [rad/s]  L/O", value=5.0)   # clipped by the slider
    _inject(m, type="button", name=T.CONTACT)
    _inject(m, type="button", name=T.CONTACT)
    _inject(m, type="button", name=T.PUSH_TARGET_ON)
    _inject(m, type="slider", name=T.PUSH_TARGET, value=42.0)
    _inject(m, type="button", name=T.PAUSE)
    p = panel.poll(selected=0)
    assert p.select == 2 and p.contact_toggles == 2 and p.push_target_toggles == 1
    assert p.twist[3] == pytest.approx(0.05) and p.twist[2] == pytest.approx(1.0)
    assert p.push_target == 42.0 and p.pause_toggles == 1
    p = panel.poll(selected=2)          # clicks are counted once
    assert p.select is None and p.contact_toggles == 0 and p.twist[3] == pytest.approx(0.05)
    # A gamepad: left stick forward, RB (next effector) and A (contact) pressed.
    buttons = [0.0] * 17
    buttons[5] = buttons[0] = 1.0
    _inject(m, type="gamepad", name="",
            gamepad={"index": 0, "button_values": buttons, "axes": [0.05, -1.0, 0.0, 0.0]})
    panel.zero_twist()
    p = panel.poll(selected=2)
    assert panel.gamepad_seen and p.select == 3 and p.contact_toggles == 1
    assert p.twist[3] == pytest.approx(0.2) and p.twist[4] == 0.0   # deadzone on x
    p = panel.poll(selected=3)          # held buttons are no new press
    assert p.select is None and p.contact_toggles == 0
    # The readout: a changed line and those after it are added again (so that the
    # page keeps their order), the lines before it stay (a click on one is kept).
    pre = T.READOUT_PREFIX
    panel.show(["a", "b", "c"])
    _inject(m, type="button", name=pre + "a")
    _inject(m, type="button", name=pre + "c")
    panel.show(["a", "B", "c"])
    names = {n for n in m.GetButtonNames() if n.startswith(pre)}
    assert names == {pre + "a", pre + "B", pre + "c"}
    assert m.GetButtonClicks(pre + "a") == 1 and m.GetButtonClicks(pre + "c") == 0
    _inject(m, type="button", name=T.STOP)
    assert panel.poll(selected=3).stop


# -- a session in this process, and its replay ------------------------------------------

def _quick_scenario():
    from seiko_drake.scenario import load_scenario
    # A short start-up ramp, so that a short run moves the hand after it.
    return load_scenario(ROOT / "diagrams" / "wall_push.yaml",
                         overrides="pipeline: {retargeting: {startup_ramp_s: 0.1}}")


def test_session_commands_pause_step_and_exact_replay(tmp_path):
    from seiko_drake import teleop as T
    from seiko_drake.run import run_scenario
    from seiko_drake.scenario import load_scenario
    from seiko_drake.timeline import ExternalPush, Velocity
    m = _meshcat()
    s = T.TeleopSession(_quick_scenario(), m, T.TeleopConfig(realtime=0.0))
    assert [type(e).__name__ for e in s.dropped] == ["Velocity", "Contact", "PushTo",
                                                     "PushTo"]
    assert s.layout.names[s.selected] == "left_hand"

    def chunks(n):
        for _ in range(n):
            s.poll()
            assert s.advance()
    chunks(12)
    _inject(m, type="slider", name="vx [m/s]  S/W", value=0.1)
    _inject(m, type="slider", name="vz [m/s]  F/R", value=0.05)
    chunks(8)
    _inject(m, type="button", name=s.panel.torso_push_label)
    chunks(3)
    _inject(m, type="button", name=T.select_label(3, "right_hand"))
    chunks(1)      # (selecting zeroes the twist sliders)
    _inject(m, type="slider", name="vy [m/s]  D/A", value=-0.04)
    chunks(3)
    _inject(m, type="button", name=T.PAUSE)
    t = s.time
    s.poll()
    assert s.paused and s.time == t
    _inject(m, type="button", name=T.STEP)
    p = s.poll()
    assert p.step and s.advance() and s.tick == round(t / DT) + 5
    _inject(m, type="button", name=T.PAUSE)
    chunks(5)
    lines = s.readout_lines()
    assert lines[0].startswith("RUNNING") and any(">right_hand: free" in x for x in lines)
    _inject(m, type="button", name=T.STOP)
    s.poll()
    assert s.stopped and s.stop_reason == "stop button"
    s.finish()
    metrics, logs = s.results()
    assert metrics["teleop"]["operator_actions"] == 2 and metrics["qp_failures"] == 0
    s.write(tmp_path, metrics, logs)
    session = load_scenario(tmp_path / "session.yaml")
    assert session.duration_s == pytest.approx(s.time) and session.duration_s == s.tick * DT
    kinds = [type(e) for e in session.timeline]
    assert kinds.count(Velocity) == 2 and kinds.count(ExternalPush) == 1
    hand = next(e for e in session.timeline if isinstance(e, Velocity))
    assert hand.effector == "left_hand" and hand.start_s == 12 * 5 * DT
    # The hand moved forward (0.1 m/s for 0.15 s through the command filters' lag).
    x, t = logs["effector_position_d"][:, 6], logs["time"]
    moved = x[-1] - x[np.searchsorted(t, hand.start_s)]
    assert moved > 0.005, moved
    replay_dir = tmp_path / "replay"
    run_scenario(session, record_dir=replay_dir, progress=False, replay=False)
    replay = np.load(replay_dir / "logs.npz")
    timing = _timing_columns(s)
    for name in logs:
        a, b = logs[name], replay[name]
        assert a.shape == b.shape, name
        if name in timing:
            a, b = np.delete(a, timing[name], axis=1), np.delete(b, timing[name], axis=1)
        assert np.array_equal(a, b), (name, np.max(np.abs(a - b)))


def _timing_columns(session) -> dict:
    """Wall-clock columns of the diagnostics logs (they differ between two runs)."""
    from seiko_drake.systems.controller import DIAGNOSTICS_NAMES
    rt = session.built.pipeline.retargeting.diagnostics_names
    cols = ("qp_solve_time", "qp_max_solve_time")
    return {"retargeting_diagnostics": [list(rt).index(c) for c in cols],
            "controller_diagnostics": [list(DIAGNOSTICS_NAMES).index(c) for c in cols]}


def test_teleop_cli_rejects_bad_arguments():
    r = subprocess.run([sys.executable, "-m", "seiko_drake.cli", "teleop",
                        str(ROOT / "diagrams" / "wall_push.yaml"), "--realtime", "-1"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--realtime" in r.stderr
    r = subprocess.run([sys.executable, "-m", "seiko_drake.cli", "teleop",
                        str(ROOT / "diagrams" / "stand.yaml"), "--port", "0"],
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == 2 and "pipeline.enabled: true" in r.stderr


# -- a headless session over the websocket ----------------------------------------------

@pytest.mark.slow
def test_websocket_operator_pushes_the_wall_and_the_session_replays(tmp_path):
    """A subprocess runs ``seiko-drake teleop diagrams/wall_push.yaml``; this test plays
    the browser over its websocket (reading only the readout): the left hand to the
    wall, contact on, push to 30 N, stop; then replays session.yaml."""
    from seiko_drake.run import run_scenario
    from seiko_drake.scenario import load_scenario
    from seiko_drake.teleop_client import (
        MeshcatBrowser, SessionProcess, drive_wall_push, wall_push_outcome,
    )
    rec = tmp_path / "session"
    proc = SessionProcess(ROOT / "diagrams" / "wall_push.yaml", "--record", str(rec),
                          "--duration", "12")
    browser = MeshcatBrowser(proc.ws_url)
    try:
        steps = drive_wall_push(browser, target_n=30.0, wall_timeout=300.0)
    except BaseException:
        proc.kill()
        print("\n".join(proc.lines))
        raise
    finally:
        browser.close()
    assert proc.wait(timeout=300) == 0, "\n".join(proc.lines)
    out = wall_push_outcome(rec)
    print(json.dumps({"steps": steps, **out}, indent=2))
    assert out["hand_reached_wall"], out
    assert out["contact_enabled"], out
    assert abs(out["push_force_n"] - 30.0) <= 3.0, out
    assert out["qp_failures"] == 0 and out["sim_time_s"] <= 12.0
    # The replay of the recorded session: the same trajectories and wrenches.
    live = np.load(rec / "logs.npz")
    run_scenario(load_scenario(rec / "session.yaml"), record_dir=tmp_path / "replay",
                 progress=False, replay=False)
    replay = np.load(tmp_path / "replay" / "logs.npz")
    for name in ("effector_position", "effector_position_d", "plant_state", "lambda_d",
                 "lambda_read", "lambda_filtered", "q_d", "contact_state",
                 "velocity_command", "push_force_rate", "wrench_left_hand",
                 "wrench_left_foot", "wrench_right_foot", "joint_torque"):
        a, b = live[name], replay[name]
        assert a.shape == b.shape, name
        assert np.max(np.abs(a - b)) <= 1e-9, (name, np.max(np.abs(a - b)))


def test_run_reaches_its_duration_exactly():
    """run's loop sums 50 ms chunks: it must still end at the duration itself (0.4 s was
    reached as 0.39999999999999997, so the replay of a session of that length missed its
    last log sample)."""
    from seiko_drake.run import run_scenario
    from seiko_drake.scenario import load_scenario
    m = run_scenario(load_scenario(ROOT / "diagrams" / "stand.yaml"), duration_s=0.4,
                     progress=False)
    assert m["sim_time_s"] == 0.4
