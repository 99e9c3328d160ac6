"""Sweeps under faults and on Dask: a Dask LocalCluster (2 and 1 workers) gives the same
table as the local default; a driver killed with SIGKILL resumes to the same bytes; a Dask
worker killed mid-sweep is survived with the same table.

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
from neuroadapt import sweep

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

DEF = {
    "name": "faults", "samples": 12, "seed": 5, "chunk_size": 1, "controllers": ["adaptive", "mlnn"],
    "variant": "thesis",
    "base": {"preset": "thesis-2link", "overrides": {"simulation.horizon": 1.0, "simulation.dt": 1e-4}},
    "params": [{"path": "actuator.deadzone.d_plus", "kind": "uniform", "low": 0.25, "high": 0.45},
               {"path": "plant.p3", "kind": "uniform", "low": 0.8, "high": 1.2, "mode": "scale"}],
}
CLI = [sys.executable, "-c", "from neuroadapt.cli import main; main()"]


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
    sweep.run(sweep.from_dict(DEF), out, progress=False, report=False)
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
    sweep.run(sweep.from_dict(DEF), out, scheduler=f"local:{n}", progress=False, report=False)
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
                sweep.run(sweep.from_dict(DEF), out, scheduler=cluster.scheduler_address, progress=False,
                          report=False)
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
