"""Robustness grid runner (seiko_drake.grid): config, enumeration, resume, summaries."""
import csv
import dataclasses
import typing
from pathlib import Path

import numpy as np

import pytest

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from seiko_drake import grid, grid_targets
from seiko_drake.campaign import check_resumed_rows, replace_fields
from seiko_drake.errors import ConfigError
from seiko_drake.scenario import load_scenario
from seiko_drake.station import HandLoad
from seiko_drake.timeline import TimelineEvent

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"
# Not diagrams/*.yaml: test_scenario_cli loads every diagrams/*.yaml as a scenario.
GRIDS = DIAGRAMS / "grids"
TRIAL_SCENARIOS = Path(__file__).resolve().parent / "data" / "grid_trial_scenarios.yaml"


def _write(tmp_path, text, name="g.yaml"):
    p = tmp_path / name
    p.write_text(f"base_scenario: {DIAGRAMS / 'far_reach.yaml'}\n" + text)
    return p


def test_shipped_configs_load():
    cfg, base = grid.load_grid_config(GRIDS / "grid.yaml")
    assert base == GRIDS / "grid_base.yaml"
    assert cfg.velocities_cm_s == [2, 5, 10, 20, 40]
    assert cfg.masses_kg == [0, 3, 6, 9, 12]
    assert cfg.variants == list(grid.VARIANTS) and cfg.trials_per_cell == 10
    assert cfg.protocol.reach == "edge"
    # grid_base.yaml: the reference's default trigger ratio (not the far-reach experiment's 0.6).
    assert load_scenario(base).pipeline.controller.torque_trigger_ratio == 0.75
    # (The count without the 10 edge probes, ~35 s: test_edge_reach_* probe one.)
    uniform = dataclasses.replace(cfg, protocol=dataclasses.replace(cfg.protocol,
                                                                    reach="uniform"))
    assert len(grid.enumerate_trials(uniform, base)) == 5 * 5 * 3 * 10
    assert cfg.protocol.load_at == "wrist"
    assert cfg.protocol.settle_s == 4.0 and cfg.protocol.standing_drop_m == 0.05
    quick, _ = grid.load_grid_config(GRIDS / "grid.yaml", quick=True)
    assert len(grid.enumerate_trials(quick, base)) == 6
    small, _ = grid.load_grid_config(GRIDS / "grid_quick.yaml")
    assert grid.enumerate_trials(small, base) == grid.enumerate_trials(quick, base)


@pytest.mark.parametrize("text, field", [
    ("velocities_cm_s: [2.0, -5.0]\n", "velocities_cm_s[1]"),
    ("masses_kg: []\n", "masses_kg"),
    ("variants: [full, closed_loop]\n", "variants[1]"),
    ("trials_per_cell: 0\n", "trials_per_cell"),
    ("protocol: {distance_m: [0.5, 0.3]}\n", "protocol.distance_m"),
    ("protocol: {effector: right_hand}\n", "protocol.effector"),
    ("protocol: {settle_s: -1.0}\n", "protocol.settle_s"),
    ("protocol: {load_at: elbow}\n", "protocol.load_at"),
    ("protocol: {reach: far}\n", "protocol.reach"),
    ("protocol: {edge_margin_m: -0.1}\n", "protocol.edge_margin_m"),
    ("protocol: {edge_probe_speed_cm_s: 0.0}\n", "protocol.edge_probe_speed_cm_s"),
    ("protocol: {speed: 3.0}\n", "speed"),           # unknown key
    ("trials_per_cell: many\n", "trials_per_cell"),  # bad type
    ("quick: {trials_per_cell: 0}\n", "quick"),
])
def test_config_errors_name_the_field(tmp_path, text, field):
    with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        grid.load_grid_config(_write(tmp_path, text), quick="quick" in text)


def test_missing_base_scenario(tmp_path):
    p = tmp_path / "g.yaml"
    p.write_text("base_scenario: nowhere.yaml\n")
    with pytest.raises(ConfigError, match="base_scenario"):
        grid.load_grid_config(p)


def test_trial_targets_and_scenario(tmp_path):
    cfg, base = grid.load_grid_config(_write(tmp_path, "trials_per_cell: 3\nseed: 7\n"))
    trials = grid.enumerate_trials(cfg, base)
    assert len({t.key for t in trials}) == len(trials)
    # Seeded: the same target for trial i in every cell, different across i.
    by_index = {}
    for t in trials:
        by_index.setdefault(t.trial, set()).add((t.distance_m, t.direction))
    assert all(len(s) == 1 for s in by_index.values())
    assert len({next(iter(s)) for s in by_index.values()}) == 3
    for s in by_index.values():
        d, u = next(iter(s))
        assert 0.35 <= d <= 0.45 and abs(sum(c * c for c in u) - 1) < 1e-6 and u[0] > 0.8
    assert grid.enumerate_trials(cfg, base) == trials  # reproducible
    # Trial-index-major: any prefix of a run in parts covers the cells evenly.
    n_cells = 5 * 5 * 3
    assert [t.trial for t in trials] == [i for i in range(3) for _ in range(n_cells)]
    assert len({(t.variant, t.velocity_cm_s, t.mass_kg) for t in trials[:n_cells]}) == n_cells
    t = next(t for t in trials if t.variant == "open_loop" and t.mass_kg == 6.0)
    sc = grid.trial_scenario(t)
    assert not sc.pipeline.controller.enabled and sc.pipeline.enabled
    assert sc.pipeline.initial_contacts == ["left_foot", "right_foot"]
    assert [(h.effector, h.mass_kg) for h in sc.station.model_errors.hand_loads] == [
        ("left_hand", 6.0)]
    out, back = sc.timeline
    v = t.velocity_cm_s / 100
    assert out.effector == back.effector == "left_hand"
    assert out.end_s - out.start_s == pytest.approx(t.distance_m / v)
    assert back.end_s - back.start_s == pytest.approx(out.end_s - out.start_s)
    assert [a + b for a, b in zip(out.twist, back.twist)] == pytest.approx([0] * 6)
    assert sc.duration_s == pytest.approx(back.end_s + cfg.protocol.settle_s)
    nt = next(t for t in trials if t.variant == "no_torque_limits" and t.mass_kg == 0.0)
    sc = grid.trial_scenario(nt)
    assert sc.pipeline.controller.enabled and not sc.pipeline.controller.torque_limits
    assert sc.station.model_errors.hand_loads == []


def _write_trials_csv(path, rows):
    """A trials.csv as the runner writes it (missing columns left empty)."""
    with Path(path).open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=grid.TRIAL_COLUMNS, restval="")
        w.writeheader()
        w.writerows(rows)


def _fake_trial(trial):
    """No simulation: falls when fast and heavy, except the full variant."""
    fell = (trial.velocity_cm_s * trial.mass_kg > 100 and trial.variant != "full")
    m = {"fell": fell, "fell_at_s": 3.0 if fell else None, "error": None,
         "sim_time_s": 3.0 if fell else trial.duration_s}
    return grid.trial_row(trial, m, wall_time_s=0.0)


def test_run_grid_resumes(tmp_path):
    cfg, base = grid.load_grid_config(_write(
        tmp_path, "velocities_cm_s: [5.0, 20.0]\nmasses_kg: [0.0, 9.0]\ntrials_per_cell: 2\n"))
    out = tmp_path / "out"
    calls = []

    def counting(trial):
        calls.append(trial.key)
        return _fake_trial(trial)

    first = grid.enumerate_trials(cfg, base)[:5]
    out.mkdir()
    _write_trials_csv(out / "trials.csv", [_fake_trial(t) for t in first])  # interrupted
    # an earlier run of this grid left its config behind
    (out / "grid_config.yaml").write_text(yaml_dump_typed(cfg))
    # A part of 7 trials: the next ones in order (trial index 0 of the last 7 cells).
    r = grid.run_grid(cfg, base, out, workers=1, trial_fn=counting, progress=False, limit=7)
    assert r["skipped"] == 5 and r["ran"] == 7 and r["remaining"] == 12
    assert calls == [t.key for t in grid.enumerate_trials(cfg, base)[5:12]]
    assert {k[3] for k in calls} == {0}
    assert (out / "success.md").is_file()
    r = grid.run_grid(cfg, base, out, workers=1, trial_fn=counting, progress=False)
    assert r["total"] == 24 and r["skipped"] == 12 and r["ran"] == 12
    assert set(calls).isdisjoint({t.key for t in first})
    rows = grid.read_trials_csv(out / "trials.csv")
    assert len(rows) == 24 and len(grid.done_keys(rows)) == 24
    calls.clear()
    r = grid.run_grid(cfg, base, out, workers=1, trial_fn=counting, progress=False)
    assert calls == [] and r["ran"] == 0
    s = r["summary"]
    assert s["full"][(20.0, 9.0)] == (2, 2) and s["open_loop"][(20.0, 9.0)] == (0, 2)
    assert grid.overall(s["no_torque_limits"]) == (6, 8)
    for f in ("success.csv", "success.md", "heatmap.png"):
        assert (out / f).stat().st_size > 0
    # another grid into the same folder is refused
    other = dataclasses.replace(cfg, seed=1)
    with pytest.raises(ConfigError, match="another grid"):
        grid.run_grid(other, base, out, workers=1, trial_fn=counting, progress=False)


def test_summaries_from_synthetic_csv(tmp_path):
    rows = []
    for variant, ok in (("open_loop", 1), ("full", 3)):
        for v in (2.0, 40.0):
            for m in (0.0, 12.0):
                for i in range(3):
                    rows.append({"variant": variant, "velocity_cm_s": v, "mass_kg": m,
                                 "trial": i, "success": int(i < ok or m == 0)})
    rows.append(dict(rows[0]))  # a duplicate row counts once
    _write_trials_csv(tmp_path / "trials.csv", rows)
    s = grid.write_summaries(tmp_path)
    assert s["open_loop"][(2.0, 12.0)] == (1, 3) and s["open_loop"][(40.0, 0.0)] == (3, 3)
    assert grid.overall(s["open_loop"]) == (8, 12) and grid.overall(s["full"]) == (12, 12)
    with (tmp_path / "success.csv").open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == 8
    assert {r["trials"] for r in table} == {"3"}
    md = (tmp_path / "success.md").read_text()
    assert "## open_loop: 8/12 = 67%" in md and "| 12 | 1/3 | 1/3 |" in md
    assert "## full: 12/12 = 100%" in md
    assert (tmp_path / "heatmap.png").read_bytes()[:4] == b"\x89PNG"
    # full stands in the four loaded trials 1-2 where open_loop falls, never the reverse
    assert "| full vs open_loop | 12 | 8 | 0 | 4 | 0 | 0.12 | - |" in md
    assert "- only full stood (vs open_loop): 2 cm/s 12 kg #1, 2 cm/s 12 kg #2" in md


def test_mcnemar_exact_p_values():
    assert grid.mcnemar_exact_p(0, 0) == 1.0
    assert grid.mcnemar_exact_p(5, 0) == pytest.approx(2 / 32)  # 2 * 0.5**5
    assert grid.mcnemar_exact_p(3, 1) == pytest.approx(2 * (1 + 4) / 16)
    assert grid.mcnemar_exact_p(1, 3) == grid.mcnemar_exact_p(3, 1)
    assert grid.mcnemar_exact_p(2, 2) == 1.0  # capped: both tails overlap
    assert grid.mcnemar_exact_p(40, 0) < 1e-11
    with pytest.raises(ValueError, match="discordant"):
        grid.mcnemar_exact_p(-1, 2)


def test_paired_comparison_pairs_only_common_trials():
    def row(variant, v, m, i, ok):
        return {"variant": variant, "velocity_cm_s": str(v), "mass_kg": str(m),
                "trial": str(i), "success": str(ok)}
    rows = [row("full", 2, 9, 0, 1), row("no_torque_limits", 2, 9, 0, 0),
            row("full", 5, 9, 2, 0), row("no_torque_limits", 5, 9, 2, 1),
            row("full", 2, 9, 1, 1), row("no_torque_limits", 2, 9, 1, 1),
            dict(row("full", 40, 12, 0, 0), fell="1", fell_at_s="10.5"),
            dict(row("no_torque_limits", 40, 12, 0, 0), fell="1", fell_at_s="10.0"),
            # fell without a recorded time (an error): no fall delay
            dict(row("full", 40, 12, 1, 0), fell="1", fell_at_s=""),
            dict(row("no_torque_limits", 40, 12, 1, 0), fell="1", fell_at_s="9.0"),
            row("full", 2, 0, 7, 1),  # no partner trial: not a pair
            row("no_torque_limits", 2, 9, 0, 1)]  # a later row of a key wins
    c = grid.paired_comparison(rows, "full", "no_torque_limits")
    assert (c["pairs"], c["both"], c["neither"]) == (5, 2, 2)
    assert c["a_only"] == [] and c["b_only"] == [(5.0, 9.0, 2)]
    assert c["p_value"] == 1.0
    assert c["fall_delay_s"] == [pytest.approx(0.5)]  # full fell 0.5 s later
    md = grid.success_markdown({"full": {}, "no_torque_limits": {}}, [c])
    assert "| full vs no_torque_limits | 5 | 2 | 2 | 0 | 1 | 1 | 1 / 0, +0.50 s |" in md


def test_summaries_name_the_engine_when_it_is_not_drake(tmp_path):
    cfg, _ = grid.load_grid_config(GRIDS / "grid.yaml")
    assert grid.grid_title(cfg) == grid.grid_title() == "Robustness grid (paper Fig. 7)"
    mujoco = dataclasses.replace(cfg, engine="mujoco")
    assert grid.grid_title(mujoco) == "Robustness grid (paper Fig. 7) on the MuJoCo station"
    md = grid.success_markdown({"full": {}}, title=grid.grid_title(mujoco))
    assert md.startswith("# Robustness grid (paper Fig. 7) on the MuJoCo station\n")


# The quick grid end to end (CLI, local pool of 2, and on a Dask LocalCluster):
# tests/test_cluster.py::test_quick_grid_on_a_local_cluster_is_the_pools.


def test_trial_load_position_reaches_the_station(tmp_path):
    cfg, base = grid.load_grid_config(_write(tmp_path, "protocol: {load_at: wrist}\n"))
    t = next(t for t in grid.enumerate_trials(cfg, base) if t.mass_kg == 9.0)
    sc = grid.trial_scenario(t)
    assert [(h.effector, h.mass_kg, h.at) for h in sc.station.model_errors.hand_loads] == [
        ("left_hand", 9.0, "wrist")]


def test_success_needs_the_base_standing_at_the_end(tmp_path):
    """A trial that ends with a fall under way (base already down, thresholds not yet
    crossed) is not a success when protocol.standing_drop_m is set."""
    cfg, base = grid.load_grid_config(_write(tmp_path, "protocol: {standing_drop_m: 0.05}\n"))
    t = grid.enumerate_trials(cfg, base)[0]
    m = {"fell": False, "fell_at_s": None, "error": None, "sim_time_s": t.duration_s}
    assert grid.trial_row(t, {**m, "final_base_drop_m": 0.01}, wall_time_s=0.0)["success"] == 1
    row = grid.trial_row(t, {**m, "final_base_drop_m": 0.07}, wall_time_s=0.0)
    assert row["success"] == 0 and row["fell"] == 0 and row["final_base_drop_m"] == 0.07
    cfg0, _ = grid.load_grid_config(_write(tmp_path, "protocol: {settle_s: 1.0}\n", "h.yaml"))
    t0 = grid.enumerate_trials(cfg0, base)[0]
    assert grid.trial_row(t0, {**m, "final_base_drop_m": 0.07}, wall_time_s=0.0)["success"] == 1


def test_edge_reach_is_where_the_retargeting_stops_the_hand(tmp_path):
    """reach: edge puts the target where the Retargeting alone (unloaded model) stops the
    hand: the hand tracks the probe up to there, then stalls on the Retargeting's own
    bounds (measured: the hip pitch at its 0.65 torque bound, arm stretched)."""
    cfg, base = grid.load_grid_config(GRIDS / "grid.yaml")
    d, u = grid.trial_target(cfg, 1, base)
    e = grid.protocol_edge_reach(cfg.protocol, u, base)
    assert e.qp_failures == 0 and e.stalled
    assert 0.55 < e.reach_m < 0.8          # well past the old uniform [0.35, 0.45] m
    assert d == pytest.approx(e.reach_m - cfg.protocol.edge_margin_m, abs=1e-4)
    # The Retargeting's torque bound (retargeting.torque_limit_ratio) binds at the edge.
    assert e.max_torque_ratio == pytest.approx(0.65, abs=0.01)
    assert e.max_torque_joint in ("leg_left_3_joint", "leg_right_3_joint")
    # The same direction as in the uniform mode (the same random draws).
    uniform = dataclasses.replace(cfg, protocol=dataclasses.replace(cfg.protocol,
                                                                    reach="uniform"))
    assert grid.trial_target(uniform, 1, base)[1] == u
    # A probe shorter than the edge has not stalled and reports the hand's progress.
    short = grid.edge_reach(str(base), tuple(np.asarray(u) / np.linalg.norm(u)),
                            speed_m_s=0.1, max_m=0.2)
    assert not short.stalled and 0.15 < short.reach_m < 0.2
    grid.write_targets_csv(tmp_path / "targets.csv", dataclasses.replace(
        cfg, trials_per_cell=2), base)
    rows = list(csv.DictReader((tmp_path / "targets.csv").open()))
    assert [r["trial"] for r in rows] == ["0", "1"]
    assert float(rows[1]["distance_m"]) == d and rows[1]["edge_stalled"] == "1"


def test_grid_base_lets_the_hand_reach_40_cm_s():
    """The grid's top speed is realised: with the reference's teleoperation filters
    (0.2 m/s bang-bang, 0.03 m anchor ball) a 0.4 m/s command moves the hand at ~0.19
    m/s; grid_base.yaml's filters let it move at the commanded speed."""
    from seiko_drake.layout import default_layout
    from seiko_drake.retargeting import (RetargetingCommand, RetargetingConfig,
                                         SeikoRetargetingCore)
    sc = load_scenario(GRIDS / "grid_base.yaml")
    k = default_layout().index("left_hand")

    def hand_speed(config):
        core = SeikoRetargetingCore(config=config)
        m, s, cmd = core.model, core.initial_state(), RetargetingCommand.zero()
        for _ in range(1250):              # the 2 s start ramp, then 0.5 s at rest
            s, _ = core.step(s, cmd)
        cmd.velocity[k, 3] = 0.4
        xs = []
        for i in range(550):               # 1.1 s forward (the hand is at the edge at ~1.5 s)
            s, _ = core.step(s, cmd)
            if (i + 1) % 50 == 0:
                m.set_configuration(s.q)
                xs.append(m.effector_pose("left_hand")[1][0])
        return max(np.diff(xs)) / 0.1       # the top speed over 0.1 s windows

    assert hand_speed(RetargetingConfig()) < 0.22
    # Measured: 0.22 m/s after 0.1 s, 0.36 after 0.5 s, 0.41 at 0.9-1.1 s.
    assert hand_speed(sc.pipeline.retargeting) == pytest.approx(0.4, abs=0.03)


def _edge_grid_folder(tmp_path, distances=(0.61, 0.66)):
    """An edge grid (2 trial indices, 3 cells each) and a folder resumed from it: its
    config, a targets.csv with made-up distances and one trial that used them."""
    cfg, base = grid.load_grid_config(_write(
        tmp_path, "velocities_cm_s: [5.0]\nmasses_kg: [0.0]\ntrials_per_cell: 2\n"
                  "protocol: {reach: edge}\n"))
    out = tmp_path / "out"
    out.mkdir()
    (out / "grid_config.yaml").write_text(yaml_dump_typed(cfg))
    targets = [(d, grid.seeded_target(cfg, i)[1]) for i, d in enumerate(distances)]
    with (out / "targets.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=grid.TARGET_COLUMNS)
        w.writeheader()
        for i, (d, u) in enumerate(targets):
            w.writerow({"trial": i, "distance_m": d, "direction_x": u[0],
                        "direction_y": u[1], "direction_z": u[2]})
    first = grid.enumerate_trials(cfg, base, targets)[0]
    _write_trials_csv(out / "trials.csv", [_fake_trial(first)])
    return cfg, base, out


def test_resumed_edge_grid_reads_its_targets_instead_of_probing(tmp_path, monkeypatch):
    cfg, base, out = _edge_grid_folder(tmp_path)

    def no_probe(*args, **kwargs):
        raise AssertionError("a resumed grid probed the edge again")
    monkeypatch.setattr(grid_targets, "protocol_edge_reach", no_probe)
    ran = []

    def counting(trial):
        ran.append(trial)
        return _fake_trial(trial)
    r = grid.run_grid(cfg, base, out, workers=1, trial_fn=counting, progress=False)
    assert r["skipped"] == 1 and r["ran"] == 5
    assert {(t.trial, t.distance_m) for t in ran} == {(0, 0.61), (1, 0.66)}
    assert grid.read_targets_csv(out / "targets.csv", cfg)[1][0] == 0.66
    # not this grid's targets: other directions, or another number of trial indices
    other = dataclasses.replace(cfg, seed=cfg.seed + 1)
    assert grid.read_targets_csv(out / "targets.csv", other) is None
    more = dataclasses.replace(cfg, trials_per_cell=3)
    assert grid.read_targets_csv(out / "targets.csv", more) is None
    assert grid.read_targets_csv(out / "missing.csv", cfg) is None


def test_resume_refuses_trials_run_with_other_targets(tmp_path):
    cfg, base, out = _edge_grid_folder(tmp_path)
    rows = grid.read_trials_csv(out / "trials.csv")
    rows[0]["distance_m"] = "0.5"  # as if the edge probe had changed since that trial
    _write_trials_csv(out / "trials.csv", rows)
    with pytest.raises(ConfigError, match=r"trial 0 .* ran with distance_m 0.5"):
        grid.run_grid(cfg, base, out, workers=1, trial_fn=_fake_trial, progress=False)
    # a row of a trial index the grid does not have (a hand-edited trials.csv)
    _write_trials_csv(out / "trials.csv", [dict(rows[0], distance_m="0.61", trial="2")])
    with pytest.raises(ConfigError, match=r"trial \('open_loop', 5.0, 0.0, 2\) is not "
                                          r"one of the trials of this grid"):
        grid.run_grid(cfg, base, out, workers=1, trial_fn=_fake_trial, progress=False)


def _committed_grid_trials(sample=(0, 37, 151, 302, 488, 749)):
    """Some trials of the committed full grid (its targets read back, not probed)."""
    out = Path(__file__).resolve().parents[1] / "examples" / "results" / "grid"
    cfg, base = grid.load_grid_config(GRIDS / "grid.yaml")
    targets = grid.read_targets_csv(out / "targets.csv", cfg)
    trials = grid.enumerate_trials(cfg, base, targets)
    return [trials[i] for i in sample]


def _sample_trials():
    quick, base = grid.load_grid_config(GRIDS / "grid.yaml", quick=True)
    return grid.enumerate_trials(quick, base) + _committed_grid_trials()


@dataclasses.dataclass
class TrialChanges:
    """What a trial changes in its base scenario (tests/data/grid_trial_scenarios.yaml)."""
    key: typing.List[str] = dataclasses.field(default_factory=list)
    name: str = ""
    description: str = ""
    duration_s: float = 0.0
    hand_loads: typing.List[HandLoad] = dataclasses.field(default_factory=list)
    pipeline_enabled: bool = False
    initial_contacts: typing.List[str] = dataclasses.field(default_factory=list)
    controller_enabled: bool = False
    torque_limits: bool = False
    timeline: typing.List[TimelineEvent] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class TrialChangesFile:
    trials: typing.List[TrialChanges] = dataclasses.field(default_factory=list)


_CHANGED = {"name": "name", "description": "description", "duration_s": "duration_s",
            "hand_loads": "station.model_errors.hand_loads",
            "pipeline_enabled": "pipeline.enabled",
            "initial_contacts": "pipeline.initial_contacts",
            "controller_enabled": "pipeline.controller.enabled",
            "torque_limits": "pipeline.controller.torque_limits", "timeline": "timeline"}


def _get(obj, path):
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _changes(trial, scenario) -> TrialChanges:
    return TrialChanges(key=[str(k) for k in trial.key],
                        **{f: _get(scenario, path) for f, path in _CHANGED.items()})


def test_trial_scenarios_are_the_recorded_ones():
    """Each sampled trial's Scenario is its base scenario with the recorded changes
    (written by the YAML-override path that the typed one replaced) and no other."""
    expected = yaml_load_typed(schema=TrialChangesFile, filename=str(TRIAL_SCENARIOS))
    trials = _sample_trials()
    assert {t.variant for t in trials} == set(grid.VARIANTS)
    assert {t.mass_kg for t in trials} >= {0.0, 12.0}
    assert [c.key for c in expected.trials] == [[str(k) for k in t.key] for t in trials]
    for t, want in zip(trials, expected.trials):
        sc = grid.trial_scenario(t)
        assert _changes(t, sc) == want, t
        base = load_scenario(t.base_scenario)
        unchanged = replace_fields(sc, {p: _get(base, p) for p in _CHANGED.values()})
        assert unchanged == base, t


RESULTS = Path(__file__).resolve().parents[1] / "examples" / "results" / "grid"
MUJOCO_RESULTS = RESULTS.parent / "grid_mujoco"


@pytest.mark.parametrize("folder, engine", [(RESULTS, "drake"), (MUJOCO_RESULTS, "mujoco")],
                         ids=["drake", "mujoco"])
def test_committed_grid_summaries_rebuild_byte_identical(tmp_path, folder, engine):
    """examples/results/grid/ and grid_mujoco/: success.csv and success.md rebuilt from
    the trials.csv are the committed ones; every trial of the grid is there, and ran
    with the targets of the Drake grid's targets.csv (the targets are the
    Retargeting's alone, so one file serves both engines)."""
    cfg, base = grid.load_grid_config(GRIDS / "grid.yaml")
    cfg = dataclasses.replace(cfg, engine=engine)
    assert (folder / "grid_config.yaml").read_text() == yaml_dump_typed(cfg)
    (tmp_path / "trials.csv").write_bytes((folder / "trials.csv").read_bytes())
    grid.write_summaries(tmp_path, cfg)
    for name in ("success.csv", "success.md"):
        assert (tmp_path / name).read_bytes() == (folder / name).read_bytes(), name
    assert (folder / "targets.csv").read_bytes() == (RESULTS / "targets.csv").read_bytes()
    targets = grid.read_targets_csv(RESULTS / "targets.csv", cfg)
    assert targets is not None
    rows = grid.read_trials_csv(folder / "trials.csv")
    assert len(rows) == 750 and len(grid.done_keys(rows)) == 750
    trials = grid.enumerate_trials(cfg, base, targets)
    check_resumed_rows(rows, grid.grid_campaign(cfg, trials))   # raises if not
    assert grid.done_keys(rows) == {t.key for t in trials}


@pytest.mark.slow
def test_committed_grid_targets_rebuild_byte_identical(tmp_path):
    """The 10 edge probes of the committed grid (~35 s) give its targets.csv again."""
    cfg, base = grid.load_grid_config(GRIDS / "grid.yaml")
    grid.write_targets_csv(tmp_path / "targets.csv", cfg, base)
    assert ((tmp_path / "targets.csv").read_bytes()
            == (RESULTS / "targets.csv").read_bytes())
