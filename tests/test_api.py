"""The Python API: one function per command, the same one the command line calls.

Short horizons (0.2–0.5 s, dt = 1e-3) keep each run fast.
"""

from __future__ import annotations

import json
import pydoc

import pandas as pd
import pytest
from typer.testing import CliRunner

import neuroadapt as na
from neuroadapt.faces.cli import app
from neuroadapt.simulation.metrics import UNITS

SHORT = {"simulation.horizon": 0.2, "simulation.dt": 1e-3}


def test_compare_returns_metrics_and_results():
    cmp = na.compare("thesis-2link", ["pid", "adaptive", "mlnn:corrected"], overrides=SHORT)
    assert list(cmp.metrics.index) == ["pid", "adaptive", "mlnn/corrected"]
    assert list(cmp.results) == ["pid", "adaptive", "mlnn/corrected"]
    for label, r in cmp.results.items():
        assert isinstance(r, na.Result)
        # each row is its own run: the same as simulating that scenario alone
        assert cmp.metrics.loc[label, "ise"] == na.simulate(cmp.scenarios[label]).metrics["ise"]
    assert cmp.scenarios["mlnn/corrected"].controller.variant == "corrected"
    assert cmp.metrics.attrs["units"]["ise"] == "rad² s"
    # the same as the command line's table
    r = CliRunner().invoke(app, ["compare", "thesis-2link", "-c", "pid,adaptive,mlnn:corrected", "--json",
                                 "--set", "simulation.horizon=0.2", "--set", "simulation.dt=1e-3"])
    assert r.exit_code == 0, r.stderr
    rows = json.loads(r.stdout)["rows"]
    assert [row["ise"] for row in rows] == list(cmp.metrics["ise"])


def test_compare_controller_overrides_and_errors():
    s = na.preset("thesis-2link", overrides=SHORT)
    cmp = na.compare(s, "pid,adaptive", overrides={"controller.K": 9.0})
    assert cmp.scenarios["adaptive"].controller.K == 9.0  # pid has no K: it is left alone
    with pytest.raises(na.ScenarioError, match="did you mean 'pid'"):
        na.compare(s, ["pdi"])
    with pytest.raises(na.ScenarioError, match="must be > 0 N m"):
        na.compare(s, ["pid"], match_effort=-1.0)


def test_sweep_returns_samples_and_summary(tmp_path):
    d = {"name": "api", "samples": 3, "seed": 1, "chunk_size": 2, "controllers": ["pid", "adaptive"],
         "base": {"preset": "thesis-2link", "overrides": SHORT},
         "params": [{"path": "actuator.deadzone.d_plus", "kind": "uniform", "low": 0.3, "high": 0.6}]}
    res = na.sweep(d, out=tmp_path / "sw")
    assert isinstance(res.samples, pd.DataFrame) and len(res.samples) == 6
    assert res.samples.equals(pd.read_parquet(tmp_path / "sw" / "samples.parquet"))
    summ = res.summary
    ise = summ[(summ["controller"] == "pid") & (summ["metric"] == "ise")].iloc[0]
    pid = res.samples[res.samples["controller"] == "pid"]["ise"]
    assert ise["median"] == pytest.approx(pid.median()) and ise["worst"] == pid.max()
    assert (tmp_path / "sw" / "report.html").exists()
    # the module is still the module
    assert na.sweep.load_plan(tmp_path / "sw").digest == res.plan.digest


def test_tune_returns_study_best_and_trials(tmp_path):
    pytest.importorskip("optuna")
    data = {"controller": "pid",
            "base": {"preset": "thesis-1link", "overrides": {**SHORT, "simulation.horizon": 0.5}},
            "gain": [{"path": "controller.kp", "low": 1.0, "high": 100.0}],
            "study": {"name": "api", "sampler": "tpe", "seed": 0, "trials": 3}}
    res = na.tune(data, out=tmp_path / "tu")
    assert len(res.trials) == 3 and "value" in res.trials.columns
    best = min(res.trials["value"].dropna())
    assert res.study.best_value == best
    assert na.simulate(res.best).metrics["ise"] == pytest.approx(best, rel=1e-12)
    assert (tmp_path / "tu" / "best.toml").exists() and res.report["best_value"] == best


def test_help_of_simulate_lists_fields_metrics_units_and_compilation():
    text = pydoc.render_doc(na.simulate, renderer=pydoc.plaintext)
    for field in na.Result.__dataclass_fields__:
        assert f"``{field}``" in text, field
    for key, unit in UNITS.items():
        if key != "theta_error_final":
            assert any(line.split()[:2] == [key, unit.split()[0]] for line in text.splitlines()
                       if line.strip()), key
    assert "compiles" in text and "50 s" in text and "cached" in text
