"""References for n joints: quintic waypoint paths and recorded trajectories.

Both reach the compiled loop as one piecewise polynomial per joint; the kernel is checked
against scipy's own ``PPoly`` evaluation, the quintic against scipy's independent Hermite
construction (``BPoly.from_derivatives``), the spline's derivatives against finite
differences of its positions, and whole runs against the same path given as sines.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.interpolate import BPoly, PPoly
from typer.testing import CliRunner

import neuroadapt as na
from neuroadapt.definitions import references as refs
from neuroadapt._kernels import references as _k
from neuroadapt.faces.cli import app
from neuroadapt.errors import ScenarioError
from neuroadapt.simulation.scenario.schema import Scenario

TIMES = [0.0, 0.8, 2.0, 2.5]
WAYPOINTS = [[0.0, 1.0], [1.0, -0.5], [0.3, 0.2], [0.3, 1.1]]


def write_csv(path, t, q, names=None):
    names = names or [f"q{j + 1}" for j in range(q.shape[1])]
    pd.DataFrame({"t": t, **{c: q[:, j] for j, c in enumerate(names)}}).to_csv(path, index=False)
    return path


def thesis_path(t, n=2):
    """The thesis path (5.50) on every joint, shape (len(t), n)."""
    return np.repeat((2.5 + 1.2 * np.sin(t))[:, None], n, 1)


def recorded(path, base="thesis-2link", **over):
    return na.preset(base, overrides={"reference.kind": "recorded", "reference.file": str(path), **over})


def quintic(base="thesis-2link", times=TIMES, waypoints=WAYPOINTS, **over):
    return na.preset(base, overrides={"reference.kind": "quintic", "reference.times": times,
                                      "reference.waypoints": waypoints, **over})


# ---- the kernel against scipy's PPoly ------------------------------------------------------
def random_ppoly(rng, k, m, n):
    x = np.cumsum(rng.uniform(0.05, 0.5, m + 1)) - 0.3
    return PPoly(rng.normal(size=(k + 1, m, n)), x)


@pytest.mark.parametrize("k, m, n", [(3, 1, 1), (3, 57, 7), (5, 8, 2), (0, 3, 2), (5, 1000, 3)])
def test_kernel_equals_scipy_ppoly(k, m, n):
    rng = np.random.default_rng(k * 1000 + m)
    pp = random_ppoly(rng, k, m, n)
    rp = refs.pack(pp)
    # random times inside, before and after the breakpoints, and the breakpoints themselves
    t = np.concatenate([rng.uniform(pp.x[0] - 1.0, pp.x[-1] + 1.0, 300), pp.x])
    q, qd, qdd = refs.evaluate(rp, t, n)
    for d, got in enumerate((q, qd, qdd)):
        want = pp(t, d) if k >= d else np.zeros((t.size, n))
        scale = max(1.0, np.abs(want).max())
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale, err_msg=f"derivative {d}")


def test_loop_evaluation_into_equals_evaluate():
    # the loop's in-place evaluation (into the signal rows) is the same as evaluate()
    rng = np.random.default_rng(5)
    pp = random_ppoly(rng, 3, 40, 7)
    rp = refs.pack(pp)
    sig = np.zeros((6, 7))
    for ti in rng.uniform(pp.x[0], pp.x[-1], 50):
        _k.into(rp, ti, 7, sig, 2)
        q, qd, qdd = refs.evaluate(rp, [ti], 7)
        np.testing.assert_array_equal(sig[2:5], np.vstack([q, qd, qdd]))


def test_segment_search_is_bisection_over_the_breakpoints():
    rng = np.random.default_rng(1)
    pp = random_ppoly(rng, 3, 1000, 1)
    rp = refs.pack(pp)
    t = np.concatenate([rng.uniform(pp.x[0] - 1, pp.x[-1] + 1, 2000), pp.x])
    want = np.clip(np.searchsorted(pp.x, t, side="right") - 1, 0, pp.x.size - 2)
    assert [_k.segment(rp, ti) for ti in t] == want.tolist()


# ---- quintic waypoints -----------------------------------------------------------------
def test_quintic_boundary_conditions_exact():
    s = quintic()
    rp = s.reference.pack(2)
    w = np.asarray(WAYPOINTS)
    q, qd, qdd = refs.evaluate(rp, TIMES, 2)
    np.testing.assert_array_equal(q, w)  # at each waypoint time: the waypoint, at rest
    assert not qd.any() and not qdd.any()
    # the pieces' ends: the next waypoint, at rest (left limits, to rounding)
    left = [np.nextafter(t, -np.inf) for t in TIMES[1:]]
    q, qd, qdd = refs.evaluate(rp, left, 2)
    np.testing.assert_allclose(q, w[1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd, 0, atol=1e-12)
    np.testing.assert_allclose(qdd, 0, atol=1e-12)
    # holding the last waypoint after the last time
    q, qd, qdd = refs.evaluate(rp, [2.5, 3.0, 1e3], 2)
    np.testing.assert_array_equal(q, [w[-1]] * 3)
    assert not qd.any() and not qdd.any()


def test_quintic_is_scipys_hermite_quintic():
    # independent construction: the one quintic with the values and zero first and second
    # derivatives at both ends of each piece (Bernstein basis)
    s = quintic()
    rp = s.reference.pack(2)
    w = np.asarray(WAYPOINTS)
    data = np.stack([w, np.zeros_like(w), np.zeros_like(w)], axis=1)  # (W, 3 derivatives, n)
    hermite = BPoly.from_derivatives(TIMES, data)
    t = np.random.default_rng(0).uniform(0, TIMES[-1], 500)
    q, qd, qdd = refs.evaluate(rp, t, 2)
    for d, got in enumerate((q, qd, qdd)):
        np.testing.assert_allclose(got, hermite(t, d), rtol=0, atol=1e-11, err_msg=f"derivative {d}")
    # and the kernel equals scipy's evaluation of the PPoly it was packed from
    pp = refs.quintic(TIMES, WAYPOINTS)
    for d, got in enumerate((q, qd, qdd)):
        np.testing.assert_allclose(got, pp(t, d), rtol=0, atol=1e-12)


def test_quintic_holds_the_first_waypoint_before_its_time():
    s = quintic(times=[0.5, 1.5], waypoints=[[0.2, -0.2], [1.0, 0.0]])
    q, qd, qdd = refs.evaluate(s.reference.pack(2), [0.0, 0.25, 0.5], 2)
    np.testing.assert_array_equal(q, [[0.2, -0.2]] * 3)
    assert not qd.any() and not qdd.any()
    assert s.resolved().simulation.q0 == [0.2, -0.2]  # q(0) = q_d(0)


# ---- recorded trajectories ---------------------------------------------------------------
def test_spline_interpolates_and_its_derivatives_are_those_of_its_positions(tmp_path):
    t = np.linspace(0, 3, 121)
    q = np.column_stack([np.sin(2 * t) + 0.1 * t ** 2, np.exp(-t) * np.cos(3 * t)])
    s = recorded(write_csv(tmp_path / "path.csv", t, q), **{"simulation.horizon": 3.0})
    rp = s.reference.pack(2)
    got, _, _ = refs.evaluate(rp, t, 2)
    np.testing.assert_allclose(got, q, rtol=0, atol=1e-12)  # through every sample
    # central differences of the kernel's own positions inside pieces (a cubic: the
    # truncation error is h²/6 |q'''|; h = 1e-5)
    rng = np.random.default_rng(3)
    i = rng.integers(0, t.size - 1, 200)
    ti = t[i] + rng.uniform(0.1, 0.9, i.size) * np.diff(t)[i]
    h = 1e-5
    p0, v0, a0 = refs.evaluate(rp, ti, 2)
    pp_, vp, _ = refs.evaluate(rp, ti + h, 2)
    pm, vm, _ = refs.evaluate(rp, ti - h, 2)
    np.testing.assert_allclose((pp_ - pm) / (2 * h), v0, rtol=0, atol=1e-7)
    np.testing.assert_allclose((vp - vm) / (2 * h), a0, rtol=0, atol=1e-7)
    np.testing.assert_allclose((pp_ - 2 * p0 + pm) / h ** 2, a0, rtol=0, atol=1e-3)
    # C²: q̇_d and q̈_d have no jump at the interior samples
    for side in (-np.inf, np.inf):
        _, vl, al = refs.evaluate(rp, [np.nextafter(x, side) for x in t[1:-1]], 2)
        _, vk, ak = refs.evaluate(rp, t[1:-1], 2)
        np.testing.assert_allclose(vl, vk, atol=1e-9)
        np.testing.assert_allclose(al, ak, atol=1e-7)
    # the spline is scipy's not-a-knot CubicSpline, as documented
    cs = refs.spline(t, q)
    np.testing.assert_allclose(refs.evaluate(rp, ti, 2)[2], cs(ti, 2), rtol=0, atol=1e-12)


def test_parquet_and_named_columns(tmp_path):
    t = np.linspace(-0.5, 2.0, 51)
    q = np.column_stack([np.cos(t), t ** 3])
    df = pd.DataFrame({"shoulder": q[:, 0], "time_note": 7, "t": t, "elbow": q[:, 1]})
    df.to_parquet(tmp_path / "arm.parquet")
    s = recorded(tmp_path / "arm.parquet", **{"reference.columns": ["shoulder", "elbow"],
                                              "simulation.horizon": 2.0})
    got, _, _ = refs.evaluate(s.reference.pack(2), t, 2)
    np.testing.assert_allclose(got, q, atol=1e-12)


def test_round_trip_and_relative_path_from_the_scenario_folder(tmp_path, monkeypatch):
    folder = tmp_path / "study"
    folder.mkdir()
    t = np.linspace(0, 1, 11)
    write_csv(folder / "path.csv", t, thesis_path(t))
    text = ('[reference]\nkind = "recorded"\nfile = "path.csv"\n'
            '[simulation]\nhorizon = 1.0\n[controller]\nkind = "pid"\n')
    (folder / "scenario.toml").write_text(text)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    s = Scenario.from_toml(folder / "scenario.toml")
    assert s.reference.file == str(folder / "path.csv")
    for other in (Scenario.from_dict(s.to_dict()), s.with_overrides({"simulation.dt": 1e-3}).with_overrides(
            {"simulation.dt": 1e-4})):
        assert other == s
    s.to_toml(elsewhere / "copy.toml")
    assert Scenario.from_toml(elsewhere / "copy.toml") == s
    np.testing.assert_array_equal(s.resolved().reference.pack(2), s.reference.pack(2))
    q = quintic()
    q.to_toml(elsewhere / "q.toml")
    assert Scenario.from_toml(elsewhere / "q.toml") == q == Scenario.from_dict(q.to_dict())
    assert q.resolved().reference == q.reference


def test_switching_the_kind_drops_the_other_kinds_fields():
    s = quintic(base="panda-track", times=[0.0, 1.0], waypoints=[[0.0] * 7, [0.1] * 7])
    assert s.reference.offset is None and s.reference.amplitude is None
    back = s.with_overrides({"reference.kind": "sinusoid"})
    assert back.reference.waypoints is None and back.reference.times is None


# ---- refusals -----------------------------------------------------------------------------
def _refused(match, make):
    with pytest.raises(ScenarioError, match=match):
        make()


GOOD = {"reference.kind": "quintic", "reference.times": [0.0, 1.0], "reference.waypoints": [[0.0, 1.0], [1.0, 2.0]]}
BAD_QUINTIC = [
    ({"reference.kind": "quintic"}, r"reference\.waypoints is required for reference\.kind = 'quintic'"),
    ({"reference.times": [0.0, 1.0]}, r"reference\.times applies to reference\.kind = 'quintic' only, not 'sinusoid'"),
    ({**GOOD, "reference.times": [0.0, 1.0, 1.0], "reference.waypoints": [[0.0, 1.0]] * 3},
     r"reference\.times = \[0\.0, 1\.0, 1\.0\] must be strictly increasing: entry 2 \(1\) is not after entry 1"),
    ({**GOOD, "reference.times": [-1.0, 1.0]}, r"the first time must be >= 0"),
    ({**GOOD, "reference.times": [0.0]}, r"reference\.times has 1 entries and reference\.waypoints 2"),
    ({**GOOD, "reference.waypoints": [[0.0, 1.0], [1.0, 2.0, 3.0]]},
     r"reference\.waypoints\.1 = \[1\.0, 2\.0, 3\.0\] must have 2 entries \(one per joint\)"),
    ({**GOOD, "reference.offset": [1.0, 2.0]}, r"reference\.offset applies to reference\.kind = 'sinusoid' or 'constant' only"),
]


@pytest.mark.parametrize("over, match", BAD_QUINTIC)
def test_bad_quintic_refused(over, match):
    _refused(match, lambda: na.preset("thesis-2link", overrides=over))


T = np.linspace(0.0, 2.0, 21)
Q = thesis_path(T)


def _csv_text(rows):
    return "\n".join(rows) + "\n"


BAD_FILES = [
    ("missing.csv", None, r"reference\.file = '.*missing\.csv' does not exist"),
    ("a.txt", "t,q1,q2\n0,1,2\n", r"unknown format '\.txt'; allowed: \.csv, \.parquet, \.pq"),
    ("t.csv", _csv_text(["t,q1,q2", "0,1,2", "0.5,1,2", "0.5,1,2", "2,1,2"]),
     r"t is not strictly increasing: row 3 has t = 0\.5 after t = 0\.5 at row 2"),
    ("back.csv", _csv_text(["t,q1,q2", "0,1,2", "1,1,2", "0.5,1,2", "2,1,2"]), r"t is not strictly increasing: row 3"),
    ("few.csv", _csv_text(["t,q1", "0,1", "2,1"]), r"has no column 'q2' \(columns: t, q1; expected 't' and one column per joint: q1, q2\)"),
    ("more.csv", _csv_text(["t,q1,q2,q3", "0,1,2,3", "2,1,2,3"]), r"column 'q3' matches no joint: with 2 joints"),
    ("not.csv", _csv_text(["time,q1,q2", "0,1,2", "2,1,2"]), r"has no column 't'"),
    ("nan.csv", _csv_text(["t,q1,q2", "0,1,2", "1,nan,2", "2,1,2"]), r"column 'q1' row 2 is nan; every value must be finite"),
    ("inf.csv", _csv_text(["t,q1,q2", "0,1,2", "1,1,inf", "2,1,2"]), r"column 'q2' row 2 is inf"),
    ("text.csv", _csv_text(["t,q1,q2", "0,1,2", "1,one,2", "2,1,2"]), r"column 'q1' holds string, not numbers"),
    ("gap.csv", _csv_text(["t,q1,q2", "0,1,2", "1,,2", "2,1,2"]), r"column 'q1' has an empty value at row 2"),
    ("one.csv", _csv_text(["t,q1,q2", "0,1,2"]), r"has 1 rows; a recorded reference needs at least 2 samples"),
    ("dup.csv", _csv_text(["t,q1,q1", "0,1,2", "2,1,2"]), r"column 'q1' appears more than once"),
    ("late.csv", _csv_text(["t,q1,q2", "0.5,1,2", "2,1,2"]), r"the data start at t = 0\.5 s, after the run's start at 0"),
    ("short.csv", _csv_text(["t,q1,q2", "0,1,2", "1.5,1,2"]),
     (r"simulation\.horizon = 2 s runs past the data of reference\.file = '.*short\.csv' \(t from 0 to 1\.5 s\); "
      r"allowed: a horizon of at most 1\.5 s")),
    ("junk.parquet", "this is not parquet", r"cannot be read as Parquet"),
    ("bin.csv", b"\xff\xfe\x00garbage\x00\n\x01", r"reference\.file = '.*bin\.csv': (cannot be read as CSV|has no column)"),
]


@pytest.mark.parametrize("name, content, match", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_recorded_file_refused(tmp_path, name, content, match):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    _refused(match, lambda: recorded(path, **{"simulation.horizon": 2.0}))


def test_folder_size_rows_and_columns_refused(tmp_path, monkeypatch):
    (tmp_path / "d.csv").mkdir()
    _refused(r"reference\.file = .*: is a folder; give a CSV or Parquet file", lambda: recorded(tmp_path / "d.csv"))
    path = write_csv(tmp_path / "ok.csv", T, Q)
    _refused(r"reference\.columns = \['a'\] must have 2 entries", lambda: recorded(
        path, **{"reference.columns": ["a"], "simulation.horizon": 2.0}))
    _refused(r"has no column 'elbow'", lambda: recorded(
        path, **{"reference.columns": ["q1", "elbow"], "simulation.horizon": 2.0}))
    _refused(r"'t' cannot name a joint column", lambda: recorded(
        path, **{"reference.columns": ["t", "q1"], "simulation.horizon": 2.0}))
    _refused(r"reference\.file applies to reference\.kind = 'recorded' only", lambda: na.preset(
        "thesis-2link", overrides={"reference.file": str(path)}))
    monkeypatch.setattr(refs, "MAX_DATA_BYTES", 100)
    _refused(r"larger than 0 MiB; a recorded reference may be at most that large", lambda: recorded(
        write_csv(tmp_path / "big.csv", T, Q), **{"simulation.horizon": 2.0}))
    monkeypatch.setattr(refs, "MAX_DATA_BYTES", 64 * 2**20)
    monkeypatch.setattr(refs, "MAX_SAMPLES", 10)
    _refused(r"more than 10 rows \(samples\); at most 10 are allowed", lambda: recorded(
        write_csv(tmp_path / "long.csv", T, Q), **{"simulation.horizon": 2.0}))
    pd.DataFrame({"t": T, "q1": Q[:, 0], "q2": Q[:, 1]}).to_parquet(tmp_path / "long.parquet")
    _refused(r"more than 10 rows", lambda: recorded(tmp_path / "long.parquet", **{"simulation.horizon": 2.0}))


def test_cli_refuses_a_bad_file_with_exit_2(tmp_path):
    (tmp_path / "path.csv").write_text(_csv_text(["t,q1,q2", "0,1,2", "1,1,2", "0.5,1,2"]))
    (tmp_path / "s.toml").write_text('[reference]\nkind = "recorded"\nfile = "path.csv"\n'
                                     '[simulation]\nhorizon = 0.5\n')
    for args in (["scenario", "check", str(tmp_path / "s.toml")], ["run", str(tmp_path / "s.toml")]):
        res = CliRunner().invoke(app, args)
        assert res.exit_code == 2, res.output
        assert "t is not strictly increasing: row 3" in " ".join(res.output.split())
        assert "Traceback" not in res.output


# ---- whole runs ------------------------------------------------------------------------------
def test_recorded_sine_runs_like_the_sine(tmp_path):
    # the thesis arm under PID, the path (5.50) given as 1 kHz samples: the spline is within
    # ~1e-7 of the sine in q̈_d, so the closed loops agree to well under a micro-radian
    over = {"controller.kind": "pid", "simulation.horizon": 1.0}
    t = np.arange(0, 1001) * 1e-3
    s = recorded(write_csv(tmp_path / "path.csv", t, thesis_path(t)), **over)
    sine = na.preset("thesis-2link", overrides=over)
    a, b = na.simulate(s), na.simulate(sine)
    np.testing.assert_allclose(a.q_des, b.q_des, atol=1e-11)
    np.testing.assert_allclose(a.qdd_des, b.qdd_des, atol=1e-5)
    np.testing.assert_allclose(a.q, b.q, atol=1e-7)
    assert np.abs(a.e).max() > 1e-3  # a real tracking problem, not a trivial one


def test_quintic_run_two_link_pid():
    s = quintic(**{"controller.kind": "pid", "simulation.horizon": 4.0})
    r = na.simulate(s)
    pp = refs.quintic(TIMES, WAYPOINTS)
    np.testing.assert_allclose(r.q_des, pp(r.t), atol=1e-12)
    np.testing.assert_allclose(r.qdd_des, pp(r.t, 2), atol=1e-9)
    np.testing.assert_allclose(r.q[0], WAYPOINTS[0])  # starts on the path
    assert np.isfinite(r.q).all() and np.abs(r.e).max() < 1.0


def test_panda_recorded_and_quintic_pid(tmp_path):
    base = na.preset("panda-track")
    pose = np.asarray(base.reference.offset)
    over = {"simulation.horizon": 0.5}
    t = np.arange(0, 501) * 1e-3
    q = pose + 0.3 * np.sin(t)[:, None]  # the preset's own path, sampled
    a = na.simulate(recorded(write_csv(tmp_path / "panda.csv", t, q), base="panda-track", **over))
    b = na.simulate(na.preset("panda-track", overrides=over))
    np.testing.assert_allclose(a.q, b.q, atol=1e-6)
    times, way = [0.0, 0.3], [pose.tolist(), (pose + 0.1).tolist()]
    c = na.simulate(quintic(base="panda-track", times=times, waypoints=way, **over))
    np.testing.assert_allclose(c.q_des[-1], pose + 0.1, atol=1e-12)
    np.testing.assert_array_equal(c.qd_des[c.t >= 0.3], 0.0)
    assert np.isfinite(c.q).all()
