"""The figure scripts' runner (seiko_drake.experiments) and one script end to end."""
import csv
import dataclasses
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from seiko_drake import experiments as ex
from seiko_drake.errors import ConfigError
from seiko_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_overrides_apply_in_order_and_noise_seed():
    c = ex.conditions_with_noise([ex.Condition("a", "A", (("pipeline.controller.Kd", 0.05),))],
                                 True)[0]
    job = ex.TrialRun(str(ROOT / "diagrams" / "damping.yaml"), c, 3, ".")
    sc = job.build_scenario()
    assert sc.pipeline.controller.Kd == 0.05
    assert sc.station.sensors.seed == 3 and sc.station.sensors.ft_force.std == 0.5
    assert sc.pipeline.controller.Kp == 1.0   # untouched fields keep the file's values
    later = dataclasses.replace(c, overrides=c.overrides + (("pipeline.controller.Kd", 0.0),))
    assert ex.TrialRun(job.scenario, later, 3, ".").build_scenario().pipeline.controller.Kd == 0
    with pytest.raises(ConfigError, match="pipeline.controler.Kd"):
        ex.TrialRun(job.scenario, ex.Condition("b", "B", (("pipeline.controler.Kd", 1),)), 0,
                    ".").build_scenario()


#: The YAML overrides the figure scripts used before their conditions were typed: a
#: condition's scenario must be the one they gave (sensor noise, then the condition,
#: then the trial's seed).
YAML_CONDITIONS = {
    ("fig3_wall_push", "controller"): [],
    ("fig3_wall_push", "open_loop"): ["pipeline: {controller: {enabled: false}}"],
    ("fig4_contact_switch", "controller"): [],
    ("fig4_contact_switch", "open_loop"): [
        "pipeline: {controller: {enabled: false}, use_admittance: false}"],
    ("fig5_damping", "kd_0"): ["pipeline: {controller: {Kd: 0.0}}"],
    ("fig5_damping", "kd_0.01"): ["pipeline: {controller: {Kd: 0.01}}"],
    ("fig5_damping", "kd_0.05"): ["pipeline: {controller: {Kd: 0.05}}"],
    ("fig6_far_reach", "controller"): [],
    ("fig6_far_reach", "open_loop"): ["pipeline: {controller: {enabled: false}}"],
}
YAML_NOISE = ("station: {sensors: {ft_force: {std: 0.5}, ft_torque: {std: 0.05}, "
              "joint_torque: {std: 0.2}, joint_position: {std: 1.0e-5}, "
              "joint_velocity: {std: 1.0e-3}, gyro: {std: 1.0e-3}}}")


@pytest.mark.parametrize("noise", [True, False])
def test_typed_conditions_give_the_scenarios_of_the_yaml_overrides(noise):
    seen = set()
    for name in ("fig3_wall_push", "fig4_contact_switch", "fig5_damping", "fig6_far_reach"):
        script = _script(name)
        for c in ex.conditions_with_noise(script.CONDITIONS, noise):
            yaml = ([YAML_NOISE] if noise else []) + YAML_CONDITIONS[(name, c.name)]
            for trial in (0, 2):
                want = load_scenario(script.SCENARIO, overrides=yaml + [
                    f"station: {{sensors: {{seed: {trial}}}}}"])
                job = ex.TrialRun(str(script.SCENARIO), c, trial, ".")
                assert job.build_scenario() == want, (name, c.name, trial)
            seen.add((name, c.name))
    assert seen == set(YAML_CONDITIONS)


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
    rows = list(csv.DictReader((tmp_path / "trials.csv").open()))
    assert sorted((r["condition"], r["trial"]) for r in rows) == [("controller", "0"),
                                                                 ("open_loop", "0")]
    # the same folder with another duration: those runs are not these trials
    longer = [a if a != "0.6" else "0.8" for a in args]
    with pytest.raises(ConfigError, match=r"trial 0 of controller ran with duration_s 0.6"):
        fig3.main(longer)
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
