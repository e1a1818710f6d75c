"""The campaign runner (seiko_drake.campaign): executors, resume rule, typed replaces."""
import concurrent.futures
import csv
import dataclasses
import math

import pytest

from seiko_drake import campaign as cp
from seiko_drake.errors import ConfigError


@pytest.mark.parametrize("workers", [1, 2])
def test_every_item_once_in_any_order(workers):
    got = []
    with cp.local_executor(workers) as ex:
        cp.map_unordered(math.sqrt, [4.0, 9.0, 16.0], ex, window=2, on_result=got.append)
    assert sorted(got) == [2.0, 3.0, 4.0]


@pytest.mark.parametrize("workers", [1, 2])
def test_an_error_propagates(workers):
    with pytest.raises(ValueError), cp.local_executor(workers) as ex:
        cp.map_unordered(math.sqrt, [4.0, -1.0, 9.0], ex, window=workers)


@dataclasses.dataclass(frozen=True)
class _Trial:
    cell: str
    index: int
    speed: float = 1.0

    @property
    def key(self):
        return (self.cell, self.index)

    @property
    def label(self):
        return f"{self.index} of {self.cell}"

    def target(self):
        return {"speed": self.speed}


COLUMNS = ("cell", "index", "speed", "value", "commit")


def _row_key(r):
    return (r["cell"], int(r["index"]))


def _campaign(trials, run, **kw):
    return cp.Campaign("test", trials, run, COLUMNS, _row_key, **kw)


def _trials(n=3, speed=1.0):
    return [_Trial(c, i, speed) for i in range(n) for c in ("a", "b")]


def _row(t):
    return {"cell": t.cell, "index": t.index, "speed": t.speed, "value": t.index * 10}


def test_run_campaign_resumes_in_parts(tmp_path):
    calls = []

    def run(t):
        # each finished trial is in trials.csv before the next one starts
        assert len(cp.read_trials_csv(tmp_path / "trials.csv", "cell")) == len(calls)
        calls.append(t.key)
        return _row(t)

    summaries = []
    c = _campaign(_trials(), run, summarize=lambda out: summaries.append(out) or "s")
    r = cp.run_campaign(c, tmp_path, limit=4, progress=False)
    assert (r.total, r.skipped, r.ran, r.remaining, r.summary) == (6, 0, 4, 2, "s")
    assert calls == [t.key for t in _trials()[:4]]
    r = cp.run_campaign(c, tmp_path, progress=False)
    assert (r.skipped, r.ran, r.remaining) == (4, 2, 0)
    assert calls == [t.key for t in _trials()]
    r = cp.run_campaign(c, tmp_path, progress=False)
    assert r.ran == 0 and len(calls) == 6 and summaries == [tmp_path] * 3
    with (tmp_path / "trials.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [_row_key(r) for r in rows] == calls and rows[5]["value"] == "20"


def test_resume_refuses_a_row_that_ran_with_another_target(tmp_path):
    cp.run_campaign(_campaign(_trials(2), _row), tmp_path, progress=False)
    faster = _campaign(_trials(2, speed=2.0), _row)
    with pytest.raises(ConfigError, match=r"trial 0 of a ran with speed 1.0, but this "
                                          r"test now gives it speed 2.0"):
        cp.run_campaign(faster, tmp_path, progress=False)
    # fewer trials: the other rows are left alone, unless foreign rows are refused
    assert cp.run_campaign(_campaign(_trials(1), _row), tmp_path, progress=False).ran == 0
    with pytest.raises(ConfigError, match=r"trial \('a', 1\) is not one of the trials"):
        cp.run_campaign(_campaign(_trials(1), _row, foreign_rows=False), tmp_path,
                        progress=False)


def test_any_executor_and_unique_keys(tmp_path):
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        r = cp.run_campaign(_campaign(_trials(), _row), tmp_path, executor=pool,
                            workers=2, progress=False)
    assert r.ran == 6 and len(cp.read_trials_csv(tmp_path / "trials.csv", "cell")) == 6
    with pytest.raises(ValueError, match="unique"):
        cp.run_campaign(_campaign(_trials() * 2, _row), tmp_path, progress=False)
    with pytest.raises(ConfigError, match="limit"):
        cp.run_campaign(_campaign(_trials(), _row), tmp_path, limit=-1, progress=False)


def test_a_failing_trial_stops_the_campaign_and_keeps_the_finished_rows(tmp_path):
    def run(t):
        if t.index == 1:
            raise RuntimeError("boom")
        return _row(t)
    with pytest.raises(RuntimeError, match="boom"):
        cp.run_campaign(_campaign(_trials(), run), tmp_path, progress=False)
    assert len(cp.read_trials_csv(tmp_path / "trials.csv", "cell")) == 2


@dataclasses.dataclass
class _Inner:
    x: float = 1.0
    ys: list = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class _Outer:
    name: str = "o"
    inner: _Inner = dataclasses.field(default_factory=_Inner)


def test_replace_fields():
    o = _Outer()
    p = cp.replace_fields(o, {"inner.x": 2.0, "name": "p"})
    assert p == _Outer("p", _Inner(2.0)) and o == _Outer()   # the original is unchanged
    assert cp.replace_fields(o, [("inner.x", 3.0), ("inner.x", 4.0)]).inner.x == 4.0
    with pytest.raises(ConfigError, match=r"inner.z: _Inner has no field 'z'"):
        cp.replace_fields(o, {"inner.z": 1})
    with pytest.raises(ConfigError, match=r"name.x: str has no field 'x'"):
        cp.replace_fields(o, {"name.x": 1})


def test_trial_rng_is_per_index():
    a = cp.trial_rng(3, 1).uniform(size=3)
    assert (a == cp.trial_rng(3, 1).uniform(size=3)).all()
    assert not (a == cp.trial_rng(3, 2).uniform(size=3)).any()
    assert not (a == cp.trial_rng(4, 1).uniform(size=3)).any()
