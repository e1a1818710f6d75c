"""The tick benchmark stays runnable, writes the keys the speed issue names, and its fast
and reference paths agree (its timings are printed, never asserted)."""
import importlib.util
import json
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.slow
def test_benchmark_tick_runs_and_paths_agree(tmp_path):
    spec = importlib.util.spec_from_file_location("benchmark_tick",
                                                  EXAMPLES / "benchmark_tick.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    out = tmp_path / "bench.json"
    bench.main(["--seconds", "0.2", "--wall-push-seconds", "1.0", "--json", str(out)])
    r = json.loads(out.read_text())
    for key in ("retargeting_ms_median", "retargeting_ms_p95", "controller_ms_median",
                "controller_ms_p95", "reference_retargeting_ms_median",
                "reference_controller_ms_median", "realtime_factor_wall_push"):
        assert r[key] > 0, key
    assert r["ticks"] == 100
    assert r["wall_push_in_loop_ms_median"]["controller_ms_median"] > 0   # on from 0.5 s
    # fast (closed form + daqp + compiled kernels) vs reference (AutoDiffXd + Clarabel +
    # numpy model): measured 4e-13 / 9e-16 here, <= 7e-9 over 1500 ticks
    assert r["max_state_difference_retargeting"] < 1e-6
    assert r["max_state_difference_controller"] < 1e-6
    assert r["failed_solves"]["retargeting"] == 0 and r["failed_solves"]["controller"] == 0
