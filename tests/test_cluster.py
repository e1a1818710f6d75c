"""Where campaigns run (seiko_drake.cluster, campaign_loop, trial_progress): --cluster,
the missing-Dask error, workers killed mid-trial (local pool and Dask), worker output
kept off the bar, the running trials' simulated time, and the quick grid on a 2-worker
Dask LocalCluster against the local pool (issue #22)."""
import csv
import sys
import tomllib
from pathlib import Path

import pytest

import cluster_trials as ct
from seiko_drake import campaign as cp
from seiko_drake.cluster import DASK_CONFIG, DASK_VERSION, ClusterSpec, parse_cluster
from seiko_drake.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
FATES = ["ok", "die_once", "ok", "die_always", "ok"]


def _rows(out):
    with (Path(out) / "trials.csv").open(newline="") as f:
        return {r["name"]: r for r in csv.DictReader(f)}


@pytest.mark.parametrize("text, spec", [
    (None, ClusterSpec("pool", 3)), ("local:2", ClusterSpec("local", 2)),
    ("tcp://10.0.0.5:8786", ClusterSpec("scheduler", 0, "tcp://10.0.0.5:8786"))])
def test_parse_cluster(text, spec):
    assert parse_cluster(text, 3) == spec


@pytest.mark.parametrize("text", ["local:0", "local:", "local:two", "dask", "10.0.0.5:8786",
                                  "tcp://host", "tcp://host:port"])
def test_parse_cluster_refuses(text):
    with pytest.raises(ConfigError, match=r"--cluster .*expected local:N"):
        parse_cluster(text)


def test_missing_dask_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)   # import distributed fails
    with pytest.raises(ConfigError, match=r'--cluster local:2 needs Dask.*pip install -e '
                                          r'"\.\[cluster\]".*2026\.8\.0'):
        cp.run_campaign(ct.campaign(tmp_path, ["ok"]), tmp_path, cluster="local:2",
                        progress=False)
    from seiko_drake.cli import main
    assert main(["grid", str(ROOT / "diagrams" / "grids" / "grid_quick.yaml"), "--cluster",
                 "tcp://127.0.0.1:1", "--out", str(tmp_path / "g"), "--quiet"]) == 2
    assert not (tmp_path / "g").exists()    # refused before anything ran or was written
    assert main(["sweep", str(ROOT / "diagrams" / "stand.yaml"), "--param",
                 "pipeline.controller.Kp=1", "--metric", "m", "--cluster", "local:2",
                 "--out", str(tmp_path / "s"), "--quiet"]) == 2
    assert not (tmp_path / "s").exists()


def test_the_test_extra_pins_the_cluster_extra():
    """CI installs .[test] only: it holds the same Dask pins as .[cluster], so the Dask
    tests below run in CI (they skip only where Dask is not installed)."""
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    cluster = sorted(extras["cluster"])
    assert cluster == [f"dask=={DASK_VERSION}", f"distributed=={DASK_VERSION}"]
    assert set(cluster) <= {d.split("#")[0].strip() for d in extras["test"]}


def test_inline_trials_report_their_sim_time(tmp_path):
    """In this process: the trial gets a sim_progress callback, rows as usual."""
    rows = []
    c = ct.campaign(tmp_path, ["ok"])
    c = cp.Campaign(c.name, [ct.FakeTrial("t", str(tmp_path), seconds=0.1)], c.run_trial,
                    c.columns, c.row_key)
    cp.run_campaign(c, tmp_path, progress=False)
    rows = _rows(tmp_path)
    assert rows["t"]["reported"] == "1" and rows["t"]["error"] == ""


def _check_killed_campaign(out, rows, *, error):
    """Every trial has its row; the one killed once ran again; the one killed every
    time is an error row; nothing ran more than twice."""
    assert set(rows) == {f"t{i}_{f}" for i, f in enumerate(FATES)}
    assert rows["t1_die_once"]["attempts"] == "2" and rows["t1_die_once"]["error"] == ""
    assert rows["t3_die_always"]["error"].startswith("WorkerDied: ")
    assert error in rows["t3_die_always"]["error"]
    assert len((Path(out) / "t3_die_always.attempts").read_text().split()) == 2
    for name in ("t0_ok", "t2_ok", "t4_ok"):
        assert rows[name]["error"] == "" and rows[name]["reported"] == "1"
    again = cp.run_campaign(ct.campaign(out, FATES), out, progress=False)
    assert again.ran == 0 and again.skipped == 5   # resumed: nothing runs again


def test_pool_worker_killed_mid_trial(tmp_path, capfd):
    """A local pool of 2: a worker SIGKILLed under a trial breaks the pool; the trials
    that had started run again alone (a second death: an error row), the others go to
    a new pool. The workers' output is in workers.log, not on the terminal, and the bar
    shows the running trials' simulated time."""
    r = cp.run_campaign(ct.campaign(tmp_path, FATES), tmp_path, workers=2)
    assert (r.ran, r.remaining) == (5, 0)
    _check_killed_campaign(tmp_path, _rows(tmp_path), error="BrokenProcessPool")
    captured = capfd.readouterr()
    assert ct.WORKER_LINE not in captured.out + captured.err
    assert "running 0.5/2.0s" in captured.err or "running 1.0/2.0s" in captured.err
    assert "t3_die_always: its worker died; running it again alone" in captured.err
    log = (tmp_path / "workers.log").read_text()
    assert log.count(ct.WORKER_LINE) >= 3 * 7   # 7 tries, 3 lines each (2 die after)
    assert not (tmp_path / ".running").exists()


@pytest.fixture(scope="module")
def dask_scheduler():
    """A 2-worker Dask LocalCluster with the local:N settings, for the tcp:// path."""
    pytest.importorskip("distributed")
    import dask
    from distributed import LocalCluster
    with dask.config.set(DASK_CONFIG):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
    yield cluster.scheduler_address
    cluster.close()


def test_dask_worker_killed_mid_trial(tmp_path, dask_scheduler, capfd):
    """On Dask (the tcp:// path, a scheduler with allowed-failures 1): the scheduler
    runs a trial whose worker died on another worker; a second death is KilledWorker,
    recorded as an error row; the running trials' simulated time comes as events."""
    r = cp.run_campaign(ct.campaign(tmp_path, FATES), tmp_path, cluster=dask_scheduler)
    assert (r.ran, r.remaining) == (5, 0)
    _check_killed_campaign(tmp_path, _rows(tmp_path), error="KilledWorker")
    captured = capfd.readouterr()
    assert "running 0.5/2.0s" in captured.err or "running 1.0/2.0s" in captured.err
    assert "t3_die_always: its worker died twice (KilledWorker)" in captured.err


def test_unreachable_scheduler_is_a_config_error(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("seiko_drake.cluster.CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(ConfigError, match=r"tcp://127.0.0.1:1: no Dask scheduler answers"):
        cp.run_campaign(ct.campaign(tmp_path, ["ok"]), tmp_path,
                        cluster="tcp://127.0.0.1:1", progress=False)


# --- the quick grid on a 2-worker LocalCluster against the local pool (slow) ---

@pytest.fixture(scope="module")
def quick_grids(tmp_path_factory):
    """The acceptance commands: the quick grid with the local pool of 2 and with
    --cluster local:2 (6 trials each, ~1.5 min each on 2 idle cores)."""
    pytest.importorskip("distributed")
    from seiko_drake.cli import main
    config = str(ROOT / "diagrams" / "grids" / "grid_quick.yaml")
    outs = {}
    for name, where in (("pool", ["--workers", "2"]), ("dask", ["--cluster", "local:2"])):
        outs[name] = tmp_path_factory.mktemp(name)
        assert main(["grid", config, "--quick", *where, "--out", str(outs[name]),
                     "--quiet"]) == 0
    return outs


def _grid_rows(out):
    from seiko_drake.grid import read_trials_csv
    return sorted(tuple(sorted((k, v) for k, v in r.items() if k != "wall_time_s"))
                  for r in read_trials_csv(out / "trials.csv"))


@pytest.mark.slow
def test_quick_grid_on_a_local_cluster_is_the_pools(quick_grids):
    pool, dask = quick_grids["pool"], quick_grids["dask"]
    rows = _grid_rows(pool)
    assert len(rows) == 6 and all(dict(r)["error"] == "" for r in rows)
    assert all(dict(r)["completed"] == "1" for r in rows if dict(r)["fell"] == "0")
    assert _grid_rows(dask) == rows          # the same rows, order aside (wall time aside)
    assert (dask / "success.csv").read_bytes() == (pool / "success.csv").read_bytes()
    for f in ("success.md", "heatmap.png", "targets.csv", "workers.log"):
        assert (dask / f).is_file() and (pool / f).is_file()


def test_figure_scripts_take_cluster(monkeypatch):
    """The figure scripts' --cluster reaches the runner (run_trials -> run_campaign)."""
    from seiko_drake import experiments as ex
    seen = {}
    monkeypatch.setattr(ex, "run_trials", lambda *a, **kw: seen.update(kw))
    ex.figure_main(["--cluster", "local:3", "--quiet"], description="d", name="n",
                   scenario="s.yaml", conditions=[], keys=[], figure=None, trials=1)
    assert seen["cluster"] == "local:3" and seen["workers"] == 2


def test_a_cluster_without_workers_stops_the_campaign():
    """Trials waiting on a cluster that has lost all its workers (seen under heavy load:
    a nanny that could not restart its worker) stop the campaign, not hang it."""
    import concurrent.futures
    from seiko_drake.campaign_loop import run_on_backend
    from seiko_drake.cluster import Backend

    class NeverRuns(concurrent.futures.Executor):
        def submit(self, fn, /, *args, **kwargs):
            return concurrent.futures.Future()

    class Empty(Backend):
        no_worker_timeout_s = 0.6

        def workers(self):
            return 0
    notes = []
    with pytest.raises(RuntimeError, match=r"no worker for 0.6 s with 2 trials waiting"):
        run_on_backend(Empty(NeverRuns(), name="test cluster", window=2),
                       ct.run_fake, [ct.FakeTrial("a", "."), ct.FakeTrial("b", ".")],
                       on_row=lambda row: None, notify=notes.append)
    assert notes == ["test cluster has no worker: 2 trials wait"]
