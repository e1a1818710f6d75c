"""The grid's trials: one per (trial index, variant, speed, mass), its Scenario (typed,
from the base scenario) and its ``trials.csv`` row."""
import dataclasses
import time
import typing
from pathlib import Path

from seiko_drake.campaign import git_commit, read_trials_csv as _read_csv, replace_fields
from seiko_drake.grid_config import GridConfig
from seiko_drake.grid_targets import trial_target

__all__ = ["VARIANT_CONTROLLER", "TRIAL_COLUMNS", "Trial", "trial_key", "row_key",
           "enumerate_trials", "trial_scenario", "run_trial", "trial_row",
           "read_trials_csv", "done_keys"]

#: The overrides of the base scenario's controller for each variant.
VARIANT_CONTROLLER = {
    "open_loop": {"enabled": False, "torque_limits": True},
    "no_torque_limits": {"enabled": True, "torque_limits": False},
    "full": {"enabled": True, "torque_limits": True},
}

TRIAL_COLUMNS = ("variant", "velocity_cm_s", "mass_kg", "trial", "success", "fell",
                 "fell_at_s", "completed", "sim_time_s", "duration_s", "wall_time_s",
                 "distance_m", "direction_x", "direction_y", "direction_z",
                 "min_base_height_m", "max_base_tilt_deg", "final_base_drop_m",
                 "max_torque_ratio", "commit", "error")


@dataclasses.dataclass(frozen=True)
class Trial:
    variant: str
    velocity_cm_s: float
    mass_kg: float
    trial: int
    base_scenario: str
    distance_m: float
    direction: tuple
    start_s: float
    hold_s: float
    settle_s: float
    load_time_s: float
    effector: str = "left_hand"
    load_at: str = "hand"
    standing_drop_m: float = 0.0
    engine: str = "drake"

    @property
    def key(self) -> tuple:
        return trial_key(self.variant, self.velocity_cm_s, self.mass_kg, self.trial)

    @property
    def label(self) -> str:
        return f"{self.trial} ({self.variant}, {self.velocity_cm_s} cm/s, {self.mass_kg} kg)"

    def target(self) -> dict:
        """The row columns a resumed grid must find as they are (the trial's target)."""
        return {"distance_m": self.distance_m, "direction_x": self.direction[0],
                "direction_y": self.direction[1], "direction_z": self.direction[2]}

    @property
    def motion_s(self) -> float:
        return self.distance_m / (self.velocity_cm_s / 100.0)

    @property
    def duration_s(self) -> float:
        return self.start_s + 2 * self.motion_s + self.hold_s + self.settle_s


def trial_key(variant, velocity_cm_s, mass_kg, trial) -> tuple:
    """The resume key; floats rounded so that a CSV round trip gives the same key."""
    return (str(variant), round(float(velocity_cm_s), 6), round(float(mass_kg), 6),
            int(trial))


def row_key(row: dict) -> tuple:
    """The :func:`trial_key` of a trials.csv row."""
    return trial_key(row["variant"], row["velocity_cm_s"], row["mass_kg"], row["trial"])


def enumerate_trials(cfg: GridConfig, base_scenario: str | Path,
                     targets: typing.Sequence[tuple[float, tuple]] | None = None
                     ) -> list[Trial]:
    """Every trial of the grid, trial-index-major (trial index, variant, velocity, mass).

    Trial 0 of every cell comes first, then trial 1 of every cell, ...: a grid run in
    parts (interrupted and resumed) covers every cell at each stage, with the same number
    of trials per cell (within one). ``targets``: the ``[(distance, direction)]`` by
    trial index when already known (:func:`read_targets_csv`); else
    :func:`trial_target` computes them (with ``reach: edge``, one probe per index).
    """
    p = cfg.protocol
    trials = []
    if targets is None:
        targets = [trial_target(cfg, i, base_scenario) for i in range(cfg.trials_per_cell)]
    for i, (d, u) in enumerate(targets):
        for variant in cfg.variants:
            for v in cfg.velocities_cm_s:
                for m in cfg.masses_kg:
                    trials.append(Trial(variant, float(v), float(m), i, str(base_scenario),
                                        d, u, p.start_s, p.hold_s, p.settle_s,
                                        p.load_time_s, p.effector, p.load_at,
                                        p.standing_drop_m, cfg.engine))
    return trials


def trial_scenario(trial: Trial):
    """The base scenario with the trial's name, duration, hand load, controller variant
    and timeline (the two ``!Velocity`` legs: out at ``v`` and back at ``v``)."""
    from seiko_drake.scenario import load_scenario
    from seiko_drake.station import HandLoad
    from seiko_drake.timeline import Velocity
    v = trial.velocity_cm_s / 100.0
    t1 = trial.start_s + trial.motion_s
    t2 = t1 + trial.hold_s
    t3 = t2 + trial.motion_s
    loads = ([HandLoad(effector=trial.effector, mass_kg=trial.mass_kg,
                       time_s=trial.load_time_s, at=trial.load_at)]
             if trial.mass_kg > 0 else [])
    ctrl = VARIANT_CONTROLLER[trial.variant]
    timeline = [
        Velocity(effector=trial.effector, start_s=trial.start_s, end_s=t1,
                 twist=[0.0, 0.0, 0.0] + [v * c for c in trial.direction]),
        Velocity(effector=trial.effector, start_s=t2, end_s=t3,
                 twist=[0.0, 0.0, 0.0] + [-v * c for c in trial.direction]),
    ]
    scenario = replace_fields(load_scenario(trial.base_scenario), {
        "name": (f"grid_{trial.variant}_v{trial.velocity_cm_s:g}_m{trial.mass_kg:g}"
                 f"_t{trial.trial}"),
        "description": "robustness grid trial (paper Fig. 7)",
        "duration_s": trial.duration_s,
        "station.model_errors.hand_loads": loads,
        "station.engine": trial.engine,
        "pipeline.enabled": True,
        "pipeline.initial_contacts": ["left_foot", "right_foot"],
        "pipeline.controller.enabled": ctrl["enabled"],
        "pipeline.controller.torque_limits": ctrl["torque_limits"],
        "timeline": timeline,
    })
    scenario.validate()
    return scenario


def run_trial(trial: Trial) -> dict:
    """Simulates one trial (builds its own Diagram) and returns its CSV row."""
    from seiko_drake.run import run_scenario
    wall0 = time.perf_counter()
    scenario = trial_scenario(trial)
    try:
        m = run_scenario(scenario, progress=False)
    except Exception as e:  # a trial that cannot run is a failed trial, not a dead grid
        m = {"fell": False, "error": f"{type(e).__name__}: {e}", "sim_time_s": 0.0}
    return trial_row(trial, m, wall_time_s=time.perf_counter() - wall0)


def trial_row(trial: Trial, m: dict, *, wall_time_s: float) -> dict:
    completed = (not m.get("error")) and (
        float(m.get("sim_time_s", 0.0)) >= trial.duration_s - 1e-6)
    fell = bool(m.get("fell"))
    drop = m.get("final_base_drop_m")
    standing = (trial.standing_drop_m <= 0 or drop is None
                or float(drop) <= trial.standing_drop_m)
    return {
        "variant": trial.variant, "velocity_cm_s": trial.velocity_cm_s,
        "mass_kg": trial.mass_kg, "trial": trial.trial,
        "success": int(completed and not fell and standing), "fell": int(fell),
        "fell_at_s": "" if m.get("fell_at_s") is None else m["fell_at_s"],
        "completed": int(completed), "sim_time_s": m.get("sim_time_s", 0.0),
        "duration_s": trial.duration_s, "wall_time_s": round(wall_time_s, 3),
        "distance_m": trial.distance_m, "direction_x": trial.direction[0],
        "direction_y": trial.direction[1], "direction_z": trial.direction[2],
        "min_base_height_m": m.get("min_base_height_m", ""),
        "max_base_tilt_deg": m.get("max_base_tilt_deg", ""),
        "final_base_drop_m": "" if drop is None else drop,
        "max_torque_ratio": m.get("max_torque_ratio", ""),
        "commit": git_commit(),
        "error": m.get("error") or "",
    }


def read_trials_csv(path: str | Path) -> list[dict]:
    """The rows of a grid's trials.csv (none if it is missing)."""
    return _read_csv(path, TRIAL_COLUMNS[0])


def done_keys(rows: typing.Iterable[dict]) -> set:
    return {row_key(r) for r in rows}
