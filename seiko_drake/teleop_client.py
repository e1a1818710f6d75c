"""A scripted browser for a teleop session: Meshcat's websocket protocol from Python.

The Meshcat page talks to Drake over a websocket with msgpack messages; the controls it
sends are ``{"type": "slider", "name": NAME, "value": V}``, ``{"type": "button",
"name": NAME}`` and ``{"type": "gamepad", "name": "", "gamepad": {"index": I,
"button_values": [...], "axes": [...]}}``, and it receives ``set_control`` /
``delete_control`` messages for the panel (the readout lines are controls too). This
module plays that page, so that tests and ``examples/teleop_smoke.py`` drive a live
session the way an operator does, reading only the readout.

It needs the test extra (``websockets``, ``u-msgpack-python``, as Drake's own meshcat
tests use).
"""
from __future__ import annotations

import contextlib
import re
import threading
import time

from seiko_drake.teleop import (
    CONTACT, PUSH_TARGET, PUSH_TARGET_ON, READOUT_PREFIX, STOP, ZERO, select_label,
)

__all__ = ["MeshcatBrowser", "parse_readout", "drive_wall_push", "SessionProcess",
           "wall_push_outcome"]

_STATUS = re.compile(r"^(?P<state>[A-Z]+)\s+t (?P<t>[-0-9.]+) s")
_EFFECTOR = re.compile(r"^(?P<sel>[> ])(?P<name>\w+): (?P<state>[a-z ]+?)(?: \(.*\))?"
                       r"\s+Fn (?P<measured>[-0-9.]+) / (?P<desired>[-0-9.]+) N$")
_QP = re.compile(r"^QP failures (?P<failures>\d+)")


def parse_readout(lines: list[str]) -> dict:
    """The numbers of the readout lines (without their prefix)."""
    out: dict = {"effectors": {}}
    for line in lines:
        if m := _STATUS.match(line):
            out["state"], out["time_s"] = m["state"], float(m["t"])
        elif m := _EFFECTOR.match(line):
            out["effectors"][m["name"]] = {
                "selected": m["sel"] == ">", "state": m["state"].strip(),
                "measured_n": float(m["measured"]), "desired_n": float(m["desired"])}
        elif m := _QP.match(line):
            out["qp_failures"] = int(m["failures"])
    return out


class MeshcatBrowser:
    """Connects to a Meshcat websocket, tracks the panel's controls, sends the controls'
    messages. A reader thread drains every message (the scene's too)."""

    def __init__(self, ws_url: str, *, open_timeout: float = 30.0):
        import umsgpack
        from websockets.sync.client import connect
        self._pack, self._unpack = umsgpack.packb, umsgpack.unpackb
        # (a context manager, as websockets >= 17.1 wants; closed by close())
        self._stack = contextlib.ExitStack()
        self._ws = self._stack.enter_context(
            connect(ws_url, open_timeout=open_timeout, max_size=None))
        self._lock = threading.Lock()
        self._controls: dict[str, dict] = {}    # insertion order = the panel's order
        self.messages = 0
        self.closed = False
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            for raw in self._ws:
                self.messages += 1
                # Only the panel's messages are decoded (not the scene's, which are most).
                if not isinstance(raw, bytes) or b"_control" not in raw[:64]:
                    continue
                try:
                    msg = self._unpack(raw)
                except Exception:
                    continue
                if not isinstance(msg, dict):
                    continue
                kind = msg.get("type")
                with self._lock:
                    if kind == "set_control":
                        self._controls.pop(msg["name"], None)
                        self._controls[msg["name"]] = msg
                    elif kind == "delete_control":
                        self._controls.pop(msg["name"], None)
        except Exception:
            pass
        self.closed = True

    # -- what the page shows ------------------------------------------------------------
    def controls(self) -> list[str]:
        with self._lock:
            return list(self._controls)

    def readout_lines(self) -> list[str]:
        return [n[len(READOUT_PREFIX):].rstrip() for n in self.controls()
                if n.startswith(READOUT_PREFIX)]

    def readout(self) -> dict:
        return parse_readout(self.readout_lines())

    def wait_for(self, predicate, *, timeout: float, what: str = "condition") -> dict:
        """Polls the readout until ``predicate(readout)`` holds; returns that readout."""
        t0 = time.monotonic()
        while True:
            r = self.readout()
            if r.get("time_s") is not None and predicate(r):
                return r
            if self.closed:
                raise RuntimeError(f"the session closed while waiting for {what}: {r}")
            if time.monotonic() - t0 > timeout:
                raise TimeoutError(f"no {what} within {timeout} s; last readout {r}")
            time.sleep(0.05)

    # -- what the operator does ---------------------------------------------------------
    def _send(self, msg: dict) -> None:
        self._ws.send(self._pack(msg))

    def click(self, name: str) -> None:
        self._send({"type": "button", "name": name})

    def set_slider(self, name: str, value: float) -> None:
        self._send({"type": "slider", "name": name, "value": float(value)})

    def gamepad(self, axes, button_values, index: int = 0) -> None:
        self._send({"type": "gamepad", "name": "",
                    "gamepad": {"index": index, "axes": [float(a) for a in axes],
                                "button_values": [float(b) for b in button_values]}})

    def close(self) -> None:
        try:
            self._stack.close()
        except Exception:
            pass
        self._thread.join(timeout=5)


def drive_wall_push(browser: MeshcatBrowser, *, effector: str = "left_hand",
                    effector_number: int = 3, speed: float = 0.05, touch_n: float = 5.0,
                    target_n: float = 30.0, settle_band_n: float = 1.5,
                    settle_s: float = 0.5, limit_s: float = 10.0,
                    wall_timeout: float = 600.0, log=None) -> dict:
    """The wall-push operator of diagrams/wall_push.yaml, through the panel only: after
    the start-up ramp, moves ``effector`` forward until its measured normal force shows
    a touch, stops it, enables the contact, pushes toward ``target_n`` and stops the
    session once the measured force has stayed within ``settle_band_n`` of it for
    ``settle_s`` (or at ``limit_s`` simulated). Returns the times of each step (sim s)."""
    def say(msg):
        if log is not None:
            log(msg)

    def eff(r):
        return r["effectors"].get(effector, {})
    steps: dict = {}
    b = browser
    b.wait_for(lambda r: r["time_s"] >= 2.1, timeout=wall_timeout, what="the start-up ramp")
    b.click(select_label(effector_number - 1, effector))
    b.wait_for(lambda r: eff(r).get("selected"), timeout=wall_timeout, what="the selection")
    b.set_slider("vx [m/s]  S/W", speed)
    steps["move_s"] = b.readout()["time_s"]
    say(f"t {steps['move_s']:.2f}: {effector} forward at {speed} m/s")
    r = b.wait_for(lambda r: eff(r).get("measured_n", 0.0) >= touch_n
                   or r["time_s"] >= steps["move_s"] + 2.5,
                   timeout=wall_timeout, what="a touch")
    b.click(ZERO)
    steps["touch_s"] = r["time_s"]
    say(f"t {r['time_s']:.2f}: touch ({eff(r).get('measured_n')} N): twist zeroed")
    b.click(CONTACT)
    r = b.wait_for(lambda r: eff(r).get("state", "").startswith("contact"),
                   timeout=wall_timeout, what="the contact enabled")
    steps["contact_s"] = r["time_s"]
    say(f"t {r['time_s']:.2f}: contact enabled")
    b.set_slider(PUSH_TARGET, target_n)
    b.click(PUSH_TARGET_ON)
    steps["push_s"] = b.readout()["time_s"]
    since = None
    while True:
        r = b.wait_for(lambda r: True, timeout=wall_timeout, what="a readout")
        f = eff(r).get("measured_n", 0.0)
        if abs(f - target_n) <= settle_band_n:
            since = r["time_s"] if since is None else since
            if r["time_s"] - since >= settle_s:
                break
        else:
            since = None
        if r["time_s"] >= limit_s:
            break
        time.sleep(0.1)
    steps["stop_s"] = r["time_s"]
    say(f"t {r['time_s']:.2f}: measured {eff(r).get('measured_n')} N: stop")
    b.click(STOP)
    return steps


class SessionProcess:
    """``seiko-drake teleop SCENARIO --port 0 ...`` in a subprocess; ``ws_url`` is read
    from its first lines (stdout is drained into ``lines`` by a thread)."""

    def __init__(self, scenario: str, *args: str, start_timeout: float = 300.0):
        import subprocess
        import sys
        cmd = [sys.executable, "-m", "seiko_drake.cli", "teleop", str(scenario),
               "--port", "0", *args]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, text=True, bufsize=1)
        self.lines: list[str] = []
        self._url = threading.Event()
        self.web_url: str | None = None
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()
        if not self._url.wait(start_timeout) or self.web_url is None:
            self.kill()
            raise RuntimeError("the teleop session did not start:\n" + "\n".join(self.lines))

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            m = re.search(r"teleop: Meshcat at (http://\S+)", line)
            if m:
                self.web_url = m[1]
                self._url.set()
        self._url.set()

    @property
    def ws_url(self) -> str:
        assert self.web_url is not None
        return "ws" + self.web_url[len("http"):]

    def wait(self, timeout: float = 300.0) -> int:
        rc = self.proc.wait(timeout)
        self._thread.join(timeout=5)
        return rc

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


def wall_push_outcome(record_dir, *, effector: str = "left_hand", final_s: float = 0.5,
                      touch_tolerance_m: float = 0.003) -> dict:
    """What a recorded wall-push session achieved (ground truth and logs, for tests):
    whether the hand's ball reached the wall face (within ``touch_tolerance_m``), whether
    its contact was enabled at the end, its measured normal force (mean of the last
    ``final_s``), the achieved real-time factor and the QP failures."""
    import json
    from pathlib import Path

    import numpy as np

    from seiko_drake.layout import EffectorLayout
    from seiko_drake.robot import load_robot_description
    from seiko_drake.scenario import load_scenario
    from seiko_drake.world import Wall
    out = Path(record_dir)
    metrics = json.loads((out / "metrics.json").read_text())
    scenario = load_scenario(out / "session.yaml")
    walls = [p for p in scenario.station.props if isinstance(p, Wall)]
    if not walls:
        raise ValueError(f"{out / 'session.yaml'} has no !Wall prop")
    robot = load_robot_description(scenario.station.robot_file or None)
    lay = EffectorLayout.from_robot(robot)
    slot = lay.slot(effector)
    frame = robot.effector(effector).frame
    radius = next(a.ball_radius for a in robot.added_links if a.name == frame)
    logs = np.load(out / "logs.npz")
    t = logs["time"]
    x = logs["effector_position"][:, 3 * slot.index]
    reach = float(np.max(x + radius))
    last = t >= t[-1] - final_s
    force = float(np.mean(logs["lambda_read"][last, slot.normal]))
    enabled = bool(logs["contact_state"][-1, slot.index] > 0.5)
    return {
        "hand_reached_wall": bool(reach >= walls[0].distance - touch_tolerance_m),
        "hand_max_reach_x_m": reach,
        "wall_face_x_m": float(walls[0].distance),
        "contact_enabled": enabled,
        "push_force_n": force,
        "realtime_factor": metrics["teleop"]["realtime_factor"],
        "qp_failures": metrics.get("qp_failures"),
        "sim_time_s": metrics["sim_time_s"],
    }
