"""The figure scripts' runner (seiko_drake.experiments) and one script end to end."""
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from seiko_drake import experiments as ex
from seiko_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_overrides_apply_in_order_and_noise_seed():
    c = ex.conditions_with_noise([ex.Condition("a", "A", ("pipeline: {controller: {Kd: 0.05}}",))],
                                 True)[0]
    sc = load_scenario(ROOT / "diagrams" / "damping.yaml",
                       overrides=list(c.overrides) + [ex.seed_override(3)])
    assert sc.pipeline.controller.Kd == 0.05
    assert sc.station.sensors.seed == 3 and sc.station.sensors.ft_force.std == 0.5
    assert sc.pipeline.controller.Kp == 1.0   # untouched fields keep the file's values


def test_summarize_reads_nested_keys_and_counts_falls():
    cond = ex.Condition("c", "C")
    rs = [ex.TrialResult(cond, i, {"fell": i == 1, "x": {"y": float(i)}, "z": None}, {},
                         Path("."), None) for i in range(3)]
    s = ex.summarize(rs, ["x.y", "z"])["c"]
    assert s["trials"] == 3 and s["fell"] == 1
    assert s["x.y"]["per_trial"] == [0.0, 1.0, 2.0] and s["x.y"]["mean"] == 1.0
    assert s["z"]["mean"] is None
    med, lo, hi = ex.band([np.zeros(4), np.ones(4), 2 * np.ones(4)])
    assert np.allclose(med, 1.0) and np.all(lo < med) and np.all(hi > med)


def test_bad_arguments():
    with pytest.raises(ValueError, match="trials"):
        ex.run_trials(ROOT / "diagrams" / "stand.yaml", [ex.Condition("a", "A")], 0, ".")
    with pytest.raises(ValueError, match="unique"):
        ex.run_trials(ROOT / "diagrams" / "stand.yaml",
                      [ex.Condition("a", "A"), ex.Condition("a", "B")], 1, ".")


def test_fig3_script_smoke_and_resume(tmp_path):
    """0.6 s of each condition: every output is written; a second call reruns nothing."""
    fig3 = _script("fig3_wall_push")
    args = ["--trials", "1", "--workers", "1", "--duration", "0.6", "--out", str(tmp_path),
            "--quiet"]
    assert fig3.main(args) == 0
    assert (tmp_path / "fig3_wall_push.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "summary.json").read_text())["summary"]
    assert set(summary) == {"controller", "open_loop"}
    assert (tmp_path / "controller" / "trial_0" / "replay.html").is_file()
    m = tmp_path / "open_loop" / "trial_0" / "metrics.json"
    assert json.loads(m.read_text())["controller_enabled"] is False
    stamp = m.stat().st_mtime_ns
    assert fig3.main(args) == 0
    assert m.stat().st_mtime_ns == stamp


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig4_contact_switch", "fig5_damping", "fig6_far_reach"])
def test_other_figure_scripts_smoke(tmp_path, name):
    """0.6 s per condition: the script runs every condition and draws its figure."""
    script = _script(name)
    assert script.main(["--trials", "1", "--workers", "1", "--duration", "0.6",
                        "--out", str(tmp_path), "--quiet"]) == 0
    assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["summary"]) == {c.name for c in script.CONDITIONS}
    assert summary["command"].startswith(f"python examples/{name}.py")
