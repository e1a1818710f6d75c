"""Benchmark of the equilibrium derivative D = d/dv [g(q) - sum_i J_i^T lambda_i].

Talos, 4 contacts (two sole wrenches, two hand forces), random postures within the
joint limits and random base poses, all methods interleaved on the same samples:

- ``set_configuration``: one Drake forward-kinematics pass + the cached screws/CoMs;
- closed-form derivative (WholeBodyModel.equilibrium_derivative) after that pass;
- Drake AutoDiffXd reference (WholeBodyModel.equilibrium_derivative_autodiff).

The main numbers alternate the two methods posture by posture (closed form, then
AutoDiff, on each posture). The 3-4 ms AutoDiff call evicts the CPU caches, so these
are cold-cache timings of the closed form. Two extra runs of the closed form only are
reported for context: "paced" (one sample per 2 ms tick, like the 500 Hz loop, which
also runs cold) and "back_to_back" (warm caches, a lower bound).

Usage::

    python examples/benchmark_model.py [--samples 300] [--seed 0] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from seiko_drake.model import WholeBodyModel

CONTACTS = ["left_foot", "right_foot", "left_hand", "right_hand"]


def _random_lambda(rng):
    def foot():
        return np.r_[rng.normal(size=3) * 10.0, rng.normal(size=2) * 50.0,
                     rng.uniform(100.0, 600.0)]

    def hand():
        return np.r_[rng.normal(size=2) * 20.0, rng.uniform(10.0, 150.0)]

    return np.concatenate([foot(), foot(), hand(), hand()])


def _stats(samples_s):
    a = np.asarray(samples_s) * 1e3
    return float(np.median(a)), float(np.percentile(a, 95))


def run(samples: int = 300, seed: int = 0) -> dict:
    model = WholeBodyModel()
    rng = np.random.default_rng(seed)
    data = [(model.random_configuration(rng), _random_lambda(rng)) for _ in range(samples)]
    # Warm-up (builds the AutoDiff plant, fills the layout cache).
    for q, lam in data[:5]:
        model.set_configuration(q)
        model.equilibrium_derivative(CONTACTS, lam)
        model.equilibrium_derivative_autodiff(CONTACTS, lam)
    t_set, t_der, t_ad, rel = [], [], [], []
    clock = time.perf_counter
    for q, lam in data:
        t0 = clock()
        model.set_configuration(q)
        t1 = clock()
        D = model.equilibrium_derivative(CONTACTS, lam)
        t2 = clock()
        D_ad = model.equilibrium_derivative_autodiff(CONTACTS, lam)
        t3 = clock()
        t_set.append(t1 - t0)
        t_der.append(t2 - t1)
        t_ad.append(t3 - t2)
        rel.append(np.abs(D - D_ad).max() / np.abs(D_ad).max())
    # Closed form only, paced at 500 Hz (sleep to the next 2 ms tick) and back to back.
    extra = {}
    for mode in ("paced", "back_to_back"):
        t_fk, t_d = [], []
        next_tick = clock()
        for q, lam in data:
            if mode == "paced":
                next_tick += 0.002
                time.sleep(max(0.0, next_tick - clock()))
            t0 = clock()
            model.set_configuration(q)
            t1 = clock()
            model.equilibrium_derivative(CONTACTS, lam)
            t2 = clock()
            t_fk.append(t1 - t0)
            t_d.append(t2 - t1)
        for key, vals in (("set_configuration", t_fk), ("derivative", t_d),
                          ("fk_plus_derivative", np.add(t_fk, t_d))):
            med, p95 = _stats(vals)
            extra[f"{mode}_{key}_ms_median"] = med
            extra[f"{mode}_{key}_ms_p95"] = p95
    set_med, set_p95 = _stats(t_set)
    der_med, der_p95 = _stats(t_der)
    tot_med, tot_p95 = _stats(np.add(t_set, t_der))
    ad_med, ad_p95 = _stats(t_ad)
    return {
        "robot": model.robot.name, "nv": model.nv, "contacts": CONTACTS,
        "samples": samples, "seed": seed,
        "derivative_ms_median": der_med, "derivative_ms_p95": der_p95,
        "set_configuration_ms_median": set_med, "set_configuration_ms_p95": set_p95,
        "fk_plus_derivative_ms_median": tot_med, "fk_plus_derivative_ms_p95": tot_p95,
        "autodiff_ms_median": ad_med, "autodiff_ms_p95": ad_p95,
        "speedup_vs_autodiff_incl_fk": ad_med / tot_med,
        "max_rel_error_vs_autodiff": float(np.max(rel)),
        **extra,
        "python": platform.python_version(), "machine": platform.machine(),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON")
    args = parser.parse_args(argv)
    if args.samples < 10:
        parser.error("--samples must be >= 10")
    r = run(args.samples, args.seed)
    print(f"Talos nv={r['nv']}, contacts={r['contacts']}, {r['samples']} random postures")
    print("interleaved with AutoDiff (per posture):")
    print(f"  {'':32s} {'median ms':>10s} {'p95 ms':>10s}")
    rows = [("set_configuration (FK pass)", "set_configuration"),
            ("closed-form derivative", "derivative"),
            ("FK + closed-form derivative", "fk_plus_derivative"),
            ("AutoDiffXd reference", "autodiff")]
    for label, key in rows:
        print(f"  {label:32s} {r[key + '_ms_median']:10.4f} {r[key + '_ms_p95']:10.4f}")
    for mode, title in (("paced", "closed form only, paced at 500 Hz:"),
                        ("back_to_back", "closed form only, back to back (warm):")):
        print(title)
        for label, key in rows[:3]:
            print(f"  {label:32s} {r[f'{mode}_{key}_ms_median']:10.4f} "
                  f"{r[f'{mode}_{key}_ms_p95']:10.4f}")
    print(f"speed-up vs AutoDiff (incl. FK): {r['speedup_vs_autodiff_incl_fk']:.1f}x")
    print(f"max relative error vs AutoDiff: {r['max_rel_error_vs_autodiff']:.2e}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(r, f, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
