"""Parameter sweeps (seiko_drake.sweep, ``seiko-drake sweep``): --param parsing, every
path and value checked before any trial runs, the table, the plots, resume."""
import csv
import json
from pathlib import Path

import pytest

from seiko_drake import experiments as ex
from seiko_drake import sweep
from seiko_drake.cli import main
from seiko_drake.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
STAND = str(ROOT / "diagrams" / "stand.yaml")


@pytest.mark.parametrize("text, match", [
    ("pipeline.controller.Kp", "expected PATH=V1,V2"), ("=1,2", "expected PATH=V1,V2"),
    ("pipeline..Kp=1", "expected PATH=V1,V2"), ("pipeline.controller.Kp=1,,2", "empty"),
    ("pipeline.controller.Kp=1,1", "twice")])
def test_parse_param_refuses(text, match):
    with pytest.raises(ConfigError, match=match):
        sweep.parse_param(text)


@pytest.mark.parametrize("param, match", [
    ("pipeline.controller.Kpx=0.2,0.5", r"--param pipeline.controller.Kpx=0.2.*Kpx"),
    ("pipeline.controller.Kp=0.2,fast", r"--param pipeline.controller.Kp=fast"),
    ("pipeline.controller.Kp=0.2,-1", r"--param pipeline.controller.Kp=-1.*Kp must be >= 0"),
    ("pipeline.controller=1", r"--param pipeline.controller=1")])
def test_bad_path_or_value_fails_before_any_trial(tmp_path, param, match, capsys):
    out = tmp_path / "out"
    args = ["sweep", STAND, "--param", "pipeline.controller.Kd=0,0.05", "--param", param,
            "--metric", "max_torque_ratio", "--out", str(out), "--quiet"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("seiko-drake: error: ")
    with pytest.raises(ConfigError, match=match):
        sweep.sweep_conditions(STAND, [sweep.parse_param(p) for p in args[3:6:2]])
    assert not out.exists()     # nothing ran, nothing written


def test_conditions_are_the_cartesian_product_with_typed_values():
    params, conds = sweep.sweep_conditions(STAND, [
        sweep.parse_param("pipeline.controller.Kp=0.2,1"),
        sweep.parse_param("pipeline.controller.enabled=true,false")])
    assert params[0].values == (0.2, 1.0) and isinstance(params[0].values[1], float)
    assert [c.name for c in conds] == ["Kp=0.2_enabled=true", "Kp=0.2_enabled=false",
                                       "Kp=1_enabled=true", "Kp=1_enabled=false"]
    assert conds[3].overrides == (("pipeline.controller.Kp", 1.0),
                                  ("pipeline.controller.enabled", False))
    job = ex.TrialRun(STAND, conds[3], 0, ".")
    assert job.build_scenario().pipeline.controller.Kp == 1.0


def _fake_run(job):
    """A run whose metric is a known function of the combination and the trial."""
    values = dict(job.condition.overrides)
    kp, kd = values["pipeline.controller.Kp"], values["pipeline.controller.Kd"]
    job.record_dir.mkdir(parents=True, exist_ok=True)
    m = {"fell": kp > 1.5, "err_n": kp * 10 + kd + job.trial, "nested": {"x": kp}}
    (job.record_dir / "metrics.json").write_text(json.dumps(m))
    return {"condition": job.condition.name, "trial": job.trial, **job.target(),
            "fell": int(m["fell"]), "record_dir": str(job.record_dir), "error": ""}


def test_table_plots_and_resume(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(ex, "_run_one", lambda job: calls.append(job.key) or _fake_run(job))
    params = [sweep.parse_param("pipeline.controller.Kp=0.5,2.0"),
              sweep.parse_param("pipeline.controller.Kd=0,0.05")]
    metrics = ["err_n", "nested.x"]
    table = sweep.run_sweep(STAND, params, metrics, tmp_path, trials=2, progress=False)
    assert len(calls) == 8 and len(table) == 4
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert [(r["pipeline.controller.Kp"], r["pipeline.controller.Kd"]) for r in rows] == [
        ("0.5", "0"), ("0.5", "0.05"), ("2", "0"), ("2", "0.05")]
    r = rows[1]   # Kp 0.5, Kd 0.05: trials 0 and 1
    assert float(r["err_n.mean"]) == pytest.approx(5.55)
    assert (float(r["err_n.min"]), float(r["err_n.max"])) == pytest.approx((5.05, 6.05))
    assert r["trials"] == "2" and r["fell"] == "0" and r["errors"] == "0"
    assert rows[2]["fell"] == "2" and rows[3]["nested.x.mean"] == "2"
    md = (tmp_path / "sweep.md").read_text().splitlines()
    assert md[0].startswith("| pipeline.controller.Kp | pipeline.controller.Kd | trials")
    assert "| 0.5 | 0.05 | 2 | 0 | 0 | 5.55 | 5.05 | 6.05 | 0.5 | 0.5 | 0.5 |" in md
    for name in ("err_n.png", "nested.x.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    sweep.run_sweep(STAND, params, metrics, tmp_path, trials=2, progress=False)
    assert len(calls) == 8    # resumed: nothing ran again
    typed, conds = sweep.sweep_conditions(STAND, params)
    jobs = [ex.TrialRun(STAND, c, i, str(tmp_path)) for i in range(2) for c in conds]
    with pytest.raises(ConfigError, match=r"--metric no_such_metric: no trial"):
        sweep.sweep_table(jobs, typed, ["no_such_metric"])


def test_sweep_command_runs_trials(tmp_path, capsys):
    """The command end to end: 0.3 s of stand.yaml for two Kp values, in this process."""
    assert main(["sweep", STAND, "--param", "pipeline.controller.Kp=0.2,1.0",
                 "--metric", "max_torque_ratio", "--duration", "0.3",
                 "--out", str(tmp_path), "--quiet"]) == 0
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert [r["pipeline.controller.Kp"] for r in rows] == ["0.2", "1"]
    assert all(0 < float(r["max_torque_ratio.mean"]) < 1 and r["fell"] == "0"
               for r in rows)
    assert (tmp_path / "max_torque_ratio.png").is_file()
    assert "| 0.2 | 1 | 0 | 0 |" in capsys.readouterr().out
    assert not (tmp_path / "Kp=0.2" / "trial_0" / "replay.html").exists()
