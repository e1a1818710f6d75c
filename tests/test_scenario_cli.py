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


EXPERIMENTS = ("wall_push", "contact_switch", "damping", "far_reach")


def test_the_experiment_scenarios_exist():
    names = {p.stem for p in DIAGRAMS}
    assert {"stand", "stand_props", *EXPERIMENTS} <= names


@pytest.mark.parametrize("path", DIAGRAMS, ids=[p.stem for p in DIAGRAMS])
def test_every_scenario_loads_and_builds(path):
    scenario = load_scenario(path)
    assert scenario.name == path.stem
    built = build_scenario(scenario)
    assert built.diagram.HasInputPort("desired_state") is False  # wired inside
    assert built.station_system.GetInputPort("desired_state").size() == 2 * 25
    if scenario.pipeline.enabled:
        p = built.pipeline
        assert p is not None and built.timeline is not None
        assert p.retargeting.core.config == scenario.pipeline.retargeting
        assert p.controller.core.config == scenario.pipeline.controller
        for name in ("lambda_d", "lambda_read", "lambda_flex", "contact_state",
                     "retargeting_diagnostics", "controller_diagnostics", "joint_torque"):
            assert name in built.loggers or name == "lambda_read"
        assert all(f"lambda_read_{e}" in built.loggers
                   for e in ("left_foot", "right_foot", "left_hand", "right_hand"))
    else:
        assert built.pipeline is None
    if any(type(e).__name__ == "ExternalPush" for e in scenario.timeline):
        ctx = built.diagram.CreateDefaultContext()
        port = built.station_system.GetInputPort("applied_spatial_force")
        assert port.HasValue(built.station_system.GetMyContextFromRoot(ctx))


def test_experiment_settings():
    wall = load_scenario(ROOT / "diagrams" / "wall_push.yaml")
    assert type(wall.station.props[0]).__name__ == "Wall"
    assert max(e.target_n for e in wall.timeline if type(e).__name__ == "PushTo") == 75.0
    switch = load_scenario(ROOT / "diagrams" / "contact_switch.yaml")
    assert switch.pipeline.initial_contacts == ["left_foot", "right_foot", "right_hand"]
    far = load_scenario(ROOT / "diagrams" / "far_reach.yaml")
    assert far.pipeline.controller.torque_trigger_ratio == 0.6
    assert far.station.model_errors.hand_loads[0].mass_kg == 9.0
    damping = load_scenario(ROOT / "diagrams" / "damping.yaml")
    assert sum(type(e).__name__ == "ExternalPush" for e in damping.timeline) >= 10


@pytest.mark.parametrize("text, match", [
    # unknown key inside a tagged event
    ("pipeline: {enabled: true}\ntimeline:\n  - !Velocity {efector: left_hand}\n", "efector"),
    # unknown event type
    ("pipeline: {enabled: true}\ntimeline:\n  - !Velcity {effector: left_hand}\n", "Velcity"),
    # bad values, named with the entry and the field
    ("pipeline: {enabled: true}\ntimeline:\n  - !Velocity {effector: left_hnd}\n",
     r"timeline\[0\] \(!Velocity\)\.effector"),
    ("pipeline: {enabled: true}\ntimeline:\n  - !Contact {effector: left_hand, time_s: 1}\n"
     "  - !Velocity {effector: left_hand, start_s: 3, end_s: 2}\n",
     r"timeline\[1\] \(!Velocity\)\.end_s"),
    ("pipeline: {enabled: true}\ntimeline:\n  - !Velocity {twist: [0, 0, 1]}\n",
     r"\(!Velocity\)\.twist"),
    ("pipeline: {enabled: true}\ntimeline:\n  - !PushTo {start_s: 1, end_s: 2, target_n: -3}\n",
     r"\(!PushTo\)\.target_n"),
    ("timeline:\n  - !ExternalPush {force: [1, 2]}\n", r"\(!ExternalPush\)\.force"),
    ("timeline:\n  - !ExternalPush {duration_s: -0.1}\n", r"\(!ExternalPush\)\.duration_s"),
    # Retargeting commands without the pipeline
    ("timeline:\n  - !Contact {effector: left_hand, time_s: 1}\n", "pipeline.enabled"),
    # pipeline configs
    ("pipeline: {initial_contacts: [left_foot, rigth_foot]}\n", "initial_contacts"),
    ("pipeline: {controller: {Kp: -1.0}}\n", "Kp"),
    ("pipeline: {controller: {Kpp: 1.0}}\n", "Kpp"),
    ("pipeline: {wrench_filter: {complementary_cutoff_hz: 0.0}}\n", "complementary_cutoff_hz"),
    ("pipeline: {retargeting: {mu: -0.6}}\n", "mu"),
    ("pipeline: {controller: {dt: 0.001}}\n", "dt"),
])
def test_bad_timeline_and_pipeline_entries_are_named(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\n" + text)
    with pytest.raises(ConfigError, match=match):
        load_scenario(p)


def test_unknown_external_push_body_is_named():
    s = load_scenario(overrides="timeline:\n  - !ExternalPush {body: torso_3_link}\n")
    with pytest.raises(ConfigError, match="torso_3_link"):
        build_scenario(s)


def test_no_controller_flag_reaches_the_controller_config():
    from seiko_drake.cli import _load, build_parser
    path = str(ROOT / "diagrams" / "wall_push.yaml")
    assert _load(build_parser().parse_args(["run", path])).pipeline.controller.enabled
    s = _load(build_parser().parse_args(["run", path, "--no-controller"]))
    assert s.pipeline.controller.enabled is False
    assert s.pipeline.controller.torque_trigger_ratio == 0.75   # the rest unchanged
    built = build_scenario(s)
    assert built.pipeline.controller.core.config.enabled is False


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
    # A headless record starts no public Meshcat server (and says nothing about one).
    assert "Meshcat" not in r.stdout + r.stderr
    # The one-line human summary comes before the JSON metrics.
    lines = r.stdout.splitlines()
    assert lines[0] == "stand: 1.0 s simulated in " + lines[0].split(" in ", 1)[1]
    assert "x real time), no fall" in lines[0] and lines[1] == "{"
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


def test_a_fall_exits_with_code_3_and_one_line(tmp_path):
    # The stand scenario pushed over: a 600 N backward push on the torso for 0.4 s.
    push = ("timeline: [!ExternalPush {body: torso_2_link, start_s: 0.1, duration_s: 0.4, "
            "force: [-600, 0, 0]}]")
    r = _cli("run", str(ROOT / "diagrams" / "stand.yaml"), "--duration", "1.5", "--quiet",
             "--set", push, cwd=tmp_path)
    assert r.returncode == 3, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("seiko-drake: stand: the robot fell at ") and "base drop" in line
    assert "Traceback" not in r.stderr
    from seiko_drake.cli import fall_line
    assert fall_line({"scenario": "wall_push", "fell": True, "fell_at_s": 4.05,
                      "initial_base_height_m": 1.0, "min_base_height_m": 0.69}) == (
        "wall_push: the robot fell at 4.05 s (base drop 0.31 m)")


def test_graph_dot(tmp_path):
    out = tmp_path / "g.dot"
    r = _cli("graph", str(ROOT / "diagrams" / "stand.yaml"), "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert text.startswith("digraph") and "robot_station" in text


# -- the command line as a new user meets it ----------------------------------------------
def _parse(*argv):
    from seiko_drake.cli import build_parser
    return build_parser().parse_args(list(argv))


def test_set_value_of_wrong_type_names_the_key_and_the_set_option():
    from seiko_drake.cli import _load
    path = str(ROOT / "diagrams" / "wall_push.yaml")
    with pytest.raises(ConfigError) as e:
        _load(_parse("run", path, "--set", "duration_s: abc"))
    assert str(e.value) == "--set 'duration_s: abc': duration_s: expected a float, got 'abc'"
    with pytest.raises(ConfigError, match=r"^--set 'pipeline: \{controller: \{Kp: x\}\}': "
                       r"pipeline\.controller\.Kp: expected a float, got 'x'$"):
        _load(_parse("run", path, "--set", "pipeline: {controller: {Kp: x}}"))
    # several --set: each is applied in order, the bad one is the one named
    s = _load(_parse("run", path, "--set", "duration_s: 2", "--set", "fall: {base_drop_m: 0.3}"))
    assert (s.duration_s, s.fall.base_drop_m) == (2.0, 0.3)
    with pytest.raises(ConfigError, match=r"^--set 'fall: \{base_tilt_deg: \[1\]\}': "
                       r"fall\.base_tilt_deg: expected a float, got a list \[1\]$"):
        _load(_parse("run", path, "--set", "duration_s: 2", "--set", "fall: {base_tilt_deg: [1]}"))
    # not a mapping at all (a user writing key=value)
    with pytest.raises(ConfigError, match=r"^--set 'duration_s=3': expected a YAML mapping"):
        _load(_parse("run", path, "--set", "duration_s=3"))


@pytest.mark.parametrize("text, message", [
    ("pipeline:\n  controller:\n    Kp: abc\n",
     "pipeline.controller.Kp: expected a float, got 'abc'"),
    ("pipeline: {enabled: maybe}\n",
     "pipeline.enabled: expected a bool (true or false), got 'maybe'"),
    ("pipeline: {controller: {run_init_iterations: 2.5}}\n",
     "pipeline.controller.run_init_iterations: expected an int, got 2.5"),
    ("pipeline: {initial_contacts: left_foot}\n",
     "pipeline.initial_contacts: expected a list, got 'left_foot'"),
    ("pipeline: {enabled: true}\ntimeline:\n  - !Contact {effector: left_hand, time_s: 1}\n"
     "  - !PushTo {target_n: high}\n",
     "timeline[1] (!PushTo).target_n: expected a float, got 'high'"),
    ("station: {props: [!Wall {distance: [1, 2]}]}\n",
     "station.props[0] (!Wall).distance: expected a float, got a list [1, 2]"),
    ("station: {model_errors: {hand_loads: [{mass_kg: heavy}]}}\n",
     "station.model_errors.hand_loads[0].mass_kg: expected a float, got 'heavy'"),
    ("station: 3\n", "station: expected a mapping of StationConfig keys, got 3"),
])
def test_file_value_of_wrong_type_names_the_file_and_the_full_key_path(tmp_path, text, message):
    p = tmp_path / "x.yaml"
    p.write_text("name: x\n" + text)
    with pytest.raises(ConfigError) as e:
        load_scenario(p)
    assert str(e.value) == f"{p}: {message}"


def test_unknown_key_is_named_by_its_path_with_a_suggestion(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("pipeline: {controler: {Kp: 1.0}}\n")
    with pytest.raises(ConfigError, match=r"x\.yaml: pipeline\.controler: unknown key "
                       r"\(did you mean 'controller'\?\)"):
        load_scenario(p)


def test_bad_tag_lists_the_allowed_tags_by_name(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("pipeline: {enabled: true}\ntimeline:\n  - !Velcity {effector: left_hand}\n")
    with pytest.raises(ConfigError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert msg == (f"{p}: timeline[0]: unknown tag !Velcity (did you mean !Velocity?); "
                   "allowed: !Velocity, !Contact, !MoveTo, !Push, !PushTo, !ExternalPush")
    p.write_text("station: {props: [!Door {}]}\n")
    with pytest.raises(ConfigError) as e:
        load_scenario(p)
    assert "station.props[0]: unknown tag !Door; allowed: !Wall, !SideWall" in str(e.value)
    assert "<class" not in str(e.value)


@pytest.mark.parametrize("value", ["-1", "0", "nan", "inf", "abc"])
def test_bad_duration_is_a_usage_error(capsys, value):
    with pytest.raises(SystemExit) as e:
        _parse("run", "diagrams/stand.yaml", "--duration", value)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument --duration:" in err and "Traceback" not in err
    assert ("must be > 0 s" if value != "abc" else "expected a number of seconds") in err


def test_duration_rule_is_the_scenario_rule():
    assert _parse("run", "x.yaml", "--duration", "0.25").duration == 0.25
    with pytest.raises(ConfigError, match="duration_s must be > 0"):
        load_scenario(overrides="duration_s: 0")


def test_version():
    from importlib.metadata import version
    r = _cli("--version", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"seiko-drake {version('seiko-drake')} (drake "
                               f"{version('drake')}")
    import seiko_drake
    assert seiko_drake.__version__ == version("seiko-drake")


def test_summary_line():
    from seiko_drake.cli import summary_line
    m = {"scenario": "wall_push", "sim_time_s": 12.0, "wall_time_s": 31.4, "fell": False,
         "fell_at_s": None, "error": None, "qp_failures": 0, "push_force_rms_error_n": 1.957}
    assert summary_line(m) == ("wall_push: 12.0 s simulated in 31.4 s (0.38x real time), "
                               "no fall, plateau RMS error 1.96 N")
    m.update(fell=True, fell_at_s=3.456, qp_failures=2, push_force_rms_error_n=None,
             error="RuntimeError at t = 3.5 s")
    assert summary_line(m) == ("wall_push: 12.0 s simulated in 31.4 s (0.38x real time), "
                               "stopped by an error, FELL at 3.46 s, 2 QP failures")


def test_meshcat_run_without_a_terminal_does_not_wait_for_enter(tmp_path):
    r = subprocess.run([sys.executable, "-m", "seiko_drake.cli", "run",
                        str(ROOT / "diagrams" / "stand.yaml"), "--meshcat", "--duration", "0.1"],
                       cwd=tmp_path, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    assert "EOFError" not in r.stderr and "Traceback" not in r.stderr
    assert "stdin is not a terminal" in r.stderr
    assert "Meshcat: http" in r.stdout


def test_record_meshcat_is_loopback_and_ephemeral(tmp_path, monkeypatch):
    """The Meshcat that only builds replay.html listens on localhost, on a port of the OS's
    choosing (not the 7000+ range of a live --meshcat view)."""
    import pydrake.geometry
    from seiko_drake.run import run_scenario
    real, made = pydrake.geometry.Meshcat, []

    def spy(*args):
        made.append(args)
        m = real(*args)
        made.append(m.port())
        return m

    monkeypatch.setattr(pydrake.geometry, "Meshcat", spy)
    run_scenario(load_scenario(ROOT / "diagrams" / "stand.yaml"), record_dir=tmp_path,
                 progress=False, duration_s=0.05)
    (params,), port = made
    assert params.host == "localhost" and params.port == 0
    assert not 7000 <= port <= 7999
    assert (tmp_path / "replay.html").stat().st_size > 100_000


@pytest.mark.parametrize("old, new", [
    ("pipeline: {retargeting: {dt: 0.004}}", "pipeline.period_s"),
    ("pipeline: {controller: {dt: 0.004}}", "pipeline.period_s"),
    ("pipeline: {wrench_filter: {dt: 0.004}}", "pipeline.period_s"),
    ("pipeline: {retargeting: {command: {dt: 0.004}}}", "pipeline.period_s"),
    ("pipeline: {retargeting: {lookahead_s: 0.01}}", "pipeline.lookahead_s"),
    ("pipeline: {controller: {lookahead_s: 0.01}}", "pipeline.lookahead_s"),
    ("pipeline: {retargeting: {torque_ratio: 0.6}}", "pipeline.retargeting.torque_limit_ratio"),
    ("pipeline: {controller: {torque_ratio: 0.6}}", "pipeline.controller.torque_trigger_ratio"),
])
def test_old_keys_are_refused_naming_the_new_one(old, new):
    with pytest.raises(ConfigError, match=f"was replaced: use {new}"):
        load_scenario(overrides=old)


def test_the_period_and_lookahead_are_set_once_for_every_system():
    sc = load_scenario(ROOT / "diagrams" / "wall_push.yaml",
                       overrides="pipeline: {period_s: 0.004, lookahead_s: 0.01}")
    built = build_scenario(sc)
    p = built.pipeline
    for system in (p.retargeting, p.controller, p.wrench_filter):
        assert system.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == 0.004
    assert p.retargeting.core.dt == p.controller.core.dt == 0.004
    assert p.retargeting.core.lookahead_s == p.controller.core.lookahead_s == 0.01
    assert p.retargeting.core.commands.dt == p.retargeting.core.push_filter.dt == 0.004
    with pytest.raises(ConfigError, match="pipeline.period_s"):
        load_scenario(overrides="pipeline: {period_s: 0.0}")
    # the filters' cut-offs are checked against the period
    with pytest.raises(ConfigError, match="lowpass_cutoff_hz"):
        load_scenario(overrides="pipeline: {period_s: 0.2}")


def test_a_bad_range_names_the_override_that_brought_it():
    with pytest.raises(ConfigError, match="^--set 'duration_s: 0': .*duration_s must be > 0"):
        load_scenario(ROOT / "diagrams" / "wall_push.yaml", overrides=["duration_s: 0"],
                      overrides_source="--set")
    with pytest.raises(ConfigError, match="wall_push.yaml: .*duration_s must be > 0"):
        bad = ROOT / "diagrams" / "wall_push.yaml"
        text = bad.read_text().replace("duration_s: 30.0", "duration_s: -1.0")
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "wall_push.yaml"
            p.write_text(text)
            load_scenario(p)
