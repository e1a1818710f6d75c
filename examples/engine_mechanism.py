"""Why the torque law (12) pays off on MuJoCo and not on Drake (issue #25, item 3).

Two measurements, both engines side by side:

1. Robustness-grid trials (default: 5 cm/s, 12 kg, trial 0, whose no_torque_limits
   run falls in both engines and whose full run falls in Drake only), each run with
   ``no_torque_limits`` and ``full`` on each station: the largest measured joint-torque
   ratio |tau| / tau_max, the measured centre of pressure of the left sole (its F/T in
   the sole frame: -tau_y / f_z) and how far the sole's origin rises off the ground
   (ground truth, for evaluation only), up to the fall.
2. The committed grids (``examples/results/grid`` and ``grid_mujoco``), on the trials
   both hold for both variants: among the pairs whose no_torque_limits run failed with a
   joint at its effort limit (max ratio >= 0.999), how often the full variant kept every
   joint below it, and how often it then stood.

Writes ``mechanism.json`` (merged with the runs an earlier invocation wrote there) and
one ``mechanism_<trial>.png`` per trial into ``--out``:

    .venv/bin/python examples/engine_mechanism.py [--trial 5 12 0 [--trial ...]] \
        [--variants no_torque_limits full] [--drake-sole-modulus PA] \
        [--out examples/results/engine_mechanism] [--workers 2] [--grids-only]
"""
import argparse
import json
import re
import tempfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ENGINES = ("drake", "mujoco")
VARIANTS = ("no_torque_limits", "full")
SATURATED = 0.999
LIFTS_MM = (0.5, 2.0, 10.0)


def grid_trial(engine: str, variant: str, v: float, m: float, i: int):
    from seiko_drake.grid_config import load_grid_config
    from seiko_drake.grid_targets import read_targets_csv
    from seiko_drake.grid_trials import enumerate_trials
    cfg, base = load_grid_config(ROOT / "diagrams" / "grids" / "grid.yaml")
    targets = read_targets_csv(ROOT / "examples" / "results" / "grid" / "targets.csv", cfg)
    trials = enumerate_trials(cfg, base, targets)
    t = next(t for t in trials if (t.variant, t.velocity_cm_s, t.mass_kg, t.trial)
             == (variant, v, m, i))
    return replace(t, engine=engine)


def robot_with_sole_modulus(modulus: float, folder: Path) -> Path:
    """models/talos.yaml with the soles' hydroelastic modulus replaced (a probe of the
    Drake soles' stiffness; the hands keep theirs)."""
    text = (ROOT / "models" / "talos.yaml").read_text()
    text, n = re.subn(r"^(  hydroelastic_modulus:)\s*\S+", rf"\g<1> {modulus:g}", text,
                      flags=re.M)
    assert n == 1, "models/talos.yaml: contact.hydroelastic_modulus not found"
    path = folder / "talos.yaml"
    path.write_text(text)
    return path


def run_one(args: tuple) -> dict:
    """Simulates one trial and returns its series (one sample per log period)."""
    from seiko_drake.campaign import replace_fields
    from seiko_drake.grid_trials import trial_scenario
    from seiko_drake.robot import load_robot_description
    from seiko_drake.run import run_scenario
    engine, variant, v, m, i, modulus = args
    with tempfile.TemporaryDirectory() as tmp:
        scenario = trial_scenario(grid_trial(engine, variant, v, m, i))
        label = engine
        if modulus:
            label = f"drake_sole_{modulus:g}Pa"
            robot = robot_with_sole_modulus(modulus, Path(tmp))
            scenario = replace_fields(scenario, {"station.robot_file": str(robot)})
        met = run_scenario(scenario, record_dir=Path(tmp) / "run", progress=False,
                           replay=False)
        logs = dict(np.load(Path(tmp) / "run" / "logs.npz"))
    effort = load_robot_description().effort    # the grid's robot: the default, Talos
    return {"engine": label, "variant": variant, "fell_at_s": met.get("fell_at_s"),
            **series(logs, effort)}


def series(logs: dict, effort: np.ndarray) -> dict:
    t = logs["time"]
    ratio = np.max(np.abs(logs["joint_torque"]) / effort[None, :], axis=1)
    w = logs["lambda_read"][:, 0:6]             # left sole [torque; force], sole frame
    cop_x = -w[:, 1] / np.maximum(w[:, 5], 1.0)
    z = logs["effector_position"][:, 2]         # left sole origin, ground truth
    lift = z - z[np.searchsorted(t, 2.0)]
    return {"time": t.tolist(), "max_torque_ratio": ratio.tolist(),
            "cop_x_m": cop_x.tolist(), "sole_lift_m": lift.tolist()}


def moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centred mean over n samples; NaN where the window is not whole (the ends)."""
    out = np.full(len(x), np.nan)
    valid = np.convolve(x, np.ones(n) / n, "valid")
    out[(n - 1) // 2:(n - 1) // 2 + len(valid)] = valid
    return out


def account(run: dict) -> dict:
    """The run's numbers: first saturation; the CoP (raw and its 1 s mean) the sole held
    without lifting, the CoP at each lift; the CoP's sway about its 1 s mean."""
    t, r = np.array(run["time"]), np.array(run["max_torque_ratio"])
    cop, lift = np.array(run["cop_x_m"]), np.array(run["sole_lift_m"])
    n = max(1, int(round(1.0 / np.median(np.diff(t)))))
    mean = moving_mean(cop, n)
    sat = np.flatnonzero(r >= SATURATED)
    down = lift < 0.5e-3
    up_to = t <= (run["fell_at_s"] if run["fell_at_s"] is not None else t[-1]) - 1.0
    out = {"fell_at_s": run["fell_at_s"], "max_torque_ratio": float(r.max()),
           "first_saturation_s": float(t[sat[0]]) if len(sat) else None,
           "max_cop_x_m_sole_down": float(cop[down].max()),
           "max_cop_x_m_1s_mean_sole_down": float(np.nanmax(mean[down])),
           "cop_sway_std_m": float(np.nanstd((cop - mean)[up_to & (t >= 3.0)]))}
    for mm in LIFTS_MM:
        up = np.flatnonzero(lift >= mm * 1e-3)
        out[f"cop_x_m_at_{mm:g}mm_lift"] = float(cop[up[0]]) if len(up) else None
        out[f"time_s_at_{mm:g}mm_lift"] = float(t[up[0]]) if len(up) else None
    return out


def grid_pairs(folder: Path) -> dict:
    """no_torque_limits failed saturated -> what the full variant did (same trial)."""
    from seiko_drake.grid_trials import read_trials_csv, row_key
    # keyed as the grid keys its rows (a later row of a key wins, as in its summaries)
    rows = {row_key(r): r for r in read_trials_csv(folder / "trials.csv")}
    keys = [k[1:] for k in rows if k[0] == "full" and ("no_torque_limits",) + k[1:] in rows]
    out = {"pairs": len(keys), "ntl_failed_saturated": 0, "full_saturated": 0,
           "full_saturated_stood": 0, "full_below_limit": 0, "full_below_limit_stood": 0}
    for k in keys:
        a, b = rows[("no_torque_limits",) + k], rows[("full",) + k]
        if a["success"] == "1" or float(a["max_torque_ratio"]) < SATURATED:
            continue
        out["ntl_failed_saturated"] += 1
        key = "full_saturated" if float(b["max_torque_ratio"]) >= SATURATED else "full_below_limit"
        out[key] += 1
        out[key + "_stood"] += int(b["success"] == "1")
    return out


def plot(runs: list, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for run in runs:
        t = np.array(run["time"])
        style = {"drake": "-", "mujoco": "--"}.get(run["engine"], ":")
        label = f"{run['engine']} {run['variant']}"
        ax[0].plot(t, run["max_torque_ratio"], style, label=label)
        ax[1].plot(t, 100 * np.array(run["cop_x_m"]), style, label=label)
        if run["variant"] == "full":
            ax[2].plot(100 * np.array(run["cop_x_m"]), 1e3 * np.array(run["sole_lift_m"]),
                       ".", ms=2, label=f"{run['engine']} full")
    ax[0].set(xlabel="time [s]", ylabel="max |tau| / tau_max", title="joint torque ratio")
    ax[1].axhline(10, color="k", lw=0.8)
    ax[1].set(xlabel="time [s]", ylabel="left sole CoP x [cm]",
              title="measured CoP (sole edge at 10 cm)")
    ax[2].set(xlabel="left sole CoP x [cm]", ylabel="sole origin rise [mm]", ylim=(-1, 20),
              title="sole lift against the CoP (full)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def trial_label(v: float, m: float, i: int) -> str:
    return f"v{v:g}_m{m:g}_t{i}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trial", nargs=3, type=float, action="append",
                    metavar=("V_CM_S", "MASS_KG", "INDEX"),
                    help="a grid trial (repeatable; default 5 12 0)")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--out", type=Path, default=ROOT / "examples/results/engine_mechanism")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--drake-sole-modulus", type=float, default=0.0, metavar="PA",
                    help="also run Drake with the soles' hydroelastic modulus set to PA")
    ap.add_argument("--grids-only", action="store_true",
                    help="recount the grids' pairs only (keeps the runs in mechanism.json)")
    a = ap.parse_args()
    trials = [] if a.grids_only else [
        (t[0], t[1], int(t[2])) for t in (a.trial or [(5.0, 12.0, 0)])]
    jobs = [(e, var, *t, 0.0) for t in trials for var in a.variants for e in ENGINES]
    if a.drake_sole_modulus > 0:
        jobs += [("drake", var, *t, a.drake_sole_modulus) for t in trials
                 for var in a.variants]
    runs = []
    if jobs:
        with ProcessPoolExecutor(a.workers) as pool:
            runs = list(pool.map(run_one, jobs))
    a.out.mkdir(parents=True, exist_ok=True)
    old = a.out / "mechanism.json"    # runs of other invocations are kept (merged)
    kept = json.loads(old.read_text())["trials"] if old.is_file() else {}
    result: dict = {"trials": kept, "grids": {
        "drake": grid_pairs(ROOT / "examples/results/grid"),
        "mujoco": grid_pairs(ROOT / "examples/results/grid_mujoco")}}
    for t in trials:
        mine = [r for r, job in zip(runs, jobs) if tuple(job[2:5]) == t]
        result["trials"].setdefault(trial_label(*t), {}).update(
            {f"{r['engine']}/{r['variant']}": account(r) for r in mine})
        plot(mine, a.out / f"mechanism_{trial_label(*t)}.png",
             f"grid trial {t[0]:g} cm/s, {t[1]:g} kg, #{t[2]}")
    (a.out / "mechanism.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
