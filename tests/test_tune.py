"""Gain tuning: tune files, objective maths, constraints, seeded improvement, best.toml,
bad files, and resuming a study after SIGKILL."""

from __future__ import annotations

import copy
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

optuna = pytest.importorskip("optuna")
from typer.testing import CliRunner  # noqa: E402

import neuroadapt as na  # noqa: E402
from neuroadapt.studies import sampling  # noqa: E402
from neuroadapt.studies import tune as T  # noqa: E402
from neuroadapt.faces.cli import app  # noqa: E402

#: The one-link motor under PID from poor gains: 3 s, dt = 1e-3 (fast).
POOR = {"controller.kp": [0.5], "controller.ki": [0.1], "controller.kd": [0.2],
        "simulation.horizon": 3.0, "simulation.dt": 1e-3}
#: Tuning 15 trials from these gains must lower the nominal ISE at least this much.
FACTOR = 10.0

PID_1LINK = {
    "controller": "pid", "base": {"preset": "thesis-1link", "overrides": POOR},
    "gain": [{"path": "controller.kp", "low": 0.1, "high": 200.0},
             {"path": "controller.ki", "low": 0.01, "high": 100.0},
             {"path": "controller.kd", "low": 0.01, "high": 20.0}],
    "objective": {"error": "ise"},
    "constraints": {"max_tau": 20.0},
    "monte_carlo": {"samples": 3, "seed": 1, "holdout_samples": 4, "holdout_seed": 2,
                    "param": [{"path": "actuator.deadzone.d_plus", "kind": "uniform", "low": 0.3, "high": 0.4},
                              {"path": "plant.J", "kind": "uniform", "low": 0.8, "high": 1.2, "mode": "scale"}]},
    "study": {"name": "pid", "sampler": "cmaes", "seed": 0, "trials": 15},
}


def spec(**changes) -> dict:
    """PID_1LINK with dotted-path changes (``None`` deletes)."""
    d = copy.deepcopy(PID_1LINK)
    for path, v in changes.items():
        node = d
        keys = path.split("__")
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        if v is None:
            del node[keys[-1]]
        elif isinstance(node, list):
            node[int(keys[-1])] = v
        else:
            node[keys[-1]] = v
    return d


def write(tmp_path, data, name="t.toml"):
    p = tmp_path / name
    p.write_text(tomli_w.dumps(data))
    return p


def values(study):
    return [(tr.number, tr.state.name, tr.value, tuple(sorted(tr.params.items()))) for tr in study.trials]


# ---- search space ------------------------------------------------------------------
def test_vector_gain_each_and_together():
    two = {"controller": "pid", "base": {"preset": "thesis-2link",
                                         "overrides": {"simulation.horizon": 0.5, "simulation.dt": 1e-3}},
           "gain": [{"path": "controller.kp", "low": 1.0, "high": 50.0, "vector": "together"},
                    {"path": "controller.kd", "low": 1.0, "high": 50.0, "vector": "each"}]}
    t = T.from_dict(two)
    assert [p.name for p in t.params] == ["controller.kp", "controller.kd[0]", "controller.kd[1]"]
    s = T.apply(t.base, t.params, {"controller.kp": 7.0, "controller.kd[0]": 2.0, "controller.kd[1]": 3.0})
    assert s.controller.kp == [7.0, 7.0] and s.controller.kd == [2.0, 3.0]
    assert s.controller.ki == t.base.controller.ki
    assert T.start_values(t) == {"controller.kp": 12.0, "controller.kd[0]": 10.0, "controller.kd[1]": 12.0}


# ---- objective maths ---------------------------------------------------------------
def test_cost_and_aggregates_follow_their_formulas():
    t = T.from_dict(spec(objective={"error": "itae", "effort": "int_tau2", "effort_weight": 0.5,
                                    "robust": "mean_std", "lam": 2.0}))
    m = {"itae": 3.0, "int_tau2": 4.0}
    assert T.cost(t.spec, m) == 3.0 + 0.5 * 4.0
    x = [1.0, 2.0, 4.0, 8.0]
    mean = sum(x) / 4
    std = math.sqrt(sum((v - mean) ** 2 for v in x) / 4)
    assert T.aggregate(t.spec, x) == pytest.approx(mean + 2.0 * std, rel=1e-15)
    q = T.from_dict(spec(objective={"robust": "quantile", "quantile": 0.5}))
    assert T.aggregate(q.spec, [5.0, 1.0, 3.0]) == 3.0  # the median
    assert T.aggregate(q.spec, [0.0, 10.0]) == 5.0       # linear interpolation


def test_robust_objective_equals_the_monte_carlo_runs_one_by_one():
    t = T.from_dict(spec(objective={"error": "ise", "effort": "rms_tau", "effort_weight": 0.1,
                                    "robust": "quantile", "quantile": 0.75}))
    params = list(t.spec.monte_carlo.param)
    per = []
    for i in range(t.spec.monte_carlo.samples):
        s = sampling.sample(t.base, params, t.spec.monte_carlo.seed, i)
        m = na.simulate(s).metrics
        per.append(m["ise"] + 0.1 * m["rms_tau"])
    assert len(set(per)) == len(per)  # the samples really differ
    assert T.evaluate(t, t.base) == float(np.quantile(per, 0.75))
    # the held-out set is drawn with the other seed: different scenarios
    hold = T.sample_set(t, t.base, "holdout")
    assert hold[0].actuator.deadzone.d_plus != T.sample_set(t, t.base, "tune")[0].actuator.deadzone.d_plus


def test_constraint_and_divergence_fail_with_reason(tmp_path):
    t = T.from_dict(spec(constraints={"max_tau": 0.05}, study={"trials": 3, "seed": 0}))
    st = T.optimize(t, T.default_storage(tmp_path))
    assert [tr.state.name for tr in st.trials] == ["FAIL"] * 3
    for tr in st.trials:
        assert "exceeds max_tau = 0.05" in tr.user_attrs[T.FAILURE]
    with pytest.raises(T.TuneFileError, match="no completed trial"):
        T.best(t, st)
    # divergence: the bound is below the path's own size (q_d up to 3.7 rad)
    d = spec(study={"trials": 2, "seed": 0})
    d["base"]["overrides"]["simulation.divergence_bound"] = 3.0
    (tmp_path / "d").mkdir()
    st = T.optimize(T.from_dict(d), T.default_storage(tmp_path / "d"))
    assert all("diverged at t =" in tr.user_attrs[T.FAILURE] for tr in st.trials)


def test_constrained_mode_completes_breaking_trials_and_picks_a_feasible_best(tmp_path):
    t = T.from_dict(spec(constraints={"max_tau": 1.0, "mode": "constrained"},
                         study={"sampler": "tpe", "trials": 12, "seed": 0}))
    st = T.optimize(t, T.default_storage(tmp_path))
    done = [tr for tr in st.trials if tr.state.name == "COMPLETE"]
    # only divergence still fails a trial
    assert all("diverged" in tr.user_attrs[T.FAILURE] for tr in st.trials if tr not in done)
    for tr in done:  # the constraint value is max |tau| - limit of the nominal run
        s = T.apply(t.base, t.params, tr.params)
        assert tr.constraints == {"max_tau": na.simulate(s).metrics["max_tau"] - 1.0}
    feasible = [tr for tr in done if tr.constraints["max_tau"] <= 0]
    assert feasible and len(feasible) < len(done)  # both kinds complete
    best, tr = T.best(t, st)
    assert tr.value == min(f.value for f in feasible)


# ---- tuning lowers the objective, deterministically; best.toml reproduces it ----------
def test_pid_tuning_from_poor_gains_lowers_ise_deterministically(tmp_path):
    t = T.from_dict(PID_1LINK)
    before = T.evaluate(t, t.base)
    assert before == na.simulate(t.base).metrics["ise"]
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = T.optimize(t, T.default_storage(tmp_path / "a"))
    b = T.optimize(t, T.default_storage(tmp_path / "b"))
    assert values(a) == values(b)  # seeded: the same trials, bit for bit
    assert len(a.trials) == 15 and all(tr.state.name == "COMPLETE" for tr in a.trials)
    assert a.best_value * FACTOR <= before, (a.best_value, before)


def test_cli_writes_best_toml_that_reproduces_the_best_trial(tmp_path):
    f = write(tmp_path, spec(study={"name": "pid", "trials": 12, "seed": 3}))
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["tune", str(f), "--out", str(out)])
    assert r.exit_code == 0, r.output
    for name in ("best.toml", "trials.csv", "summary.json", "history.png", "importance.png",
                 "report.md", "report.html", "study.db"):
        assert (out / name).is_file(), name
    st = optuna.load_study(study_name="pid", storage=T.default_storage(out))
    best = na.Scenario.from_toml(out / "best.toml")
    # the file alone (no tune machinery) reproduces the objective exactly
    assert na.simulate(best).metrics["ise"] == st.best_value
    from neuroadapt.faces.cli._common import load_scenario
    assert load_scenario(str(out / "best.toml")) == best  # what `neuroadapt run` loads
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "<table>" in html
    assert "held-out (4)" in (out / "report.md").read_text()


def test_importance_needs_two_params_and_enough_trials(tmp_path):
    from neuroadapt.faces.reports import tune_report

    one = T.from_dict(spec(gain=[PID_1LINK["gain"][0]], study={"trials": 3}))
    st = T.optimize(one, T.default_storage(tmp_path))
    imp, why = tune_report.importances(st, len(one.params))
    assert imp is None and "one tuned parameter" in why
    imp, why = tune_report.importances(st, 3)
    assert imp is None and "3 completed trials" in why


# ---- bad tune files: exit 2, a clear message, nothing written -------------------------
BAD = [
    ("unknown gain", spec(gain__0__path="controller.Kp"), ["gain.0.path", "controller.Kp", "controller.kp"]),
    ("empty range", spec(gain__1__high=0.01), ["empty range", "controller.ki", "low = high = 0.01"]),
    ("lower > upper", spec(gain__2__low=30.0), ["controller.kd", "low = 30 > high = 20"]),
    ("unknown objective", spec(objective={"error": "mse"}), ["objective.error", "'mse'", "'ise'"]),
    ("log of zero", spec(gain__0__low=0.0), ["scale 'log' needs low > 0"]),
    ("same seeds", spec(monte_carlo__holdout_seed=1), ["holdout_seed = 1 equals seed"]),
    ("unknown key", spec(study={"trails": 3}), ["study.trails", "unknown field", "did you mean 'trials'"]),
    ("constrained needs tpe", spec(constraints={"max_tau": 5.0, "mode": "constrained"}),
     ["needs study.sampler = 'tpe'", "'cmaes'"]),
    ("not a gain field", spec(gain__0__path="plant.J"), ["'plant.J' is not a gain of controller 'pid'"]),
    ("invalid gain value", spec(gain__0__path="controller.alpha", gain__0__low=-1.0, gain__0__scale="linear"),
     ["low ends give an invalid scenario", "alpha"]),
]


@pytest.mark.parametrize("label,data,needles", BAD, ids=[b[0] for b in BAD])
def test_bad_tune_file_exits_2_and_writes_nothing(tmp_path, label, data, needles):
    f = write(tmp_path, data)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["tune", str(f), "--out", str(out)])
    assert r.exit_code == 2, r.output
    text = " ".join(r.output.split())
    for n in needles:
        assert n in text, (n, text)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.toml"]


def test_unreadable_tune_file_and_bad_storage_exit_2(tmp_path):
    def run(*args):
        r = CliRunner().invoke(app, ["tune", *args])
        return r.exit_code, " ".join(r.output.split())

    code, text = run(str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o"))
    assert code == 2 and "does not exist" in text
    (tmp_path / "broken.toml").write_text("[base\n")
    code, text = run(str(tmp_path / "broken.toml"), "--out", str(tmp_path / "o"))
    assert code == 2 and "not valid TOML" in text
    f = write(tmp_path, PID_1LINK)
    code, text = run(str(f), "--out", str(tmp_path / "o"), "--storage", "nosuchdb://x")
    assert code == 2 and "cannot open the study storage" in text
    assert not (tmp_path / "o").exists()


# ---- resume after SIGKILL ----------------------------------------------------------------
def _cli(*args):
    return [sys.executable, "-c", "from neuroadapt.faces.cli import main; main()", *args]


@pytest.mark.slow
def test_sigkill_then_rerun_continues_the_study(tmp_path):
    n = 24
    # 20 s at dt = 1e-3: each trial takes long enough that the kill usually hits one running
    data = spec(study={"name": "resume", "trials": n, "seed": 0})
    data["base"]["overrides"] = {**POOR, "simulation.horizon": 20.0}
    f = write(tmp_path, data)
    out = tmp_path / "out"
    url = T.default_storage(out)
    na.simulate(T.from_dict(data).base)  # compiled kernels on disk: the worker only loads them
    proc = subprocess.Popen(_cli("tune", str(f), "--out", str(out), "--no-report"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 600
        running_at_kill: list[int] = []
        while time.monotonic() < deadline:
            time.sleep(0.05)
            if not (out / "study.db").exists():
                continue
            try:
                st = optuna.load_study(study_name="resume", storage=url)
                trials = st.get_trials(deepcopy=False)
            except Exception:  # the study is being created
                continue
            done = [tr for tr in trials if tr.state.name == "COMPLETE"]
            if len(done) >= 5 and any(tr.state.name == "RUNNING" for tr in trials):
                os.kill(proc.pid, signal.SIGKILL)
                break
        else:
            pytest.fail("the tune process did not reach 5 trials in time")
    finally:
        if proc.poll() is None and proc.returncode is None:
            proc.kill()
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    first = optuna.load_study(study_name="resume", storage=url).get_trials()
    complete1 = {tr.number: (tr.params, tr.value) for tr in first if tr.state.name == "COMPLETE"}
    running_at_kill = [tr.number for tr in first if tr.state.name == "RUNNING"]
    assert 5 <= len(complete1) < n
    r = subprocess.run(_cli("tune", str(f), "--out", str(out), "--no-report"), capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    final = optuna.load_study(study_name="resume", storage=url).get_trials()
    numbers = [tr.number for tr in final]
    assert numbers == list(range(len(final)))  # each trial recorded once
    complete = {tr.number: (tr.params, tr.value) for tr in final if tr.state.name == "COMPLETE"}
    # none lost: exactly the requested total of counted trials (a trial may fail a
    # constraint, with its reason; that one counts too)
    assert sum(1 for tr in final if T.counted(tr)) == n, [(tr.number, tr.state.name, tr.user_attrs)
                                                          for tr in final if tr.state.name != "COMPLETE"]
    for k, v in complete1.items():  # the first run's trials are kept as they were
        assert complete[k] == v
    assert all(tr.state.name in ("COMPLETE", "FAIL") for tr in final)
    for tr in final:
        if tr.number in running_at_kill:
            assert tr.state.name == "FAIL" and "failed on resume" in tr.user_attrs["interrupted"]
    # the interrupted trials are the only extra ones, and their points were not replayed
    assert len(final) == n + len(running_at_kill)
    points = [tuple(sorted(p.items())) for p, _ in complete.values()]
    assert len(set(points)) == len(points)


# ---- one file syntax: the base-scenario section of a sweep file --------------------------
@pytest.mark.parametrize("base,needles", [
    ({"scenario": "thesis-1link", "set": POOR}, ["'scenario' → preset = ", "'set' → overrides = "]),
    ({"preset": "thesis-1link", "controller": "pid"}, ["'controller' → controller = \"KIND\" at the top"]),
    ({"preset": "thesis-1link", "variant": "thesis"}, ["'variant' → variant = "]),
])
def test_old_tune_base_keys_are_refused_naming_the_new_ones(tmp_path, base, needles):
    data = {**spec(), "base": base}
    with pytest.raises(T.TuneFileError) as err:
        T.from_dict(data)
    text = " ".join(str(err.value).split())
    assert "field 'base'" in text and "no longer keys of [base]" in text
    for n in needles:
        assert n in text, (n, text)
    f = write(tmp_path, data)
    r = CliRunner().invoke(app, ["tune", str(f), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2 and needles[0] in " ".join(r.output.split())


def test_tune_and_sweep_files_share_the_base_section(tmp_path):
    """The same [base] table (preset or file, plus overrides) resolves to the same scenario
    in a tune file and in a sweep file."""
    from neuroadapt.studies import sweep

    na.preset("thesis-1link", overrides={"plant.J": 0.05}).to_toml(tmp_path / "motor.toml")
    for base in ({"preset": "thesis-1link", "overrides": POOR}, {"file": "motor.toml", "overrides": POOR}):
        (tmp_path / "t.toml").write_text(tomli_w.dumps({**spec(), "base": base}))
        t = T.load(tmp_path / "t.toml")
        (tmp_path / "s.toml").write_text(tomli_w.dumps({"samples": 1, "controllers": ["pid"], "base": base}))
        d, folder = sweep.load(tmp_path / "s.toml")
        assert sweep.plan(d, folder).bases["pid"] == t.base
        assert t.base.controller.kp == [0.5] and t.base.simulation.horizon == 3.0
    assert t.base.plant.J == 0.05  # the file's plant


def test_example_tune_files_are_valid():
    """The examples use the one base-section syntax and load as written."""
    root = Path(__file__).resolve().parents[1] / "examples" / "tune"
    expected = {"pid-1link": ("pid", "thesis-1link"), "mlnn-robust": ("mlnn", "thesis-2link")}
    for stem, (kind, preset) in expected.items():
        t = T.load(root / f"{stem}.toml")
        assert t.base.controller.kind == kind and t.base.name.startswith(preset)
        assert t.base.simulation.dt == 1e-3
