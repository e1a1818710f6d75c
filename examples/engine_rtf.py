"""Real-time factor of the Drake and the MuJoCo stations, alone and in the closed loop,
side by side (issue #25, item 4).

Alone: the station on a constant PD target (the default posture), its sensor ports read
every 2 ms as the pipeline reads them. Closed loop: ``diagrams/wall_push.yaml`` without
recording. The engines alternate (drake, mujoco, drake, mujoco, ...) so that a loaded
machine loads both alike; the ratio mujoco / drake of each pair is the comparable number.
Each run gives two factors: simulated time over wall time (``wall``) and over the
process's CPU time (``cpu``, much less sensitive to the other processes of the machine).

    .venv/bin/python examples/engine_rtf.py [--alone-s 3] [--loop-s 10] [--pairs 2] \
        [--out examples/results/engine_rtf.json]
"""
import argparse
import json
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from seiko_drake.diagram import add_posture_hold, build_scenario
from seiko_drake.scenario import load_scenario
from seiko_drake.station import StationConfig, make_station

ROOT = Path(__file__).resolve().parents[1]
READ_PERIOD_S = 0.002


def timed(fn, duration: float) -> dict:
    """{"wall": duration / wall time, "cpu": duration / CPU time} of ``fn()``."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return {"wall": duration / (time.perf_counter() - w0),
            "cpu": duration / (time.process_time() - c0)}


def station_alone(engine: str, duration: float) -> dict:
    station = make_station(StationConfig(engine=engine))
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    add_posture_hold(b, station, st)
    sim = Simulator(b.Build())
    sim.Initialize()
    ctx = st.GetMyContextFromRoot(sim.get_mutable_context())
    readings = [st.GetOutputPort(f"wrench_{e}") for e in station.robot.effector_names] + [
        st.GetOutputPort(n) for n in ("joint_position", "joint_velocity", "joint_torque",
                                      "imu_angular_velocity", "imu_orientation")]
    def advance():
        for t in np.arange(READ_PERIOD_S, duration + 1e-9, READ_PERIOD_S):
            sim.AdvanceTo(t)
            for port in readings:
                port.Eval(ctx)
    return timed(advance, duration)


def closed_loop(engine: str, duration: float) -> dict:
    scenario = load_scenario(ROOT / "diagrams" / "wall_push.yaml",
                             overrides=f"station: {{engine: {engine}}}")
    sim = Simulator(build_scenario(scenario).diagram)
    sim.Initialize()
    return timed(lambda: sim.AdvanceTo(duration), duration)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alone-s", type=float, default=3.0)
    ap.add_argument("--loop-s", type=float, default=10.0)
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    rows: dict = {"station_alone": [], "closed_loop": []}
    for kind, fn, dur in (("station_alone", station_alone, a.alone_s),
                          ("closed_loop", closed_loop, a.loop_s)):
        for _ in range(a.pairs):
            pair = {e: fn(e, dur) for e in ("drake", "mujoco")}
            pair["ratio_mujoco_over_drake"] = {
                k: pair["mujoco"][k] / pair["drake"][k] for k in ("wall", "cpu")}
            rows[kind].append(pair)
            print(kind, {e: {k: round(v, 3) for k, v in r.items()} for e, r in pair.items()},
                  flush=True)
    rows["settings"] = {"alone_s": a.alone_s, "loop_s": a.loop_s, "pairs": a.pairs}
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
