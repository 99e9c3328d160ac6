"""Scenario validation, presets, overrides, TOML round trip."""

import math

import numpy as np
import pytest

import neuroadapt as na
from neuroadapt.simulation.scenario.schema import Scenario


def test_presets_and_defaults():
    assert set(na.presets()) >= {"thesis-2link", "thesis-1link"}
    s = na.preset("thesis-2link")
    assert s.controller.kind == "mlnn" and s.controller.variant == "thesis"
    assert s.simulation.dt == 1e-4 and s.simulation.horizon == 10.0 and s.simulation.n_steps == 100_000
    assert s.actuator.inverse.dbar_plus == 0.4 and s.actuator.inverse.dbar_minus == -0.18
    res = na.simulate(s.with_overrides({"simulation.horizon": 0.01}))
    # initial conditions: at rest at q_d(0)
    np.testing.assert_array_equal(res.q[0], [2.5, 2.5])
    np.testing.assert_array_equal(res.qd[0], [0.0, 0.0])


def test_frozen():
    s = na.preset("thesis-2link")
    with pytest.raises(Exception):
        s.simulation.dt = 1.0


@pytest.mark.parametrize("overrides, field", [
    ({"simulation.dt": -1e-4}, "simulation.dt"),
    ({"simulation.dt": 20.0}, "simulation"),
    ({"simulation.dt": 3e-4, "simulation.horizon": 1.0}, "simulation"),
    ({"controller.K": math.nan}, "controller.K"),
    ({"controller.K": "big"}, "controller.K"),
    ({"controller.L": 2.5}, "controller.L"),
    ({"simulation.q0": [1.0]}, "simulation.q0"),
    ({"reference.offset": [1.0, 2.0, 3.0]}, "reference.offset"),
    ({"controller.bogus": 1}, "controller.bogus"),
    ({"plant.p4": 1}, "plant.p4"),
    ({"actuator.deadzone.kind": "huge"}, "actuator.deadzone.kind"),
    ({"controller.kind": "state_feedback"}, "state_feedback"),
    ({"plant.p1": 0.1}, "plant"),
    ({"simulation.method": "euler"}, "simulation.method"),
    ({"simulation.dt": True}, "simulation.dt"),
    ({"controller.K": "5"}, "controller.K"),
    ({"reference.offset": [1.0, False]}, "reference.offset[1]"),
])
def test_bad_scenarios_name_the_field(overrides, field):
    with pytest.raises(na.ScenarioError) as info:
        na.preset("thesis-2link", overrides=overrides)
    assert field in str(info.value), str(info.value)


def test_bad_pid_vector_length():
    with pytest.raises(na.ScenarioError, match="controller.kp"):
        na.preset("thesis-2link", controller="pid", overrides={"controller.kp": [1.0, 2.0, 3.0]})


def test_unknown_top_level_key_and_bad_path():
    with pytest.raises(na.ScenarioError, match="junk"):
        Scenario.from_dict({"plant": {}, "junk": 1})
    with pytest.raises(na.ScenarioError, match="no section"):
        na.preset("thesis-2link", overrides={"nothing.here": 1})
    with pytest.raises(na.ScenarioError, match="preset"):
        na.preset("nope")
    with pytest.raises(na.ScenarioError, match="controller"):
        na.preset("thesis-2link", controller="lqr")


@pytest.mark.parametrize("name, kind", [("thesis-2link", k) for k in ("pid", "adaptive", "composite", "slnn", "mlnn")]
                         + [("thesis-1link", k) for k in ("pid", "state_feedback", "adaptive")])
def test_toml_round_trip_gives_identical_scenario_and_results(tmp_path, name, kind):
    s = na.preset(name, controller=kind, overrides={"simulation.horizon": 0.5})
    path = tmp_path / "s.toml"
    s.to_toml(path)
    back = Scenario.from_toml(path)
    assert back == s
    a, b = na.simulate(s), na.simulate(back)
    assert np.array_equal(a.q, b.q) and a.metrics == b.metrics


def test_from_toml_errors(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("")
    with pytest.raises(na.ScenarioError, match="empty"):
        Scenario.from_toml(p)
    p.write_bytes(b"\x00\xff\xfe garbage")
    with pytest.raises(na.ScenarioError):
        Scenario.from_toml(p)
    p.write_text("[plant\n")
    with pytest.raises(na.ScenarioError, match="TOML"):
        Scenario.from_toml(p)


def test_controller_kind_override_starts_from_that_kinds_defaults():
    s = na.preset("thesis-2link", controller="mlnn", overrides={"controller.kind": "slnn"})
    assert s.controller.kind == "slnn" and s.controller.K == 5.0
