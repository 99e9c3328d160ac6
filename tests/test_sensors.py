"""Sensor models: quantisation, seeded noise, velocity estimate, delay; kernel vs plain."""

from __future__ import annotations

import numpy as np
import pytest

from neuroadapt.definitions import sensors as S
from neuroadapt._kernels import sensors as K
from neuroadapt.errors import ScenarioError
from neuroadapt.simulation.scenario.presets import preset

TS = 1e-3


def read(sensors: S.Sensors, q, qd, period=TS):
    """The compiled sensor chain over sampled true signals (rows = samples)."""
    q = np.ascontiguousarray(q, dtype=float)
    qd = np.ascontiguousarray(qd, dtype=float)
    n_samples, n = q.shape
    sp, size = S.pack(sensors, period, period, n_samples - 1, n, 0, 0)
    hs = np.zeros(size)
    qm = np.empty_like(q)
    qdm = np.empty_like(qd)
    K.drive(sp, hs, q, qd, qm, qdm)
    return qm, qdm


def signals(n_samples=3000, n=2):
    t = np.arange(n_samples)[:, None] * TS
    return 2.5 + 1.2 * np.sin(t * np.array([1.0, 1.3])[:n]), 1.2 * np.cos(t * np.array([1.0, 1.3])[:n])


@pytest.mark.parametrize("counts", [1024, 4096, 10000])
def test_quantisation_bounded_by_half_a_count(counts):
    q = np.linspace(-7.0, 7.0, 200_001)
    delta = 2 * np.pi / counts
    y = S.quantise(q, counts)
    assert np.max(np.abs(y - q)) <= delta / 2 * (1 + 1e-9)
    assert np.max(np.abs(y - q)) > 0.99 * delta / 2  # the bound is tight
    np.testing.assert_allclose(y / delta, np.round(y / delta), atol=1e-9)  # whole counts
    k = np.array([K.quantise(x, float(counts)) for x in q[::997]])
    np.testing.assert_array_equal(k, y[::997])


def test_encoder_reading_in_the_chain():
    q, qd = signals()
    s = S.Sensors(counts_per_rev=4096)
    qm, qdm = read(s, q, qd)
    assert np.max(np.abs(qm - q)) <= np.pi / 4096 * (1 + 1e-9)
    np.testing.assert_array_equal(qdm, qd)  # measured velocity untouched
    np.testing.assert_array_equal(qm, S.measure(s, q, qd, TS)[0])


def test_noise_is_bit_reproducible_from_the_seed():
    q, qd = signals()
    s = S.Sensors(noise_q=1e-3, noise_qd=[1e-2, 2e-2], seed=7)
    a = read(s, q, qd)
    b = read(s, q, qd)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    c = read(s.model_copy(update={"seed": 8}), q, qd)
    assert not np.array_equal(a[0], c[0])
    # the compiled chain reads the very table the plain one draws
    p = S.measure(s, q, qd, TS)
    np.testing.assert_array_equal(a[0], p[0])
    np.testing.assert_array_equal(a[1], p[1])


def test_noise_statistics():
    q, qd = signals(20_000)
    s = S.Sensors(noise_q=[1e-3, 4e-3], noise_qd=0.05, seed=3)
    qm, qdm = read(s, q, qd)
    for j, sig in enumerate([1e-3, 4e-3]):
        d = qm[:, j] - q[:, j]
        assert abs(d.mean()) < 4 * sig / np.sqrt(d.size)
        assert d.std() == pytest.approx(sig, rel=0.03)
    assert (qdm - qd).std() == pytest.approx(0.05, rel=0.03)
    # independent between joints and between q and q̇
    assert abs(np.corrcoef(qm[:, 0] - q[:, 0], qm[:, 1] - q[:, 1])[0, 1]) < 0.05
    assert abs(np.corrcoef(qm[:, 0] - q[:, 0], qdm[:, 0] - qd[:, 0])[0, 1]) < 0.05


def test_velocity_by_difference():
    t = np.arange(500)[:, None] * TS
    q = 0.3 + 0.75 * t  # a ramp: the backward difference is exact up to rounding
    qm, qdm = read(S.Sensors(velocity="difference"), q, np.zeros_like(q))
    assert qdm[0, 0] == 0.0
    np.testing.assert_allclose(qdm[1:, 0], 0.75, rtol=1e-9)
    # on an encoder, the difference is a whole number of counts per period
    qm, qdm = read(S.Sensors(velocity="difference", counts_per_rev=4096), *signals())
    quantum = 2 * np.pi / 4096 / TS
    np.testing.assert_allclose(qdm / quantum, np.round(qdm / quantum), atol=1e-6)


def test_velocity_filter_step_response():
    fc = 50.0
    a = np.exp(-2 * np.pi * fc * TS)
    qd = np.ones((200, 1))
    _, v = read(S.Sensors(velocity_cutoff=fc), np.zeros_like(qd), qd)
    # v_0 = 1 (starts at the first reading), then stays there; from a zero start:
    assert np.all(v == 1.0)
    qd[0] = 0.0
    _, v = read(S.Sensors(velocity_cutoff=fc), np.zeros_like(qd), qd)
    s = np.arange(200)
    np.testing.assert_allclose(v[:, 0], 1 - a ** s, atol=1e-12)


@pytest.mark.parametrize("d", [1, 3, 10])
def test_measurement_delay_is_an_exact_shift(d):
    q, qd = signals(400)
    s = S.Sensors(delay=d * TS)
    qm, qdm = read(s, q, qd)
    np.testing.assert_array_equal(qm[d:], q[:-d])
    np.testing.assert_array_equal(qdm[d:], qd[:-d])
    assert np.all(qm[:d] == q[0])  # before d samples: the first reading
    np.testing.assert_array_equal(qm, S.measure(s, q, qd, TS)[0])


def test_all_together_kernel_equals_plain():
    q, qd = signals()
    s = S.Sensors(noise_q=2e-3, counts_per_rev=2048, velocity="difference", velocity_cutoff=80.0,
                  delay=2 * TS, seed=11)
    a = read(s, q, qd)
    p = S.measure(s, q, qd, TS)
    np.testing.assert_allclose(a[0], p[0], rtol=0, atol=0)
    np.testing.assert_allclose(a[1], p[1], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("overrides, needle", [
    ({"sensors.counts_per_rev": 4096}, "controller.period"),
    ({"sensors.noise_q": 1e-3}, "controller.period"),
    ({"controller.period": 1e-3, "sensors.delay": 1.5e-3}, r"sensors\.delay"),
    ({"controller.period": 1e-3, "sensors.noise_q": -1.0}, r"sensors\.noise_q"),
    ({"controller.period": 1e-3, "sensors.counts_per_rev": 1}, "counts_per_rev"),
    ({"controller.period": 1e-3, "sensors.velocity": "difference", "sensors.noise_qd": 0.1}, "noise_qd"),
])
def test_bad_sensors_are_clear_errors(overrides, needle):
    with pytest.raises(ScenarioError, match=needle):
        preset("thesis-2link", overrides=overrides)
