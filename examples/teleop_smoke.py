"""Smoke test of live teleoperation: a scripted browser pushes a wall with the left hand.

Starts ``seiko-drake teleop diagrams/wall_push.yaml --port 0 --record DIR`` in a
subprocess, connects to its Meshcat websocket as a browser would and, reading only the
panel's readout, drives the left hand to the wall (4.4 cm in front of it), enables the
contact, pushes to 30 N and stops the session; then reads what the session recorded.

    python examples/teleop_smoke.py --json smoke.json [--record DIR] [--realtime R]

Writes ``hand_reached_wall``, ``contact_enabled``, ``push_force_n``, ``realtime_factor``,
``qp_failures`` (and the step times) to the JSON file. Needs the test extra
(websockets, u-msgpack-python).
"""
import argparse
import json
import sys
import tempfile
from pathlib import Path

from seiko_drake.teleop_client import (
    MeshcatBrowser, SessionProcess, drive_wall_push, wall_push_outcome,
)

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", required=True, metavar="FILE", help="results file")
    parser.add_argument("--record", metavar="DIR",
                        help="keep the session's recording here (default: a temp dir)")
    parser.add_argument("--realtime", default="1.0", help="the session's --realtime")
    parser.add_argument("--target", type=float, default=30.0, help="push target [N]")
    parser.add_argument("--speed", type=float, default=0.05,
                        help="the hand's approach speed [m/s]")
    args = parser.parse_args(argv)
    tmp = None
    if args.record is None:
        tmp = tempfile.TemporaryDirectory()
        record = Path(tmp.name)
    else:
        record = Path(args.record)
    session = SessionProcess(ROOT / "diagrams" / "wall_push.yaml", "--record", str(record),
                             "--duration", "12", "--realtime", args.realtime)
    print(f"session at {session.web_url}", flush=True)
    browser = MeshcatBrowser(session.ws_url)
    try:
        steps = drive_wall_push(browser, target_n=args.target, speed=args.speed,
                                log=lambda s: print(s, flush=True))
    except Exception:
        session.kill()
        print("\n".join(session.lines), file=sys.stderr)
        raise
    finally:
        browser.close()
    rc = session.wait()
    if rc != 0:
        print("\n".join(session.lines), file=sys.stderr)
        raise SystemExit(f"teleop session exited with {rc}")
    result = wall_push_outcome(record)
    result["steps_s"] = steps
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    if tmp is not None:
        tmp.cleanup()
    ok = (result["hand_reached_wall"] and result["contact_enabled"]
          and abs(result["push_force_n"] - args.target) <= 3.0)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
