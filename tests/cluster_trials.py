"""Trials for the campaign-runner tests (tests/test_cluster.py) that the workers import:
a short sleep reporting its "simulated" time, printing what Drake's and Dask's workers
print, and, by its ``fate``, killing its own worker process on its first try or on every
try (SIGKILL: what the OOM killer does)."""
import dataclasses
import logging
import os
import signal
import sys
import time
from pathlib import Path

from seiko_drake.campaign import Campaign
from seiko_drake.trial_progress import sim_progress

COLUMNS = ("name", "attempts", "pid", "reported", "commit", "error")
WORKER_LINE = "Meshcat listening for connections at http://localhost:7001"


@dataclasses.dataclass(frozen=True)
class FakeTrial:
    name: str
    folder: str              # where the attempts are counted (a file per trial)
    fate: str = "ok"         # "ok", "die_once", "die_always"
    seconds: float = 1.2     # of "simulation" (wall time), reported in 4 steps

    @property
    def key(self):
        return self.name

    @property
    def label(self):
        return self.name

    def target(self):
        return {}


def run_fake(trial: FakeTrial) -> dict:
    marks = Path(trial.folder) / f"{trial.name}.attempts"
    with marks.open("a") as f:
        f.write(f"{os.getpid()}\n")
    attempts = len(marks.read_text().split())
    print(WORKER_LINE, flush=True)
    print(WORKER_LINE, file=sys.stderr, flush=True)
    logging.getLogger("drake").warning(WORKER_LINE)
    report = sim_progress()
    for i in range(4):
        time.sleep(trial.seconds / 4)
        if report is not None:
            report((i + 1) * 0.5, 2.0)
        if i == 1 and (trial.fate == "die_always"
                       or (trial.fate == "die_once" and attempts == 1)):
            os.kill(os.getpid(), signal.SIGKILL)
    return {"name": trial.name, "attempts": attempts, "pid": os.getpid(),
            "reported": int(report is not None), "commit": "", "error": ""}


def error_row(trial: FakeTrial, message: str) -> dict:
    return {"name": trial.name, "attempts": "", "pid": "", "reported": "", "commit": "",
            "error": message}


def campaign(folder, fates) -> Campaign:
    trials = [FakeTrial(f"t{i}_{fate}", str(folder), fate) for i, fate in enumerate(fates)]
    return Campaign("fake", trials, run_fake, COLUMNS, lambda r: r["name"],
                    error_row=error_row)
