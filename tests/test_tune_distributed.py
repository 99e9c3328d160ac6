"""Two ``neuroadapt tune`` workers on one study in a real PostgreSQL server on loopback.

The server, role and database come from ``scripts/ci-services.sh``; the URL is
``NEUROADAPT_TEST_PG_URL`` (default below).  Without a reachable server the test skips,
with the reason, unless ``CI`` is set: then it fails.
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid

import pytest
import tomli_w

optuna = pytest.importorskip("optuna")

from test_tune import PID_1LINK, POOR  # noqa: E402

from neuroadapt.studies import tune as T  # noqa: E402

URL = os.environ.get("NEUROADAPT_TEST_PG_URL",
                     "postgresql://neuroadapt:neuroadapt@127.0.0.1:5432/neuroadapt_test")


@pytest.fixture
def pg_url():
    import psycopg2

    try:
        psycopg2.connect(URL, connect_timeout=5).close()
    except psycopg2.OperationalError as err:
        reason = f"no PostgreSQL server at {URL.split('@')[-1]} ({str(err).strip().splitlines()[0]})"
        if os.environ.get("CI"):
            pytest.fail(f"{reason}; in CI scripts/ci-services.sh must start it")
        print(f"SKIP: {reason}")
        pytest.skip(reason)
    return T.storage_url(URL)


def _cli(*args):
    return [sys.executable, "-c", "from neuroadapt.faces.cli import main; main()", *args]


@pytest.mark.slow
def test_two_workers_share_one_study_on_postgresql(tmp_path, pg_url):
    n = 16
    name = f"test-{uuid.uuid4().hex[:12]}"
    data = {**PID_1LINK, "study": {"name": name, "sampler": "cmaes", "seed": 0, "trials": n}}
    data["base"] = {**data["base"], "overrides": {**POOR, "simulation.horizon": 5.0}}
    f = tmp_path / "t.toml"
    f.write_text(tomli_w.dumps(data))
    import neuroadapt as na

    na.simulate(T.from_dict(data).base)  # compiled kernels on disk: the workers only load them
    # create the study first so that the two workers do not race to create it
    optuna.create_study(storage=pg_url, study_name=name, direction="minimize")
    try:
        procs = [subprocess.Popen(_cli("tune", str(f), "--storage", pg_url, "--no-report",
                                       "--out", str(tmp_path / f"w{i}")),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for i in range(2)]
        outs = [p.communicate(timeout=900) for p in procs]
        for p, (_, err) in zip(procs, outs):
            assert p.returncode == 0, err
        trials = optuna.load_study(study_name=name, storage=pg_url).get_trials()
        numbers = [tr.number for tr in trials]
        assert numbers == list(range(len(trials)))  # every trial recorded once
        # finished, or failed on a constraint; none left running or interrupted
        assert all(T.counted(tr) for tr in trials), [(tr.number, tr.state.name, tr.user_attrs) for tr in trials]
        # each worker stops when the study holds n; both may finish one more at the end
        assert n <= len(trials) <= n + 1
        workers = {tr.user_attrs["worker"] for tr in trials}
        assert len(workers) == 2, workers  # both worked on the one study
        points = [tuple(sorted(tr.params.items())) for tr in trials]
        assert len(set(points)) == len(points)  # no point evaluated twice
        assert not any((tmp_path / f"w{i}").exists() for i in range(2))  # no SQLite file made
    finally:
        optuna.delete_study(study_name=name, storage=pg_url)
