"""The tick benchmark stays runnable, writes the keys the speed issue names (p50 / p95 /
p99 / max of the replay and the in-loop ticks, each a JSON key), takes a baseline and
prints the ratios, and its fast and reference paths agree (its timings are printed,
never asserted)."""
import importlib.util
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _bench():
    spec = importlib.util.spec_from_file_location("benchmark_tick",
                                                  EXAMPLES / "benchmark_tick.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return bench


@pytest.fixture(scope="module")
def bench():
    return _bench()


@pytest.mark.slow
def test_benchmark_tick_runs_and_paths_agree(tmp_path, bench):
    out = tmp_path / "bench.json"
    # 0.2 s of the wall push after the Controller's start (0.51 s): 100 ticks.
    bench.main(["--seconds", "0.71", "--wall-push-seconds", "0.8", "--repeat", "1",
                "--reference-every", "1",
                "--json", str(out)])
    r = json.loads(out.read_text())
    assert r["ticks"] == 100
    for where in ("replay", "in_loop"):
        for name in ("retargeting", "controller"):
            for q in ("p50", "p95", "p99", "max"):
                for cpu in ("", "_cpu"):
                    assert r[f"{where}_{name}{cpu}_ms_{q}"] > 0, (where, name, q, cpu)
            assert r[f"{where}_{name}_ms_p50"] <= r[f"{where}_{name}_ms_p99"] \
                <= r[f"{where}_{name}_ms_max"]
    assert r["in_loop_controller_ms_count"] > 100       # the Controller runs from 0.5 s
    assert r["realtime_factor_wall_push"] > 0
    # fast (closed form + daqp + compiled kernels) vs reference (AutoDiffXd + Clarabel +
    # numpy model): measured 4e-13 / 9e-16 here, <= 7e-9 over 1500 ticks
    assert r["max_state_difference_retargeting"] < 1e-6
    assert r["max_state_difference_controller"] < 1e-6
    # The fast path never fails here. The reference Controller's Clarabel at its 1e-10
    # tolerances stops with "InsufficientProgress" on some ticks, which ones depends on
    # the inputs' last bits (docs/results.md: 133 of 375 wall-push ticks): on these 100
    # ticks 0 when main (aa970c7) records them, 4 when the compiled assembly does, the
    # same 4 with main's reference code. The comparison above is on the solved ones.
    f = r["failed_solves"]
    assert f["retargeting"] == 0 and f["controller"] == 0
    assert f["reference_retargeting"] == 0 and f["reference_controller"] <= 10
    # The same run as a baseline JSON: the ratios are baseline / new of the printed stats.
    base = {"new": {key: {"p50": 2.0 * v["p50"], "p95": 2.0 * v["p95"],
                          "p99": 2.0 * v["p99"], "max": 2.0 * v["max"]}
                    for key, v in r["new"].items()
                    if key.endswith("_ms") and isinstance(v, dict)}}
    assert set(bench.print_table(r["new"], base["new"])) == {
        f"{w}_{n}{c}_ms" for w in ("replay", "in_loop") for n in ("retargeting", "controller")
        for c in ("", "_cpu")}
    for ratio in bench.print_table(r["new"], base["new"]).values():
        assert ratio == pytest.approx({"p50": 2.0, "p95": 2.0, "p99": 2.0, "max": 2.0})


def test_ticks_round_trip_reshaped_to_the_version_layout(tmp_path, bench):
    """Recorded ticks load into this version's dataclasses, reshaped and cast to a
    template's layout (a baseline may store a field flat or with another dtype)."""
    from seiko_drake.retargeting import RetargetingCommand

    cmd = RetargetingCommand.zero()
    cmd.velocity[1, 3] = 0.25
    cmd.pose_active[2] = True
    flat = RetargetingCommand(**{k: np.asarray(getattr(cmd, k), float).ravel()
                                 for k in ("velocity", "admittance", "pose", "pose_active",
                                           "contact_desired", "push", "push_rate")})
    ticks = [(flat, flat, flat, flat)] * 3
    bench.save_ticks(ticks, tmp_path / "t.npz")
    out = bench.load_ticks(tmp_path / "t.npz", (RetargetingCommand,) * 4, (cmd,) * 4)
    got = out[2][1]
    assert got.velocity.shape == (4, 6) and got.velocity[1, 3] == 0.25
    assert got.pose_active.dtype == bool and got.pose_active[2]
    np.testing.assert_array_equal(got.pose, cmd.pose)


def test_baseline_checkout_extracts_a_commit_once(tmp_path, bench, monkeypatch):
    monkeypatch.setattr(bench.tempfile, "gettempdir", lambda: str(tmp_path))
    path = bench.baseline_checkout("HEAD")
    sha = subprocess.run(["git", "-C", str(bench.ROOT), "rev-parse", "HEAD"], check=True,
                         capture_output=True, text=True).stdout.strip()
    assert path == tmp_path / f"seiko-drake-baseline-{sha[:12]}"
    assert (path / "seiko_drake" / "retargeting.py").is_file()
    assert (path / "models" / "__init__.py").is_file()
    (path / "marker").write_text("kept")
    assert bench.baseline_checkout("HEAD") == path and (path / "marker").exists()
