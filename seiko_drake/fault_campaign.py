"""The fault campaign (issue 21): each injected fault x scenarios x onset times x seeds,
run through the campaign runner (:mod:`seiko_drake.campaign`, resumable), with an
outcome class per trial and the nothing-lost checks. ``examples/fault_campaign.py`` is
its command line; docs/scenarios.md#fault-campaign has the table.

A trial runs its scenario with one fault (``station.faults``) from ``onset_s`` for
``fault_duration_s`` (an ``!FtSpike`` keeps its 2 ms) until ``onset_s + after_s`` (the
shortened scenario), with the figure scripts' sensor noise
(:data:`seiko_drake.experiments.SENSOR_NOISE`) of noise seed = the trial's seed. Outcome classes:

* ``fell``: the run's fall detection fired;
* ``safe_stopped``: the health monitor faded to the Retargeting-only command (a
  ``fade`` or ``safe_stop`` action) and the robot stood;
* ``degraded``: standing, but the monitor acted otherwise (``drop_ft``, ``end_push``,
  ``stop_command``, ``refuse_contact``) or the normal forces of the enabled contacts
  tracked lambda_d after the onset with an RMS error more than ``tracked_excess_n``
  above the nominal run's;
* ``tracked``: standing, no action, tracking within ``tracked_excess_n`` of nominal;
* ``error``: the run stopped on an error (its message is in the row).

Everything is judged from the onset on and against the **nominal run**: the same
scenario and seed with no fault, over the same window (a branch of the same checkpoint
with no fault armed, its RMS in ``nominal_rms_n`` and its actions in
``nominal_actions``). An action counts only if it came at or after the onset and the
nominal run did not take it in that window (the touchdown ``impact`` of contact_switch
is the scenario's, not the fault's); the RMS rule compares the excess over nominal (a
load transfer tracks lambda_d with a lag in every run).

Nothing lost: ``servo_finite`` (every logged servo command is finite) and
``max_command_step`` (the largest change of any joint's command between two log
samples over what the servo can follow in that time, its velocity limit x the log
period; <= 1 passes).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
import typing
from pathlib import Path

import numpy as np

from seiko_drake.campaign import Campaign, git_commit, read_trials_csv, run_campaign

__all__ = ["FaultTarget", "FaultTrial", "FaultGroup", "FAULT_KINDS", "COLUMNS", "OUTCOMES",
           "make_fault", "fault_trials", "fault_groups", "run_fault_trial", "Nominal", "nominal_of",
           "run_fault_group", "classify", "summarize_faults", "run_fault_campaign"]

FAULT_KINDS = ("FtDropout", "FtFrozen", "FtSpike", "FtBias", "FtNaN", "EncoderFrozen",
               "EncoderOffset", "TorqueLost", "ImuDropout", "ServoStuck", "ServoEffortCap")
OUTCOMES = ("tracked", "degraded", "safe_stopped", "fell", "error")
COLUMNS = ("fault", "scenario", "onset_s", "seed", "outcome", "fell_at_s", "actions",
           "first_event", "servo_finite", "max_command_step", "rms_normal_error_n",
           "nominal_rms_n", "nominal_actions", "duration_s", "wall_s", "digest",
           "commit", "error")
_ACTING = ("drop_ft", "end_push", "stop_command", "refuse_contact")


@dataclasses.dataclass(frozen=True)
class FaultTarget:
    """A scenario of the campaign: its file, the sensor and joint its faults target and
    the onset times."""
    scenario: str               # path of the scenario YAML
    ft_sensor: str              # effector of the F/T faults
    joint: str                  # joint of the encoder, torque and servo faults
    onsets_s: tuple[float, ...]


def make_fault(kind: str, target: FaultTarget, onset_s: float, duration_s: float):
    """The fault ``kind`` on the target's sensor or joint (a representative size)."""
    from seiko_drake import faults as F
    common = {"start_s": onset_s, "duration_s": duration_s}
    if kind == "FtSpike":
        return F.FtSpike(ft_sensor=target.ft_sensor, start_s=onset_s, force=[0, 0, 150.0])
    if kind == "FtBias":
        return F.FtBias(ft_sensor=target.ft_sensor, start_s=onset_s, duration_s=duration_s,
                        force=[0, 0, 30.0])
    if kind in ("FtDropout", "FtFrozen", "FtNaN"):
        return getattr(F, kind)(ft_sensor=target.ft_sensor, **common)
    if kind == "EncoderOffset":
        return F.EncoderOffset(joint=target.joint, offset_rad=0.05, **common)
    if kind == "ServoEffortCap":
        return F.ServoEffortCap(joint=target.joint, effort_fraction=0.3, **common)
    if kind == "ImuDropout":
        return F.ImuDropout(**common)
    return getattr(F, kind)(joint=target.joint, **common)


@dataclasses.dataclass(frozen=True)
class FaultTrial:
    fault: str
    spec: FaultTarget
    onset_s: float
    seed: int
    out: str
    fault_duration_s: float = 0.5
    after_s: float = 2.0

    @property
    def name(self) -> str:
        return Path(self.spec.scenario).stem

    @property
    def key(self) -> tuple:
        return (self.fault, self.name, round(self.onset_s, 6), self.seed)

    @property
    def label(self) -> str:
        return f"{self.fault} on {self.name} at {self.onset_s} s, seed {self.seed}"

    @property
    def duration_s(self) -> float:
        """Where the trial ends: ``after_s`` after its onset (within the scenario)."""
        from seiko_drake.scenario import load_scenario
        return min(load_scenario(self.spec.scenario).duration_s, self.onset_s + self.after_s)

    def build_scenario(self):
        from seiko_drake.campaign import replace_fields
        from seiko_drake.experiments import SENSOR_NOISE
        from seiko_drake.scenario import load_scenario
        s = load_scenario(self.spec.scenario)
        fault = make_fault(self.fault, self.spec, self.onset_s, self.fault_duration_s)
        s = replace_fields(s, [*SENSOR_NOISE, ("station.faults", [fault]),
                               ("pipeline.health.enabled", True),
                               ("station.sensors.seed", int(self.seed))])
        s.validate()
        return s

    def target_columns(self) -> dict:
        from seiko_drake.scenario import dump_scenario
        text = dump_scenario(self.build_scenario()) + f"\nafter_s: {self.after_s}"
        return {"digest": hashlib.sha256(text.encode()).hexdigest()[:16]}

    def target(self) -> dict:
        return self.target_columns()


def fault_trials(targets: typing.Sequence[FaultTarget], out: str, *,
                 kinds: typing.Sequence[str] = FAULT_KINDS, seeds=range(5),
                 after_s: float = 2.0) -> list[FaultTrial]:
    """Every (seed, onset, scenario, fault), seed-major: a partial run covers every fault
    once before it repeats one with another seed."""
    return [FaultTrial(k, t, onset, seed, out, after_s=after_s)
            for seed in seeds for onset_i in range(max(len(t.onsets_s) for t in targets))
            for t in targets if onset_i < len(t.onsets_s)
            for onset in (t.onsets_s[onset_i],) for k in kinds]


@dataclasses.dataclass(frozen=True)
class Nominal:
    """The nominal run over a trial's window: its RMS normal-force error and the
    monitor's actions from the onset on."""
    rms_n: float = 0.0
    actions: frozenset = frozenset()


def events_since(metrics: dict, onset_s: float) -> list[dict]:
    """The health events at or after the onset (a tick before it: the onset's tick)."""
    return [e for e in metrics.get("health_events") or []
            if float(e.get("t", math.inf)) >= onset_s - 1e-9]


def classify(metrics: dict, rms_n: float, onset_s: float = 0.0,
             nominal: Nominal = Nominal(), tracked_excess_n: float = 5.0) -> str:
    """The outcome class of a trial (module docstring). ``tracked_excess_n``: 5 N, ten
    times the F/T force noise (0.5 N, SENSOR_NOISE) and 7 % of the 75 N push."""
    if metrics.get("fell"):
        return "fell"
    if metrics.get("error"):
        return "error"
    actions = {e["action"] for e in events_since(metrics, onset_s)} - nominal.actions
    if actions & {"fade", "safe_stop"}:
        return "safe_stopped"
    if actions & set(_ACTING) or not (rms_n - nominal.rms_n <= tracked_excess_n):
        return "degraded"
    return "tracked"


def _checks(logs: dict, robot, layout, onset_s: float, log_period_s: float) -> tuple:
    """(servo_finite, max_command_step, rms normal error after the onset)."""
    cmd = logs["servo_command"][:, :robot.n]
    finite = bool(np.isfinite(logs["servo_command"]).all())
    step = np.abs(np.diff(cmd, axis=0)) / (robot.velocity_limit * log_period_s)
    max_step = float(np.nanmax(step)) if step.size else 0.0
    t = logs["time"]
    after = t >= onset_s
    en = logs["contact_state"][:, :layout.count] > 0.5
    err = [logs["lambda_read"][after & en[:, k], s.normal]
           - logs["lambda_d"][after & en[:, k], s.normal] for k, s in enumerate(layout)]
    e = np.concatenate(err) if err else np.zeros(0)
    e = e[np.isfinite(e)]   # a NaN fault's own readings (the monitor dropped them)
    rms = float(np.sqrt(np.mean(e ** 2))) if e.size else 0.0
    return finite, max_step, rms


def _evaluate(built, root, outcome, onset_s: float) -> tuple:
    """(logs, metrics, (servo_finite, max_command_step, rms)) of a finished run."""
    from seiko_drake.layout import EffectorLayout
    from seiko_drake.logs import collect_logs
    from seiko_drake.run_metrics import run_metrics
    logs = collect_logs(built, root)
    metrics = run_metrics(built, root, logs, outcome)
    checks = _checks(logs, built.station.robot,
                     EffectorLayout.from_robot(built.station.robot), onset_s,
                     built.scenario.log_period_s)
    return logs, metrics, checks


def nominal_of(built, root, outcome, onset_s: float) -> Nominal:
    """The :class:`Nominal` of a run with no fault armed, over the window from onset_s."""
    _, metrics, (_, _, rms) = _evaluate(built, root, outcome, onset_s)
    return Nominal(rms, frozenset(e["action"] for e in events_since(metrics, onset_s)))


def _row(trial: FaultTrial, built, root, outcome, wall_s: float,
         keep: dict | None = None, nominal: Nominal = Nominal()) -> dict:
    """The CSV row of a finished trial (its Diagram ``built``, its context ``root``),
    classified against ``nominal``; ``keep``: gets the trial's logs
    (``keep[trial.key]``, for tests)."""
    logs, metrics, (finite, max_step, rms) = _evaluate(built, root, outcome, trial.onset_s)
    if keep is not None:
        keep[trial.key] = logs
    events = events_since(metrics, trial.onset_s)
    return {"fault": trial.fault, "scenario": trial.name, "onset_s": trial.onset_s,
            "seed": trial.seed,
            "outcome": classify(metrics, rms, trial.onset_s, nominal),
            "fell_at_s": metrics.get("fell_at_s"),
            "actions": " ".join(sorted({e["action"] for e in events})),
            "first_event": (f"{events[0]['t']} {events[0]['what']} {events[0]['target']}"
                            if events else ""),
            "servo_finite": finite, "max_command_step": round(max_step, 4),
            "rms_normal_error_n": round(rms, 3), "nominal_rms_n": round(nominal.rms_n, 3),
            "nominal_actions": " ".join(sorted(nominal.actions)),
            "duration_s": trial.duration_s,
            "wall_s": round(wall_s, 1), **trial.target_columns(), "commit": git_commit(),
            "error": metrics.get("error") or ""}


def run_fault_trial(trial: FaultTrial, keep: dict | None = None) -> dict:
    """Runs one trial from t = 0, and its nominal run (the same Diagram with its fault
    disarmed) from t = 0 too (no record folder: the row is the result); the campaign
    runs its trials as branches of one prefix instead (:func:`run_fault_group`).
    ``keep``: as :func:`run_fault_group`'s."""
    from seiko_drake.branching import BranchingRun
    from seiko_drake.diagram import build_scenario
    built = build_scenario(trial.build_scenario())
    run = BranchingRun(built, [False])
    nominal = nominal_of(built, run.context, run.advance(trial.duration_s), trial.onset_s)
    wall0 = time.perf_counter()
    built = build_scenario(trial.build_scenario())   # (fresh solvers' warm starts)
    run = BranchingRun(built, [True])
    outcome = run.advance(trial.duration_s)
    return _row(trial, built, run.context, outcome, time.perf_counter() - wall0, keep,
                nominal)


@dataclasses.dataclass(frozen=True)
class FaultGroup:
    """Trials of one (scenario, seed), run as branches of one prefix: every trial's
    fault is in the prefix's Diagram, disarmed until its branch (seiko_drake.branching)."""
    spec: FaultTarget
    seed: int
    trials: tuple[FaultTrial, ...]
    # Wall-clock time (time.time()) after which no further branch starts (None: none):
    # the group returns the rows it has, the others are left for a resumed run.
    stop_at: float | None = None

    @property
    def key(self) -> tuple:
        return ("group", Path(self.spec.scenario).stem, self.seed,
                tuple(t.key for t in self.trials))

    @property
    def label(self) -> str:
        return f"{len(self.trials)} trials on {Path(self.spec.scenario).stem}, seed {self.seed}"

    @property
    def size(self) -> int:   # rows (seiko_drake.campaign)
        return len(self.trials)

    def target(self) -> dict:
        return {}

    def build_scenario(self):
        """The prefix's scenario: a trial's, with every trial's fault."""
        from seiko_drake.campaign import replace_fields
        first = self.trials[0]
        faults = [make_fault(t.fault, t.spec, t.onset_s, t.fault_duration_s)
                  for t in self.trials]
        s = replace_fields(first.build_scenario(), {"station.faults": faults})
        s.validate()
        return s


def fault_groups(trials: typing.Sequence[FaultTrial], stop_at: float | None = None
                 ) -> list[FaultGroup]:
    """The trials by (scenario, seed), in the order of their first trial."""
    groups: dict = {}
    for t in trials:
        groups.setdefault((t.spec, t.seed), []).append(t)
    return [FaultGroup(spec, seed, tuple(ts), stop_at)
            for (spec, seed), ts in groups.items()]


def run_fault_group(group: FaultGroup, keep: dict | None = None) -> list[dict]:
    """The rows of a group's trials: the prefix simulated once, paused
    :data:`~seiko_drake.branching.BRANCH_LEAD_S` before each onset, each trial a branch
    from that checkpoint. A branch is the trial run from t = 0 (tests/test_branching.py);
    its ``wall_s`` is the branch's own (the prefix's is shared). Each onset's nominal
    run (no fault armed) is a branch too, its result in the rows. ``keep``: gets each
    trial's logs by its key (for tests)."""
    from seiko_drake.branching import BRANCH_LEAD_S, BranchingRun
    from seiko_drake.diagram import build_scenario
    if group.stop_at is not None and time.time() > group.stop_at:
        return []
    s = group.build_scenario()
    built = build_scenario(s)
    none = [False] * len(group.trials)
    run = BranchingRun(built, none)
    rows: list[dict] = []
    for onset in sorted({t.onset_s for t in group.trials}):
        if group.stop_at is not None and time.time() > group.stop_at:
            break
        at = [(i, t) for i, t in enumerate(group.trials) if t.onset_s == onset]
        prefix = run.advance(s.duration_s, pause_s=onset - BRANCH_LEAD_S)
        if prefix.fell_at is not None or prefix.error:
            rows += [_prefix_row(t, prefix) for _, t in at]
            continue   # (the later onsets come to the same end)
        checkpoint = run.checkpoint()
        run.restore(checkpoint, none)   # the nominal run over the trials' window
        nominal = nominal_of(built, run.context, run.advance(at[0][1].duration_s), onset)
        for i, trial in at:
            if group.stop_at is not None and time.time() > group.stop_at:
                break
            wall0 = time.perf_counter()
            run.restore(checkpoint, [j == i for j in range(len(none))])
            outcome = run.advance(trial.duration_s)
            rows.append(_row(trial, built, run.context, outcome,
                             time.perf_counter() - wall0, keep, nominal))
        run.restore(checkpoint, none)   # on with the prefix
    return rows


def _prefix_row(trial: FaultTrial, prefix) -> dict:
    """The row of a trial whose prefix fell or failed before its onset."""
    why = prefix.error or f"the prefix fell at {prefix.fell_at} s, before the onset"
    return {"fault": trial.fault, "scenario": trial.name, "onset_s": trial.onset_s,
            "seed": trial.seed, "outcome": "fell" if prefix.fell_at is not None else "error",
            "fell_at_s": prefix.fell_at, "actions": "", "first_event": "",
            "servo_finite": "", "max_command_step": "", "rms_normal_error_n": "",
            "duration_s": trial.duration_s, "wall_s": 0.0, **trial.target_columns(),
            "commit": git_commit(), "error": why}


def _group_error_rows(group: FaultGroup, message: str) -> list[dict]:
    return [{"fault": t.fault, "scenario": t.name, "onset_s": t.onset_s, "seed": t.seed,
             "outcome": "error", **t.target_columns(), "commit": git_commit(),
             "error": message} for t in group.trials]


def summarize_faults(out: Path) -> dict:
    """``OUT/table.md``: outcome counts per fault x scenario, and the nothing-lost
    checks over every row; returns the counts."""
    rows = read_trials_csv(out / "trials.csv", "fault")
    counts: dict = {}
    for r in rows:
        c = counts.setdefault((r["fault"], r["scenario"]), dict.fromkeys(OUTCOMES, 0))
        c[r["outcome"]] = c.get(r["outcome"], 0) + 1
    lines = ["| fault | scenario | " + " | ".join(OUTCOMES) + " |",
             "|---|---|" + "---|" * len(OUTCOMES)]
    for (fault, scen), c in sorted(counts.items()):
        lines.append(f"| {fault} | {scen} | " + " | ".join(str(c[o]) for o in OUTCOMES)
                     + " |")
    finite = all(r["servo_finite"] == "True" for r in rows)
    steps = [float(r["max_command_step"]) for r in rows if r["max_command_step"]]
    worst = max(steps) if steps else math.nan
    lines += ["", f"{len(rows)} trials; every servo command finite: {finite}; largest "
              f"command step / (v_max x log period): {worst:.3f}"]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    summary = {"trials": len(rows), "servo_finite": finite, "max_command_step": worst,
               "counts": {f"{k[0]} {k[1]}": v for k, v in sorted(counts.items())}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _row_key(r: dict) -> tuple:
    return (r["fault"], r["scenario"], round(float(r["onset_s"]), 6), int(r["seed"]))


def run_fault_campaign(trials: typing.Sequence[FaultTrial], out: str | Path, *,
                       workers: int = 1, limit: int | None = None, progress: bool = True,
                       stop_at: float | None = None):
    """Runs the trials not yet in ``out/trials.csv`` (at most ``limit`` of them, in
    order) by (scenario, seed) groups, each a prefix and its branches
    (:func:`run_fault_group`), then writes the table (:func:`summarize_faults`).
    ``stop_at``: a wall-clock time (``time.time()``) after which no branch starts (the
    trials not run are left for a resumed run; ``remaining`` counts them)."""
    from seiko_drake.campaign import CampaignResult, check_resumed_rows
    out = Path(out)
    per_trial = Campaign(name="fault campaign", trials=list(trials),
                         run_trial=run_fault_trial, columns=COLUMNS, row_key=_row_key)
    rows = read_trials_csv(out / "trials.csv", "fault")
    check_resumed_rows(rows, per_trial, where=str(out / "trials.csv"))
    done = {_row_key(r) for r in rows}
    todo = [t for t in trials if t.key not in done]
    skipped = len(trials) - len(todo)
    if limit is not None:
        todo = todo[:max(0, limit)]
    campaign = dataclasses.replace(
        per_trial, trials=fault_groups(todo, stop_at), run_trial=run_fault_group,
        summarize=summarize_faults, error_row=_group_error_rows)
    result = run_campaign(campaign, out, workers=workers, progress=progress)
    ran = len({_row_key(r) for r in read_trials_csv(out / "trials.csv", "fault")}
              & {t.key for t in todo})
    return CampaignResult(len(trials), skipped, ran, len(trials) - skipped - ran,
                          result.summary)
