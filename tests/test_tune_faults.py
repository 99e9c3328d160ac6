"""Tuning under hostile input and faults: invalid Monte Carlo draws are refused before any
trial, concurrent creation of one new SQLite study, and storage secrets never shown."""

from __future__ import annotations

import copy
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest
import tomli_w

optuna = pytest.importorskip("optuna")
import sqlalchemy.exc  # noqa: E402
from sqlalchemy.engine import make_url  # noqa: E402
from test_tune import PID_1LINK  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

import neuroadapt as na  # noqa: E402
from neuroadapt.studies import tune as T  # noqa: E402
from neuroadapt.faces.cli import app  # noqa: E402

D_PLUS = "actuator.deadzone.d_plus"
#: A fast tune file: 0.5 s runs, 2 trials, a Monte Carlo set of 2 (held out: 2).
FAST = copy.deepcopy(PID_1LINK)
FAST["base"]["overrides"] = {**FAST["base"]["overrides"], "simulation.horizon": 0.5}
FAST["monte_carlo"].update(samples=2, holdout_samples=2)
FAST["study"].update(trials=2)


def write(tmp_path, data, name="t.toml"):
    p = tmp_path / name
    p.write_text(tomli_w.dumps(data))
    return p


def invoke(*args):
    r = CliRunner().invoke(app, list(args))
    return r.exit_code, r.output


# ---- invalid Monte Carlo draws: refused before any trial, nothing written ---------------
def _valid(d_plus: float) -> bool:
    try:
        na.preset("thesis-1link", controller="pid").with_overrides({D_PLUS: d_plus})
        return True
    except na.ScenarioError:
        return False


def test_invalid_held_out_draw_is_refused_before_any_trial(tmp_path, monkeypatch):
    # d_plus ~ U(0, 0.4) is invalid below 0.05 (d_plus minus its amplitude 0.05 must stay
    # > 0); the draws, computed here from SeedSequence([seed, i]) independently:
    data = copy.deepcopy(PID_1LINK)
    mc = data["monte_carlo"]
    mc.update(samples=3, holdout_samples=16, param=[{"path": D_PLUS, "kind": "uniform", "low": 0.0, "high": 0.4}])

    def draws(seed, n):
        return [float(np.random.default_rng(np.random.SeedSequence([seed, i])).uniform(0.0, 0.4)) for i in range(n)]

    assert all(map(_valid, draws(mc["seed"], 3)))  # the tuning set is valid: trials would run
    bad = next(i for i, v in enumerate(draws(mc["holdout_seed"], 16)) if not _valid(v))

    def no_simulation(*_a, **_k):
        raise AssertionError("a trial ran")

    monkeypatch.setattr(T, "simulate_batch", no_simulation)
    f = write(tmp_path, data)
    code, out = invoke("tune", str(f), "--out", str(tmp_path / "out"))
    assert code == 2, out
    text = " ".join(out.split())
    assert f"sample {bad} of the held-out set (seed {mc['holdout_seed']}) is not a valid scenario" in text
    assert "field 'actuator.deadzone'" in text and "Traceback" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.toml"]  # no out/, no study.db


def test_invalid_tuning_draw_is_refused_with_its_index_and_field():
    data = copy.deepcopy(FAST)
    data["monte_carlo"].update(samples=8, param=[{"path": "plant.J", "kind": "normal", "mean": 0.0, "std": 1.0}])
    v = [float(np.random.default_rng(np.random.SeedSequence([1, i])).normal(0.0, 1.0)) for i in range(8)]
    bad = next(i for i, x in enumerate(v) if x <= 0)  # plant.J must be > 0
    with pytest.raises(T.TuneFileError) as err:
        T.from_dict(data)
    msg = str(err.value)
    assert f"sample {bad} of the tuning set (seed 1)" in msg and "field 'plant.J'" in msg


# ---- two tunes creating one new SQLite study at the same time ----------------------------
def test_storage_creation_race_is_retried(tmp_path, monkeypatch):
    """The loser of a concurrent creation gets an integrity error (here: the first
    attempt, injected); it retries and opens the study the winner made."""
    real = optuna.storages.RDBStorage
    calls = []

    class Racing(real):
        def __init__(self, *args, **kwargs):
            calls.append(1)
            if len(calls) == 1:
                real(*args, **kwargs)  # the other process creates the storage first ...
                raise sqlalchemy.exc.IntegrityError(  # ... and this one's own insert collides
                    "INSERT INTO alembic_version", {}, sqlite3.IntegrityError("UNIQUE constraint failed"))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(optuna.storages, "RDBStorage", Racing)
    st = T.open_study(T.from_dict(FAST), T.default_storage(tmp_path))
    assert len(calls) == 2 and st.study_name == "pid"
    # other errors are not retried
    calls.clear()
    with pytest.raises(T.TuneFileError, match="cannot open the study storage"):
        T.open_study(T.from_dict(FAST), "nosuchdb://x")
    assert len(calls) == 1


RACE = """
import sys, time
from neuroadapt.faces.cli import main
import neuroadapt.studies.tune, optuna, sqlalchemy  # imported before the start: the runs meet in open_study
start = float(sys.argv.pop(1))
while time.time() < start:
    pass
main()
"""


@pytest.mark.slow
def test_two_tunes_create_the_same_new_sqlite_study_at_once(tmp_path):
    f = write(tmp_path, FAST)
    out = tmp_path / "out"
    na.simulate(T.from_dict(FAST).base)  # compiled kernels on disk
    for rnd in range(2):  # the race is lost about every other time without the retry
        o = out / str(rnd)
        start = time.time() + 10
        procs = [subprocess.Popen([sys.executable, "-c", RACE, str(start), "tune", str(f), "--out", str(o),
                                   "--no-report"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for _ in range(3)]
        outs = [p.communicate(timeout=300) for p in procs]
        for p, (_, err) in zip(procs, outs):
            assert p.returncode == 0, err
        trials = optuna.load_study(study_name="pid", storage=T.default_storage(o)).get_trials()
        assert len({tr.user_attrs["worker"] for tr in trials}) == 3  # each one ran trials in the one study
        assert [tr.number for tr in trials] == list(range(len(trials)))


# ---- storage secrets: never shown ----------------------------------------------------------
@pytest.mark.parametrize("url,secret,shown", [
    ("postgresql://user:p@ss@host:5432/db", "p@ss", "postgresql://user:***@host:5432/db"),
    ("postgresql://user:a:b/c@host/db", "a:b/c", "postgresql://user:***@host/db"),
    ("postgresql://user:p%40ss@host/db", "p@ss", "postgresql://user:***@host/db"),
    ("postgresql://user@host/db?password=secret&sslmode=require", "secret",
     "postgresql://user@host/db?password=***&sslmode=require"),
    ("mysql+pymysql://u@h/d?sslpassword=k3y", "k3y", "mysql+pymysql://u@h/d?sslpassword=***"),
])
def test_storage_url_keeps_the_password_and_shows_none_of_it(url, secret, shown):
    assert T.redact(url) == shown
    u = make_url(T.storage_url(url))  # what SQLAlchemy connects with
    assert (u.password or u.query.get("password") or u.query.get("sslpassword")) == secret
    assert u.host in ("host", "h") and u.database in ("db", "d")
    # a driver message quoting the URL or the password
    text = T.mask(f"cannot connect to {url} with {secret!r} ({T.storage_url(url)})", url)
    assert secret not in text and secret.split("@")[-1] not in text and shown in text


def test_sqlite_paths_are_passed_as_given():
    for url in ("sqlite:////data/a@b/study.db", "sqlite:///rel.db", "sqlite:///:memory:"):
        assert T.storage_url(url) == url and T.redact(url) == url


@pytest.mark.parametrize("url,pieces", [
    ("postgresql://neuroadapt:wr@ng-s3cret@127.0.0.1:1/neuroadapt_test", ["wr@ng", "ng-s3cret", "s3cret"]),
    ("postgresql://neuroadapt@127.0.0.1:1/neuroadapt_test?password=s3cret", ["s3cret"]),
])
def test_unreachable_storage_error_shows_no_password(tmp_path, url, pieces):
    f = write(tmp_path, FAST)
    code, out = invoke("tune", str(f), "--out", str(tmp_path / "o"), "--storage", url)
    assert code == 2, out
    assert "cannot open the study storage" in out and "Connection refused" in " ".join(out.split())
    assert "***" in out and "Traceback" not in out
    for p in pieces:
        assert p not in out
    assert not (tmp_path / "o").exists()


def test_wrong_postgresql_password_with_at_is_not_shown(tmp_path):
    psycopg2 = pytest.importorskip("psycopg2")
    try:
        psycopg2.connect("postgresql://neuroadapt:neuroadapt@127.0.0.1:5432/neuroadapt_test", connect_timeout=5).close()
    except psycopg2.OperationalError:
        pytest.skip("no PostgreSQL server on 127.0.0.1:5432 (scripts/ci-services.sh starts it)")
    f = write(tmp_path, FAST)
    url = "postgresql://neuroadapt:wr@ng-s3cret@127.0.0.1:5432/neuroadapt_test"
    code, out = invoke("tune", str(f), "--out", str(tmp_path / "o"), "--storage", url)
    assert code == 2, out
    text = " ".join(out.split())
    # the password reached the server whole (SQLAlchemy alone would send "wr" to host "ng-s3cret@127.0.0.1")
    assert 'password authentication failed for user "neuroadapt"' in text
    assert "postgresql://neuroadapt:***@127.0.0.1:5432/neuroadapt_test" in text
    for p in ("wr@ng", "ng-s3cret", "s3cret"):
        assert p not in out


def test_password_in_the_query_appears_in_no_output_or_file(tmp_path):
    f = write(tmp_path, FAST)
    out = tmp_path / "o"
    out.mkdir()
    url = f"sqlite:///{out / 'mine.db'}?password=s3cret"  # SQLite ignores it (with a warning)
    code, text = invoke("tune", str(f), "--out", str(out), "--storage", url)
    assert code == 0, text
    assert "s3cret" not in text
    files = sorted(p.name for p in out.iterdir())
    for name in ("best.toml", "trials.csv", "summary.json", "report.md", "report.html"):
        assert name in files
    for p in out.iterdir():
        if p.suffix != ".db":
            assert b"s3cret" not in p.read_bytes(), p.name
