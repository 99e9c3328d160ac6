"""Result → pandas DataFrame / Parquet / JSON, with units (neuroadapt.simulation.results)."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pyarrow.parquet as pq
import pytest

import neuroadapt as na
from neuroadapt.simulation import results as io

SHORT = {"simulation.horizon": 0.05, "simulation.stride": 5}


@pytest.fixture(scope="module")
def mlnn():
    return na.simulate(na.preset("thesis-2link", controller="mlnn", overrides=SHORT))


@pytest.fixture(scope="module")
def adaptive_1link():
    return na.simulate(na.preset("thesis-1link", controller="adaptive", overrides=SHORT))


def test_columns_cover_every_signal_and_joint(mlnn):
    df = mlnn.to_dataframe()
    n_rows = mlnn.t.size
    assert len(df) == n_rows == 101  # 0.05 s / (1e-4 s · 5) + 1
    for name in io.SIGNALS:
        for j in (1, 2):
            np.testing.assert_array_equal(df[f"{name}_{j}"].to_numpy(), getattr(mlnn, name)[:, j - 1])
    np.testing.assert_array_equal(df["t"].to_numpy(), mlnn.t)
    # states flattened row-major with 1-based indices: W_hat_i_j = Ŵ[i-1, j-1]
    L1, n = mlnn.states["W_hat"].shape[1:]
    for i in range(L1):
        for j in range(n):
            np.testing.assert_array_equal(df[f"W_hat_{i + 1}_{j + 1}"].to_numpy(), mlnn.states["W_hat"][:, i, j])
    nin, L = mlnn.states["V_hat"].shape[1:]
    assert (nin, L) == (11, 10)
    np.testing.assert_array_equal(df[f"V_hat_{nin}_{L}"].to_numpy(), mlnn.states["V_hat"][:, -1, -1])
    assert len(df.columns) == 1 + 2 * len(io.SIGNALS) + len(io.NORMS) + L1 * n + nin * L


def test_signals_obey_their_definitions(mlnn):
    df = mlnn.to_dataframe()
    # e = q − q_d (docs/conventions.md §1), ‖e‖, ‖r‖
    np.testing.assert_allclose(df["e_1"], df["q_1"] - df["q_des_1"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(df["e_norm"], np.hypot(df["e_1"], df["e_2"]), rtol=1e-15)
    np.testing.assert_allclose(df["r_norm"], np.hypot(df["r_1"], df["r_2"]), rtol=1e-15)
    # the path (5.50) q_d = 2.5 + 1.2 sin t and the default deadzone widths (docs/conventions.md §3.1)
    t = df["t"].to_numpy()
    np.testing.assert_allclose(df["q_des_2"], 2.5 + 1.2 * np.sin(t), rtol=0, atol=1e-14)
    np.testing.assert_allclose(df["d_plus_1"], 0.35 + 0.05 * np.sin(0.5 * t), rtol=0, atol=1e-14)


def test_units_of_every_column(mlnn, adaptive_1link):
    df = mlnn.to_dataframe()
    units = df.attrs["units"]
    assert set(units) == set(df.columns)
    assert units["t"] == "s"
    assert units["q_1"] == units["e_2"] == "rad"
    assert units["qd_2"] == units["r_1"] == "rad/s"
    assert units["qdd_des_1"] == "rad/s^2"
    assert units["tau_1"] == units["u_2"] == units["tau_in_1"] == units["f_hat_2"] == "N m"
    assert units["W_hat_1_1"] == "N m"  # Ŵᵀσ̂ is a torque
    one = adaptive_1link.to_dataframe().attrs["units"]
    assert [one["Phi_hat_1"], one["Phi_hat_2"]] == ["N m s", "kg m^2"]  # Φ = [B, J] (4.17)
    assert one["theta_error"] == "mixed"
    assert "q_2" not in one


def test_theta_hat_units_follow_2_12():
    res = na.simulate(na.preset("thesis-2link", controller="adaptive", overrides=SHORT))
    units = res.to_dataframe().attrs["units"]
    # θ = [p1, p2, p3, fv1, fv2, dz1, dz2] (2.12)
    assert [units[f"theta_hat_{i}"] for i in range(1, 8)] == ["kg m^2"] * 3 + ["N m s"] * 2 + ["N m"] * 2


def test_parquet_round_trip_keeps_values_and_units(mlnn, tmp_path):
    path = io.write_timeseries(mlnn, tmp_path / "ts.parquet")
    df = mlnn.to_dataframe()
    back = io.read_timeseries(path)
    assert list(back.columns) == list(df.columns)
    np.testing.assert_array_equal(back.to_numpy(), df.to_numpy())  # bit-identical
    assert back.attrs["units"] == df.attrs["units"]
    schema = pq.read_schema(path)
    assert schema.field("tau_2").metadata[b"unit"] == b"N m"
    assert json.loads(schema.metadata[b"units"]) == df.attrs["units"]
    # the scenario travels with the data and loads back to the same scenario
    scenario = na.Scenario.from_dict(tomllib.loads(schema.metadata[b"scenario"].decode()))
    assert scenario == mlnn.scenario


def test_metrics_json(mlnn, tmp_path):
    path = io.write_metrics(mlnn, tmp_path / "m.json")
    data = json.loads(path.read_text())
    assert data == json.loads(json.dumps(mlnn.metrics))
    assert data["ise"] == mlnn.metrics["ise"]  # floats round-trip exactly
    assert data["ise_joint"] == mlnn.metrics["ise_joint"]


def test_json_has_no_nan():
    assert io._json_ready({"a": math.nan, "b": [1.0, math.inf], "c": np.float64(2.5)}) == \
        {"a": None, "b": [1.0, None], "c": 2.5}
    json.dumps(io._json_ready({"x": [math.nan]}), allow_nan=False)
