"""Sampling of scenario fields (neuroadapt.studies.sampling): distributions, seeds, grids, vectors."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import TypeAdapter

import neuroadapt as na
from neuroadapt.studies import sampling
from neuroadapt.errors import ScenarioError

P = TypeAdapter(list[sampling.Param])
BASE = na.preset("thesis-2link", controller="pid")


def params(*items):
    return P.validate_python(list(items))


def draws(ps, n, seed=3):
    return [sampling.overrides(BASE, ps, seed, i) for i in range(n)]


def test_sample_i_depends_on_seed_and_i_only():
    ps = params({"path": "plant.p1", "kind": "uniform", "low": 3.0, "high": 4.0},
                {"path": "simulation.q0", "kind": "normal", "mean": 2.5, "std": 0.1, "per_entry": True})
    a = draws(ps, 20)
    assert sampling.overrides(BASE, ps, 3, 17) == a[17]  # alone, out of order
    # by definition: sample i draws, in parameter order, from SeedSequence([seed, i])
    rng = np.random.default_rng(np.random.SeedSequence([3, 17]))
    assert a[17]["plant.p1"] == rng.uniform(3.0, 4.0)
    assert a[17]["simulation.q0"] == rng.normal(2.5, 0.1, 2).tolist()
    assert sampling.overrides(BASE, ps, 4, 17) != a[17]
    assert len({d["plant.p1"] for d in a}) == 20


def test_distribution_laws():
    n = 2000
    ps = params({"path": "plant.p1", "kind": "uniform", "low": 3.0, "high": 4.0},
                {"path": "plant.p2", "kind": "loguniform", "low": 0.01, "high": 1.0},
                {"path": "plant.fv1", "kind": "normal", "mean": 5.0, "std": 0.5},
                {"path": "actuator.deadzone.seed", "kind": "integers", "low": 2, "high": 4},
                {"path": "actuator.deadzone.kind", "kind": "choice", "values": ["constant", "random"]})
    d = draws(ps, n)
    u = np.array([x["plant.p1"] for x in d])
    lu = np.log10([x["plant.p2"] for x in d])
    g = np.array([x["plant.fv1"] for x in d])
    k = np.array([x["actuator.deadzone.seed"] for x in d])
    assert u.min() >= 3.0 and u.max() <= 4.0 and abs(u.mean() - 3.5) < 4 * (1 / np.sqrt(12)) / np.sqrt(n)
    assert lu.min() >= -2 and lu.max() <= 0 and abs(lu.mean() + 1) < 4 * (2 / np.sqrt(12)) / np.sqrt(n)
    assert abs(g.mean() - 5.0) < 4 * 0.5 / np.sqrt(n) and abs(g.std() - 0.5) < 0.05
    assert set(k) == {2, 3, 4}  # both ends included
    assert {x["actuator.deadzone.kind"] for x in d} == {"constant", "random"}


def test_grid_is_mixed_radix_first_slowest_and_repeats():
    ps = params({"path": "plant.fv1", "kind": "grid", "values": [1.0, 2.0]},
                {"path": "plant.fv2", "kind": "grid", "values": [10.0, 20.0, 30.0]})
    assert sampling.n_grid(ps) == 6
    got = [(d["plant.fv1"], d["plant.fv2"]) for d in draws(ps, 8)]
    assert got == [(1, 10), (1, 20), (1, 30), (2, 10), (2, 20), (2, 30), (1, 10), (1, 20)]


def test_scale_mode_and_vectors():
    ps = params({"path": "plant.p1", "kind": "uniform", "low": 0.7, "high": 1.3, "mode": "scale"},
                {"path": "simulation.q0", "kind": "uniform", "low": 2.0, "high": 3.0},
                {"path": "simulation.qd0", "kind": "uniform", "low": -1.0, "high": 1.0, "per_entry": True})
    for d in draws(ps, 30):
        assert 0.7 * 3.473 <= d["plant.p1"] <= 1.3 * 3.473
        q0 = d["simulation.q0"]
        assert len(q0) == 2 and q0[0] == q0[1]  # one draw on every entry
        assert len(d["simulation.qd0"]) == 2 and d["simulation.qd0"][0] != d["simulation.qd0"][1]
    s = sampling.sample(BASE, ps, 3, 5)
    assert s.simulation.q0 == draws(ps, 6)[5]["simulation.q0"]


@pytest.mark.parametrize("item,needle", [
    ({"path": "plant.p7", "kind": "uniform", "low": 0, "high": 1}, "plant.p7"),
    ({"path": "controller.L", "kind": "grid", "values": [5, 10]}, "controller.L"),  # PID has no L
    ({"path": "simulation.q0", "kind": "normal", "mean": 1, "std": 0.1, "mode": "scale"}, "mode 'scale'"),
])
def test_check_rejects(item, needle):
    with pytest.raises(ScenarioError, match=needle):
        sampling.check(BASE, params(item))


def test_check_rejects_a_repeated_path():
    item = {"path": "plant.p1", "kind": "uniform", "low": 3, "high": 4}
    with pytest.raises(ScenarioError, match="twice"):
        sampling.check(BASE, params(item, item))


@pytest.mark.parametrize("item", [
    {"path": "plant.p1", "kind": "uniform", "low": 2, "high": 1},
    {"path": "plant.p1", "kind": "loguniform", "low": -1, "high": 1},
    {"path": "plant.p1", "kind": "normal", "mean": 1, "std": -0.1},
    {"path": "plant.p1", "kind": "integers", "low": 5, "high": 4},
    {"path": "plant.p1", "kind": "choice", "values": []},
])
def test_invalid_distribution_parameters(item):
    with pytest.raises(Exception, match="low|std|values"):
        params(item)
