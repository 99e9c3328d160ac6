"""The light install: simulating, comparing and reproducing need no optional dependency;
``sweep`` and ``tune`` without their extra exit 2 with the ``pip install`` line.

The optional packages are hidden from a subprocess by a ``sys.meta_path`` finder that
refuses to import them, as if they were not installed.  The slow test builds a fresh venv
from the repository without extras.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OPTIONAL = ("dask", "distributed", "optuna", "cmaes", "psycopg2", "sqlalchemy", "alembic", "control")

BLOCKER = textwrap.dedent(f"""
    import sys

    class _Block:
        # an optional dependency that is not installed
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in {OPTIONAL!r}:
                raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
            return None

    sys.meta_path.insert(0, _Block())
""")


def run_blocked(code: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", BLOCKER + textwrap.dedent(code)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def test_core_dependencies_exclude_the_optional_ones():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = " ".join(meta["dependencies"]).lower()
    for name in ("dask", "optuna", "cmaes", "psycopg"):
        assert name not in core
    extras = meta["optional-dependencies"]
    assert {"sweep", "tune", "postgres", "all", "test"} <= set(extras)
    assert any("dask" in d for d in extras["sweep"]) and any("optuna" in d for d in extras["tune"])
    assert any("psycopg2" in d for d in extras["postgres"])
    assert "neuroadapt[all]" in extras["test"]  # the test extra installs everything the tests need


def test_run_compare_reproduce_path_without_optional_packages(tmp_path):
    code = """
    import json, sys
    import neuroadapt as na, neuroadapt.faces.cli, neuroadapt.studies.reproduce, neuroadapt.studies.comparison
    from typer.testing import CliRunner
    from neuroadapt.faces.cli import app
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in {optional!r})
    s = na.preset("thesis-2link", controller="pid", overrides={{"simulation.horizon": 0.05, "simulation.dt": 1e-3}})
    ise = na.simulate(s).metrics["ise"]
    cmp = na.compare(s, ["pid", "adaptive"])
    runner = CliRunner()
    run = runner.invoke(app, ["run", "thesis-2link", "--controller", "pid", "--json",
                              "--set", "simulation.horizon=0.05", "--set", "simulation.dt=1e-3"])
    sweep = runner.invoke(app, ["sweep", "{sweep_file}", "--out", "o"])
    tune = runner.invoke(app, ["tune", "{tune_file}", "--out", "t"])
    bench = runner.invoke(app, ["bench", "--short"])
    print(json.dumps({{"loaded": loaded, "ise": ise, "rows": list(cmp.metrics.index), "run": run.exit_code,
                      "sweep": [sweep.exit_code, sweep.stderr], "tune": [tune.exit_code, tune.stderr],
                      "bench": [bench.exit_code, bench.stderr]}}))
    """
    sweep_file = ROOT / "examples" / "sweeps" / "deadzone.toml"
    tune_file = ROOT / "examples" / "tune" / "pid-1link.toml"
    p = run_blocked(code.format(optional=OPTIONAL, sweep_file=sweep_file, tune_file=tune_file), tmp_path)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["loaded"] == []
    assert out["ise"] > 0 and out["rows"] == ["pid", "adaptive"] and out["run"] == 0
    for cmd, extra in (("sweep", "sweep"), ("tune", "tune"), ("bench", "bench")):
        code_, text = out[cmd]
        assert code_ == 2, text
        assert f'pip install "neuroadapt[{extra}]"' in text, text
        assert "Traceback" not in text
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written


def test_import_does_not_load_optional_packages():
    """``python -X importtime -c "import neuroadapt, neuroadapt.faces.cli"`` lists no optional package."""
    p = subprocess.run([sys.executable, "-X", "importtime", "-c", "import neuroadapt, neuroadapt.faces.cli"],
                       env={**os.environ, "PYTHONPATH": str(ROOT / "src")}, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    modules = {line.split("|")[-1].strip().split(".")[0] for line in p.stderr.splitlines() if "|" in line}
    assert not modules & set(OPTIONAL), modules & set(OPTIONAL)


def _core_closure() -> set[str]:
    """The distributions ``pip install neuroadapt`` (no extras) needs: the core
    requirements of pyproject.toml and, recursively, theirs (markers evaluated here)."""
    import importlib.metadata as md

    from packaging.requirements import Requirement

    todo = [(Requirement(r), ()) for r in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
            ["dependencies"]]
    seen: dict[str, tuple] = {}
    while todo:
        req, extras = todo.pop()
        name = req.name.lower().replace("_", "-")
        want = tuple(sorted(set(extras) | set(req.extras)))
        if name in seen and set(want) <= set(seen[name]):
            continue
        seen[name] = tuple(sorted(set(seen.get(name, ())) | set(want)))
        for sub in md.distribution(name).requires or []:
            r = Requirement(sub)
            if r.marker is None or any(r.marker.evaluate({"extra": e}) for e in ("", *seen[name])):
                todo.append((r, r.extras))
    return set(seen)


@pytest.mark.slow
def test_venv_with_only_the_core_dependencies_reproduces(tmp_path):
    """A fresh venv (no system site) holding only the core dependency closure of
    pyproject.toml, linked from this interpreter's site-packages (``pip check`` verifies that
    the closure is complete), neuroadapt installed into it with ``pip install --no-deps -e``
    (editable: the kernels compiled by earlier tests are reused; a copy would compile
    them all again; pip fetches only the build backend), then ``neuroadapt reproduce thesis`` runs and ``neuroadapt sweep`` /
    ``tune`` exit 2 naming their extra.  Dask, Optuna, cmaes, psycopg2 are not importable
    there.  About 3 minutes; the same check with a real ``pip install <repo>`` from the
    package index is :func:`test_fresh_venv_without_extras_reproduces`."""
    import importlib.metadata as md
    import sysconfig

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    host = Path(sysconfig.get_paths()["purelib"])
    closure = _core_closure()
    assert not closure & {"dask", "distributed", "optuna", "cmaes", "psycopg2-binary"}, closure
    for name in closure:
        dist = md.distribution(name)
        tops = {Path(str(f)).parts[0] for f in dist.files or [] if not str(f).startswith("..")}
        for top in tops:
            src, dst = host / top, site / top
            if src.exists() and not dst.exists() and top != "__pycache__":
                dst.symlink_to(src)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    chk = subprocess.run([str(py), "-m", "pip", "check"], env=env, capture_output=True, text=True, timeout=300)
    assert chk.returncode == 0, chk.stdout + chk.stderr
    # --no-deps: nothing but neuroadapt itself is installed (its build backend, setuptools,
    # comes into pip's isolated build environment, from pip's cache or the index)
    pip = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "-e", str(ROOT)], env=env,
                         capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stderr[-2000:]
    chk = subprocess.run([str(py), "-m", "pip", "check"], env=env, capture_output=True, text=True, timeout=300)
    assert chk.returncode == 0, chk.stdout + chk.stderr  # neuroadapt's own requirements are all there
    gone = subprocess.run([str(py), "-c", "import importlib.util as u; print([m for m in ('dask', 'optuna', "
                           "'cmaes', 'psycopg2') if u.find_spec(m)])"], env=env, capture_output=True, text=True)
    assert gone.stdout.strip() == "[]", gone.stdout + gone.stderr
    exe = venv / "bin" / "neuroadapt"
    r = subprocess.run([str(exe), "reproduce", "thesis", "--out", str(tmp_path / "rep")], env=env, cwd=tmp_path,
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "rep" / "report.html").exists() and (tmp_path / "rep" / "table_5_1.csv").exists()
    for cmd, f in (("sweep", ROOT / "examples" / "sweeps" / "deadzone.toml"),
                   ("tune", ROOT / "examples" / "tune" / "pid-1link.toml")):
        s = subprocess.run([str(exe), cmd, str(f), "--out", str(tmp_path / cmd)], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=600)
        assert s.returncode == 2 and f'pip install "neuroadapt[{cmd}]"' in " ".join(s.stderr.split()), s.stderr
        assert not (tmp_path / cmd).exists()


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("NEUROADAPT_TEST_PIP") != "1",
                    reason="installs from the package index (about 10 minutes); set NEUROADAPT_TEST_PIP=1")
def test_fresh_venv_without_extras_reproduces(tmp_path):
    """A fresh venv, ``pip install <repo>`` without extras (pip may take the wheels from its
    cache), then ``neuroadapt reproduce thesis``: the light install carries the main job.
    ``neuroadapt sweep`` there exits 2 naming the extra.  Needs network access or a warm
    pip cache; skipped when pip cannot install the core dependencies."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    py = bindir / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    pip = subprocess.run([str(py), "-m", "pip", "install", "--quiet", str(ROOT)], env=env, capture_output=True,
                         text=True, timeout=1200)
    if pip.returncode != 0:
        pytest.skip(f"pip could not install the core dependencies: {pip.stderr[-500:]}")
    listed = subprocess.run([str(py), "-m", "pip", "list", "--format=json"], env=env, capture_output=True,
                            text=True, check=True).stdout
    names = {d["name"].lower() for d in json.loads(listed)}
    assert not names & {"dask", "distributed", "optuna", "cmaes", "psycopg2-binary"}
    exe = bindir / "neuroadapt"
    r = subprocess.run([str(exe), "reproduce", "thesis", "--out", str(tmp_path / "rep")], env=env, cwd=tmp_path,
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "rep" / "report.html").exists()
    s = subprocess.run([str(exe), "sweep", str(ROOT / "examples" / "sweeps" / "deadzone.toml"), "--out",
                        str(tmp_path / "sw")], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert s.returncode == 2 and 'pip install "neuroadapt[sweep]"' in " ".join(s.stderr.split())
