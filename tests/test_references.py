"""Reference paths: exact derivatives."""

import numpy as np

import neuroadapt as na
from neuroadapt.definitions.references import evaluate


def test_thesis_path_and_exact_derivatives():
    s = na.preset("thesis-2link")
    t = np.linspace(0, 10, 1001)
    q, qd, qdd = evaluate(s.reference.pack(2), t, 2)
    np.testing.assert_allclose(q, np.repeat(2.5 + 1.2 * np.sin(t)[:, None], 2, 1), atol=1e-15)
    np.testing.assert_allclose(qd, np.repeat(1.2 * np.cos(t)[:, None], 2, 1), atol=1e-15)
    np.testing.assert_allclose(qdd, np.repeat(-1.2 * np.sin(t)[:, None], 2, 1), atol=1e-15)


def test_harmonics_derivatives_by_finite_differences():
    s = na.preset("thesis-2link", overrides={"reference.harmonics": [
        {"amplitude": [0.3, 0.2], "omega": [2.7, 3.1], "phase": [0.5, -1.0]}],
        "reference.phase": [0.1, 0.2]})
    rp = s.reference.pack(2)
    t = np.linspace(0.1, 5, 50)
    h = 1e-5
    q, qd, qdd = evaluate(rp, t, 2)
    qp, qdp, _ = evaluate(rp, t + h, 2)
    qm, qdm, _ = evaluate(rp, t - h, 2)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd, atol=1e-8)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-8)


def test_constant_set_point():
    s = na.preset("thesis-2link", overrides={"reference.kind": "constant", "reference.offset": [1.0, -0.5]})
    q, qd, qdd = evaluate(s.reference.pack(2), [0.0, 3.0], 2)
    np.testing.assert_array_equal(q, [[1.0, -0.5], [1.0, -0.5]])
    assert not qd.any() and not qdd.any()
