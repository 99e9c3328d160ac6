"""The work-precision bench (``neuroadapt bench --work-precision``) in short mode.

* RK4's error against the reference falls as dt halves (at least first order), every
  adaptive implementation reaches the reference at its tightest setting, and the two
  references agree (the bench exits 1 when they do not, leaving no folder);
* the cheapest-time table is what its definition says, recomputed from the settings;
* a run past the cap is stopped and recorded as "did not finish in N s", not dropped,
  and so are the tighter settings of the same implementation;
* the output folder holds the figure and the tables.
"""

from __future__ import annotations

import csv
import json
import time

import pytest
from typer.testing import CliRunner

from neuroadapt.studies.bench import work_precision as wp
from neuroadapt.faces.cli import app


@pytest.fixture(scope="module")
def short_pid():
    return wp.run(short=True, cases=("pid",), log=lambda m: None)


def test_rk4_error_falls_with_dt_and_all_reach_the_reference(short_pid):
    c = short_pid["cases"]["pid"]
    assert c["reference"]["agreement_rad"] <= wp.AGREEMENT
    rk4 = sorted((r for r in c["rows"] if r["impl"] == wp.NA_RK4), key=lambda r: -r["value"])
    assert [r["status"] for r in rk4] == ["ok"] * len(wp.SHORT["rk4_m"])
    errs = [r["error_rad"] for r in rk4]
    floor = 3 * c["reference"]["agreement_rad"]
    for big, small in zip(errs, errs[1:]):  # halving dt: at least first-order convergence
        assert small < big / 1.5 or small <= floor, errs
    assert c["observed_order_rk4"] is None or c["observed_order_rk4"] > 0.8
    impls = set(c["impls"])
    assert {wp.NA_RK4, wp.NA_SWITCH, "scipy RK45", "scipy DOP853", "scipy LSODA", "neuroadapt solve_ivp DOP853"} <= impls
    sw = sorted((r for r in c["rows"] if r["impl"] == wp.NA_SWITCH), key=lambda r: -r["value"])
    assert [r["status"] for r in sw] == ["ok"] * len(wp.SHORT["switch_m"])
    for big, small in zip(sw, sw[1:]):  # the switch integrator converges too
        assert small["error_rad"] < big["error_rad"] or small["error_rad"] <= floor, sw
    for impl in impls:  # the tightest setting of each is close to the reference
        tight = min((r for r in c["rows"] if r["impl"] == impl), key=lambda r: r["value"])
        assert tight["status"] == "ok" and tight["error_rad"] < 1e-5, (impl, tight)
        assert len(tight["runs_s"]) == wp.SHORT["reps"]


def test_cheapest_table_follows_its_definition(short_pid):
    c = short_pid["cases"]["pid"]
    for target in wp.TARGETS:
        got = c["cheapest"][f"{target:g}"]
        na = []
        for impl in c["impls"]:
            ok = [r for r in c["rows"] if r["impl"] == impl and r["status"] == "ok" and r["error_rad"] <= target]
            if not ok:
                assert got[impl] is None
                continue
            best = min(r["median_s"] for r in ok)  # short mode: wall time
            assert got[impl]["median_s"] == best and got[impl]["error_rad"] <= target
            if impl.startswith("neuroadapt"):
                na.append(best)
        for impl, b in got.items():
            if b is not None:
                assert b["ratio"] == pytest.approx(b["median_s"] / min(na))


def test_cap_records_did_not_finish(tmp_path):
    res = wp.run(short=True, reps=1, cap=1e-4, cases=("pid",), log=lambda m: None)
    rows = res["cases"]["pid"]["rows"]
    scipy = [r for r in rows if r["impl"].startswith("scipy")]
    assert scipy and all(r["status"] == "dnf" and r["note"].startswith("did not finish in 0.0001 s") for r in scipy)
    assert all(r["median_s"] is None and r["error_rad"] is None for r in scipy)
    assert len(rows) == (len(wp.SHORT["rk4_m"]) + len(wp.SHORT["switch_m"])
                         + len(wp.SHORT["rtols"]) * (len(wp.NA_IVP) + len(wp.SCIPY) + 1))
    text = wp.markdown(res)
    assert "did not finish in 0.0001 s" in text


def test_capped_stops_a_python_loop():
    t0 = time.perf_counter()
    with pytest.raises(wp._Cap), wp._capped(0.05):
        while True:
            sum(range(100))
    assert time.perf_counter() - t0 < 2.0


def test_cli_writes_the_folder(tmp_path):
    out = tmp_path / "wp"
    r = CliRunner().invoke(app, ["bench", "--work-precision", "--short", "--case", "pid", "--reps", "1",
                                 "--cap", "1e-4", "--out", str(out)])
    assert r.exit_code == 0, r.output
    for name in ("work_precision.png", "cheapest.md", "cheapest.csv", "settings.csv", "results.json"):
        assert (out / name).stat().st_size > 0, name
    with open(out / "settings.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["status"] for r in rows if r["implementation"].startswith("scipy")} == {"dnf"}
    assert json.loads((out / "results.json").read_text())["cases"]["pid"]["reference"]["agreement_rad"] < 1e-7


def test_cli_bad_case_and_disagreement(tmp_path, monkeypatch):
    out = tmp_path / "wp"
    r = CliRunner().invoke(app, ["bench", "--work-precision", "--case", "nope", "--out", str(out)])
    assert r.exit_code == 2 and "nope" in r.output and not out.exists()
    monkeypatch.setattr(wp, "AGREEMENT", 0.0)
    r = CliRunner().invoke(app, ["bench", "--work-precision", "--short", "--case", "pid", "--reps", "1",
                                 "--cap", "1e-4", "--out", str(out)])
    assert r.exit_code == 1 and "references disagree" in r.output
    assert not out.exists() and not list(tmp_path.iterdir())


def test_capped_stops_a_solve_ivp_run_on_the_compiled_rhs():
    """The alarm may come while a compiled function returns (numba then reports a
    SystemError caused by it): still a clean stop."""
    f = wp._na_ivp(wp.scenario("mlnn-thesis", 5.0), "DOP853", 1e-10, 1e-12, m=100)
    t0 = time.perf_counter()
    with pytest.raises(wp._Cap), wp._capped(0.3):
        f()
    assert time.perf_counter() - t0 < 5.0


def test_pid_baseline_rhs_equals_kernel_rhs():
    """The numpy PID closed loop (new for this bench) is the kernel's, at random states."""
    import numpy as np

    from neuroadapt._kernels import loop as _l
    from neuroadapt.studies.bench import baselines
    from neuroadapt.simulation.simulate import assemble

    a = assemble(wp.scenario("pid", 1.0))
    rng = np.random.default_rng(7)
    for _ in range(50):
        t = rng.uniform(0.0, 10.0)
        x = a.x0.copy()
        x[0:2] = rng.uniform(1.0, 4.0, 2)
        x[2:4] = rng.normal(0.0, 1.0, 2)
        x[4:6] = rng.normal(0.0, 0.5, 2)
        warm = np.zeros(_l.warm_size(a.ckind, a.cp, a.n))
        got = _l.rhs_only(t, x, a.plant, a.pp, a.ap, a.rp, a.ckind, a.cp, warm)[0]
        want = baselines.rhs_pid(t, x)
        assert np.allclose(got, want, rtol=1e-11, atol=1e-11 * np.abs(want).max())
