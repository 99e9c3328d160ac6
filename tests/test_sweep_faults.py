"""Sweeps under faults and on Dask: a Dask LocalCluster (2 and 1 workers) gives the same
table as the local default; a driver killed with SIGKILL resumes to the same bytes; a Dask
worker killed mid-sweep is survived with the same table.  Then hostile sweeps: a million
samples are planned in seconds (a bounded subset is validated up front), an invalid end of a
distribution is refused up front, an invalid later sample stops the sweep in its chunk (local
and on Dask) with the finished chunks kept, each Dask future is dropped once its part is
written, an unreachable scheduler leaves nothing, and a sweep name cannot lead the default
output folder out of the current folder.

The chunks here take a few tenths of a second each (1 s at dt = 1e-4, the MLNN among the
controllers), so that the kills land in the middle of a sweep.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import neuroadapt as na
from neuroadapt.studies import sweep

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

DEF = {
    "name": "faults", "samples": 12, "seed": 5, "chunk_size": 1, "controllers": ["adaptive", "mlnn"],
    "variant": "thesis",
    "base": {"preset": "thesis-2link", "overrides": {"simulation.horizon": 1.0, "simulation.dt": 1e-4}},
    "params": [{"path": "actuator.deadzone.d_plus", "kind": "uniform", "low": 0.25, "high": 0.45},
               {"path": "plant.p3", "kind": "uniform", "low": 0.8, "high": 1.2, "mode": "scale"}],
}
CLI = [sys.executable, "-c", "from neuroadapt.faces.cli import main; main()"]


def sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def n_parts(out: Path) -> int:
    return len(list((out / "parts").glob("chunk-*.parquet"))) if (out / "parts").exists() else 0


def wait_for_parts(out: Path, n: int, timeout: float = 120.0) -> int:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        k = n_parts(out)
        if k >= n:
            return k
        time.sleep(0.01)
    raise AssertionError(f"no {n} part files in {out} after {timeout} s")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted local default run (also compiles / loads the kernels once)."""
    na.simulate(na.preset("thesis-2link", controller="mlnn", overrides={"simulation.horizon": 0.01}))
    out = tmp_path_factory.mktemp("ref") / "out"
    sweep.run(sweep.from_dict(DEF), out, progress=False)
    return out


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    import tomli_w

    f = tmp_path_factory.mktemp("def") / "faults.toml"
    f.write_text(tomli_w.dumps(DEF))
    return f


@pytest.mark.parametrize("n", [2, 1])
def test_local_cluster_gives_the_same_table(reference, tmp_path, n):
    out = tmp_path / "out"
    sweep.run(sweep.from_dict(DEF), out, scheduler=f"local:{n}", progress=False)
    assert sha(out / "samples.parquet") == sha(reference / "samples.parquet")


def test_driver_killed_resumes_to_the_same_bytes(reference, sweep_file, tmp_path):
    out = tmp_path / "out"
    args = [*CLI, "sweep", str(sweep_file), "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        at_kill = wait_for_parts(out, 2)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert at_kill < DEF["samples"], "the sweep finished before it could be killed"
    assert not (out / "samples.parquet").exists()
    kept = {p.name: sha(p) for p in (out / "parts").glob("chunk-*.parquet")}
    assert len(kept) >= at_kill
    r = subprocess.run(args, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    assert {p.name: sha(p) for p in (out / "parts").glob("chunk-*.parquet") if p.name in kept} == kept
    assert sha(out / "samples.parquet") == sha(reference / "samples.parquet")
    assert not list((out / "parts").glob(".*"))


def test_killed_dask_worker_is_survived(reference, tmp_path):
    from dask.distributed import Client, LocalCluster

    out = tmp_path / "out"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids = sorted(client.run(os.getpid).values())
        errors: list[BaseException] = []

        def drive():
            try:
                sweep.run(sweep.from_dict(DEF), out, scheduler=cluster.scheduler_address, progress=False)
            except BaseException as err:  # noqa: BLE001 - reported below
                errors.append(err)

        t = threading.Thread(target=drive)
        t.start()
        at_kill = wait_for_parts(out, 2)
        os.kill(pids[0], signal.SIGKILL)
        t.join(timeout=240)
        assert not t.is_alive()
        assert not errors, errors
        assert at_kill < DEF["samples"], "the sweep finished before the worker could be killed"
    assert sha(out / "samples.parquet") == sha(reference / "samples.parquet")


# ---- bounded validation up front, the rest in its chunk --------------------------------
#: A cheap sweep (one controller, 0.05 s) for the checks below.
TINY = {"name": "tiny", "samples": 4, "seed": 0, "chunk_size": 1, "controllers": ["adaptive"],
        "base": {"preset": "thesis-2link", "overrides": {"simulation.horizon": 0.05}}, "params": []}
D_PLUS = "actuator.deadzone.d_plus"


def _write_def(tmp_path, data, name="s.toml"):
    import tomli_w

    f = tmp_path / name
    f.write_text(tomli_w.dumps(data))
    return f


def test_plan_of_a_million_samples_checks_a_bounded_subset():
    d = sweep.from_dict({**TINY, "samples": 1_000_000, "controllers": ["pid", "adaptive"],
                         "params": [{"path": D_PLUS, "kind": "uniform", "low": 0.25, "high": 0.45},
                                    {"path": "plant.p3", "kind": "normal", "mean": 1.0, "std": 0.01,
                                     "mode": "scale"}]})
    t = time.perf_counter()
    p = sweep.plan(d)
    # every sample would take ~2 h here (a few ms each); the bounded subset is 64 + 2 per controller
    assert time.perf_counter() - t < 20
    assert p.n_chunks == 1_000_000 // TINY["chunk_size"]


def test_an_end_of_a_distribution_that_is_invalid_is_refused_up_front(tmp_path):
    # d_plus = 0.05 is invalid (d_plus minus its amplitude 0.05 must stay > 0); a uniform
    # draw within 1e-12 of it has probability ~2e-12, so only the check of the low end finds it
    data = {**TINY, "params": [{"path": D_PLUS, "kind": "uniform", "low": 0.05, "high": 0.45}]}
    with pytest.raises(na.ScenarioError) as err:
        sweep.plan(sweep.from_dict(data))
    msg = str(err.value)
    assert f"parameter '{D_PLUS}' at 0.05, an end of its distribution" in msg
    assert "field 'actuator.deadzone'" in msg and "must stay > 0" in msg


def _first_invalid(mean: float, std: float, seed: int) -> int:
    """First sample index whose d_plus ~ N(mean, std) (drawn from SeedSequence([seed, i]),
    independently of neuroadapt.studies.sampling) gives an invalid scenario."""
    import numpy as np

    base = na.preset("thesis-2link", controller="adaptive")
    for i in range(10_000):
        v = float(np.random.default_rng(np.random.SeedSequence([seed, i])).normal(mean, std))
        try:
            base.with_overrides({D_PLUS: v})
        except na.ScenarioError:
            return i
    raise AssertionError("no invalid draw")


def test_invalid_sample_after_the_checked_ones_stops_the_sweep_in_its_chunk(tmp_path):
    from typer.testing import CliRunner

    from neuroadapt.faces.cli import app

    # d_plus ~ N(0.35, 0.11): invalid below 0.05 (d_plus minus its amplitude must stay > 0),
    # about 1 draw in 300; a seed whose first invalid sample lies after the checked 64
    mean, std = 0.35, 0.11
    seed = next(s for s in range(100) if 64 < _first_invalid(mean, std, s) < 400)
    bad = _first_invalid(mean, std, seed)
    cs = 16
    data = {**TINY, "seed": seed, "samples": bad + 40, "chunk_size": cs,
            "params": [{"path": D_PLUS, "kind": "normal", "mean": mean, "std": std}]}
    sweep.plan(sweep.from_dict(data))  # the subset checked up front is valid
    f = _write_def(tmp_path, data)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["sweep", str(f), "--out", str(out), "--no-progress"])
    assert r.exit_code == 2, r.output
    text = " ".join(r.output.split())
    assert f"sample {bad} (controller 'adaptive') is not a valid scenario" in text
    assert "field 'actuator.deadzone'" in text  # d_plus - |amplitude| > 0: a rule of that section
    assert "Traceback" not in r.output
    # the chunks before the bad one are kept (resumable), the bad chunk and the table are not
    written = sorted(int(p.stem.split("-")[1]) for p in (out / "parts").glob("chunk-*.parquet"))
    assert written == list(range(bad // cs))
    assert not (out / "samples.parquet").exists()
    assert not list((out / "parts").glob(".*"))


def test_invalid_sample_on_dask_stops_the_sweep_naming_it(tmp_path):
    from dask.distributed import LocalCluster

    mean, std = 0.35, 0.11
    seed = next(s for s in range(100) if 64 < _first_invalid(mean, std, s) < 400)
    bad = _first_invalid(mean, std, seed)
    cs = 64
    d = sweep.from_dict({**TINY, "seed": seed, "samples": bad + 1, "chunk_size": cs,
                         "params": [{"path": D_PLUS, "kind": "normal", "mean": mean, "std": std}]})
    out = tmp_path / "out"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address=None) as cluster:
        with pytest.raises(na.ScenarioError, match=rf"sample {bad} \(controller 'adaptive'\) is not a valid"):
            sweep.run(d, out, scheduler=cluster.scheduler_address, progress=False)
    assert not sweep.part_path(out, bad // cs).exists() and not (out / "samples.parquet").exists()


# ---- Dask: futures dropped once written; an unreachable scheduler ------------------------
def test_each_dask_future_is_dropped_once_its_part_is_written(tmp_path):
    """While chunk k is written, the scheduler has forgotten every chunk written before
    it (the driver holds no future of a saved chunk: a lost worker cannot recompute it)."""
    from dask.distributed import Client, LocalCluster

    data = {**TINY, "samples": 6, "params": [{"path": D_PLUS, "kind": "uniform", "low": 0.3, "high": 0.4}]}
    p = sweep.plan(sweep.from_dict(data))
    key = f"neuroadapt-sweep-{p.digest}-{{}}".format
    written: list[int] = []
    held: list[list[int]] = []
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        tasks = cluster.scheduler.tasks

        def done(k, rows):
            assert [r["sample"] for r in rows] == [k]
            end = time.monotonic() + 10
            while any(key(j) in tasks for j in written) and time.monotonic() < end:
                time.sleep(0.01)
            held.append([j for j in written if key(j) in tasks])
            written.append(k)

        with Client(cluster) as client:
            sweep.drain(sweep._submit(client, p.payload(), list(range(6)), p.digest), list(range(6)), done)
    assert sorted(written) == list(range(6))
    assert held == [[]] * 6


def test_unreachable_scheduler_exits_2_fast_and_leaves_nothing(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from neuroadapt.faces.cli import app

    f = _write_def(tmp_path, TINY)
    monkeypatch.chdir(tmp_path)
    t = time.perf_counter()
    r = CliRunner().invoke(app, ["sweep", str(f), "--scheduler", "tcp://127.0.0.1:1", "--no-progress"])
    elapsed = time.perf_counter() - t
    assert r.exit_code == 2, r.output
    text = " ".join(r.output.split())
    assert "--scheduler 'tcp://127.0.0.1:1': cannot reach the Dask scheduler" in text
    assert "Traceback" not in r.output
    assert elapsed < sweep.CONNECT_TIMEOUT_S + 10
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


# ---- the default output folder stays in the current folder ---------------------------
@pytest.mark.parametrize("name,folder", [("x/../../../escaped", "sweep-x_.._.._.._escaped"),
                                         ("..", "sweep-.."), ("a\\b", "sweep-a_b"),
                                         ("\x1b[2J deadzone", "sweep-_2J_deadzone"), ("ok-1.2_x", "sweep-ok-1.2_x")])
def test_default_out_is_one_safe_path_component(name, folder):
    out = sweep.default_out(sweep.from_dict({**TINY, "name": name}))
    assert str(out) == folder and len(out.parts) == 1 and out.name not in (".", "..")


def test_sweep_named_to_escape_writes_inside_the_current_folder(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from neuroadapt.faces.cli import app

    f = _write_def(tmp_path, {**TINY, "samples": 1, "name": "x/../../../escaped"})
    here = tmp_path / "a" / "b" / "c"
    here.mkdir(parents=True)
    monkeypatch.chdir(here)
    r = CliRunner().invoke(app, ["sweep", str(f), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert [p.name for p in here.iterdir()] == ["sweep-x_.._.._.._escaped"]
    assert (here / "sweep-x_.._.._.._escaped" / "samples.parquet").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "s.toml"]
    assert not list(tmp_path.parent.glob("escaped*")) and not list(tmp_path.glob("escaped*"))
