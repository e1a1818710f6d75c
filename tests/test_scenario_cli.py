"""Scenario files and the command line, run as a user would (subprocess)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from seiko_drake.errors import ConfigError
from seiko_drake.run import build_scenario
from seiko_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
DIAGRAMS = sorted((ROOT / "diagrams").glob("*.yaml"))


@pytest.mark.parametrize("path", DIAGRAMS, ids=[p.stem for p in DIAGRAMS])
def test_every_scenario_loads_and_builds(path):
    scenario = load_scenario(path)
    built = build_scenario(scenario)
    assert built.diagram.HasInputPort("desired_state") is False  # wired inside
    assert built.station_system.GetInputPort("desired_state").size() == 2 * 25


def test_unknown_key_is_named(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nstation:\n  time_stp: 0.001\n")
    with pytest.raises(ConfigError, match="time_stp"):
        load_scenario(p)


def test_bad_value_is_named(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nduration_s: -3\n")
    with pytest.raises(ConfigError, match="duration_s"):
        load_scenario(p)
    with pytest.raises(ConfigError, match="not found"):
        load_scenario(tmp_path / "missing.yaml")


def test_overrides():
    s = load_scenario(ROOT / "diagrams" / "stand.yaml",
                      overrides="station: {model_errors: {torso_extra_mass_kg: 6.3}}")
    assert s.station.model_errors.torso_extra_mass_kg == 6.3
    assert s.station.time_step == 0.001  # the file's other values are kept


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "seiko_drake.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_run_records_replay_metrics_and_config(tmp_path):
    out = tmp_path / "out"
    r = _cli("run", str(ROOT / "diagrams" / "stand.yaml"), "--record", str(out),
             "--duration", "1.0", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("sim_time_s", "wall_time_s", "realtime_factor", "fell", "min_base_height_m"):
        assert key in metrics
    assert metrics["fell"] is False
    assert metrics["sim_time_s"] == pytest.approx(1.0)
    html = (out / "replay.html").read_text()
    assert html.startswith("<") and "meshcat" in html.lower() and len(html) > 100_000
    assert load_scenario(out / "config.yaml").name == "stand"
    assert (out / "logs.npz").is_file() and (out / "forces.png").is_file()


def test_cli_reports_bad_scenario(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("nme: x\n")
    r = _cli("run", str(p), "--quiet", cwd=tmp_path)
    assert r.returncode == 2
    assert "nme" in r.stderr and "Traceback" not in r.stderr


def test_graph_dot(tmp_path):
    out = tmp_path / "g.dot"
    r = _cli("graph", str(ROOT / "diagrams" / "stand.yaml"), "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert text.startswith("digraph") and "talos_station" in text
