"""Time signals of the closed loop (reference and deadzone widths, evaluated once per stage
time and once for joints that share a profile) against closed forms and the per-joint
kernels, for joints that share their parameters and joints that do not."""

from __future__ import annotations

import numpy as np
import pytest

import neuroadapt as na
from neuroadapt._kernels import actuators as ka
from neuroadapt._kernels import loop
from neuroadapt._kernels import references as kr

T = [0.0, 0.37, 2.5, 9.99]


def _signals(s, t):
    a = s.reference.pack(2), s.actuator.pack(2, s.simulation.horizon)
    sig = np.full((loop.N_SIG, 2), np.nan)
    loop.time_signals(a[0], a[1], t, 2, sig)
    return sig, a[1]


def test_thesis_path_and_default_widths_closed_form():
    s = na.preset("thesis-2link")
    for t in T:
        sig, _ = _signals(s, t)
        for j in range(2):  # (5.50) on both joints; docs/conventions.md §3.1 widths on both
            assert sig[loop.Q_DES, j] == pytest.approx(2.5 + 1.2 * np.sin(t), abs=1e-15)
            assert sig[loop.QD_DES, j] == pytest.approx(1.2 * np.cos(t), abs=1e-15)
            assert sig[loop.QDD_DES, j] == pytest.approx(-1.2 * np.sin(t), abs=1e-15)
            assert sig[loop.D_PLUS, j] == pytest.approx(0.35 + 0.05 * np.sin(0.5 * t), abs=1e-15)
            assert sig[loop.D_MINUS, j] == pytest.approx(-0.14 - 0.04 * np.sin(0.7 * t), abs=1e-15)


@pytest.mark.parametrize("overrides", [
    {},  # identical joints: the second copies the first
    {"reference.phase": [0.1, 0.2]},  # different joints
    {"reference.harmonics": [{"amplitude": [0.3, 0.2], "omega": [2.7, 3.1], "phase": [0.5, -1.0]}]},
    {"actuator.deadzone.joints": [False, True]},
    {"actuator.deadzone.joints": [True, False]},
    {"actuator.deadzone.kind": "constant"},
    {"actuator.deadzone.kind": "random", "actuator.deadzone.seed": 3},
    {"actuator.deadzone.kind": "none"},
])
def test_equal_to_the_per_joint_kernels(overrides):
    s = na.preset("thesis-2link", overrides=overrides)
    rp = s.reference.pack(2)
    for t in T:
        sig, ap = _signals(s, t)
        q, qd, qdd = np.zeros(2), np.zeros(2), np.zeros(2)
        kr.evaluate(rp, t, 2, q, qd, qdd)
        np.testing.assert_array_equal(sig[loop.Q_DES], q)
        np.testing.assert_array_equal(sig[loop.QD_DES], qd)
        np.testing.assert_array_equal(sig[loop.QDD_DES], qdd)
        for j in range(2):
            dp, dm = ka.widths(ap, t, j, 2)
            assert (sig[loop.D_PLUS, j], sig[loop.D_MINUS, j]) == (dp, dm)
