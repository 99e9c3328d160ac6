"""Pieces several law kernels share: the leakage, the logistic unit, the network input,
the adaptive laws' regressor and the true rigid-body f for the estimation error.

On a chain (``plants.CHAIN``) the adaptive laws never form the n × 13 n regressor: one
two-velocity outward pass (:func:`chain_pass`) serves Y θ̂ (an inward Newton–Euler pass
with the estimated parameters, :func:`..chain.regressor_times`), Yᵀ r (one outward
recursion, :func:`..chain.regressor_transpose_times`) and the true f_rigid (the inward
pass with the true θ, :func:`chain_f_rigid`), each O(n).  Their scratch is
``work[o:o + chain_scratch(pp)]``: q̇_r (n), q̈_r (n), a joint vector (n), θ (13 n), then
the chain's own work array.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import chain, plants
from ..signals import E, E_DOT, F_TRUE, Q_DES, Q_M, QD_DES, QD_M, QDD_DES

LEAK_NONE = 0
LEAK_SIGMA = 1
LEAK_SIGMA_E = 2


@njit(cache=True, _nrt=False)
def leakage(kind, sigma, sig):
    """Leakage factor ℓ in θ̂̇ = … − Γ ℓ θ̂: 0, σ, or σ‖e‖ (the blocks' e-modification)."""
    if kind == LEAK_SIGMA:
        return sigma
    if kind == LEAK_SIGMA_E:
        s = 0.0
        for j in range(sig.shape[1]):
            s += sig[E, j] * sig[E, j]
        return sigma * np.sqrt(s)
    return 0.0


@njit(cache=True, _nrt=False)
def logistic(a):
    return 1.0 / (1.0 + np.exp(-a))


@njit(cache=True, _nrt=False)
def nn_input(sig, X, xo):
    """X = [1, q, q̇, q_d, q̇_d, q̈_d] into X[xo:xo + 1 + 5n] (SLNN/MLNN blocks; 11
    entries for two links)."""
    n = sig.shape[1]
    X[xo] = 1.0
    for j in range(n):
        X[xo + 1 + j] = sig[Q_M, j]
        X[xo + 1 + n + j] = sig[QD_M, j]
        X[xo + 1 + 2 * n + j] = sig[Q_DES, j]
        X[xo + 1 + 3 * n + j] = sig[QD_DES, j]
        X[xo + 1 + 4 * n + j] = sig[QDD_DES, j]


@njit(cache=True, _nrt=False, inline='always')
def regressor_control(plant_kind, sig, c2, s2, alpha, Y, yo):
    """The adaptive blocks' regressor Y(q, q̇, q_d, q̇_d) = −Y_SL(q, q̇, q̇_r, q̈_r) (5.5),
    row-major (n × p) into Y[yo:yo + n p]; c2, s2 = cos, sin of the measured q₂.

    With q̇_r = q̇_d − α e and q̈_r = q̈_d − α ė, Y θ = −M q̈_r − C q̇_r − F_v q̇ − dz.
    """
    n = sig.shape[1]
    j2 = n - 1
    plants.regressor_into(
        plant_kind, c2, s2, sig[QD_M, 0], sig[QD_M, j2],
        sig[QD_DES, 0] - alpha * sig[E, 0], sig[QD_DES, j2] - alpha * sig[E, j2],
        sig[QDD_DES, 0] - alpha * sig[E_DOT, 0], sig[QDD_DES, j2] - alpha * sig[E_DOT, j2], Y, yo)
    for i in range(n * plants.n_params(plant_kind)):
        Y[yo + i] = -Y[yo + i]


@njit(cache=True, _nrt=False)
def f_rigid(plant_kind, pp, sig, Y, yo):
    """f_rigid = Y θ with the true θ (dz = 0) from the regressor at Y[yo:], into sig[F_TRUE]."""
    n = sig.shape[1]
    p = plants.n_params(plant_kind)
    for i in range(n):
        fr = 0.0
        for k in range(p - n):
            fr += Y[yo + i * p + k] * pp[k]
        sig[F_TRUE, i] = fr


@njit(cache=True, _nrt=False)
def chain_scratch(pp):
    """Length of a chain law's scratch: q̇_r, q̈_r, a joint vector, θ (16 n), the chain's work."""
    return 16 * chain.n_joints(pp) + chain.work_size(pp)


@njit(cache=True, _nrt=False)
def chain_pass(pp, alpha, sig, work, o):
    """q̇_r = q̇_d − α e and q̈_r = q̈_d − α ė into work[o:o + n] and work[o + n:o + 2n],
    then the chain's two-velocity pass at the measured (q, q̇) into its work array
    work[o + 16 n:] (:func:`..chain.two_velocity_pass`)."""
    n = sig.shape[1]
    for j in range(n):
        work[o + j] = sig[QD_DES, j] - alpha * sig[E, j]
        work[o + n + j] = sig[QDD_DES, j] - alpha * sig[E_DOT, j]
    chain.two_velocity_pass(pp, sig[Q_M], sig[QD_M], work[o:o + n], work[o + n:o + 2 * n], work[o + 16 * n:])


@njit(cache=True, _nrt=False)
def chain_f_rigid(pp, sig, work, o):
    """f_rigid = −Y_SL θ = −(M q̈_r + C q̇_r + g + F(q̇)) with the chain's true θ, into
    sig[F_TRUE], after :func:`chain_pass` at the same offset ``o``."""
    n = sig.shape[1]
    th = work[o + 3 * n:o + 16 * n]
    chain.theta_into(pp, th)
    chain.regressor_times(pp, th, sig[QD_M], work[o + n:o + 2 * n], work[o + 16 * n:], work[o + 2 * n:o + 3 * n])
    for j in range(n):
        sig[F_TRUE, j] = -work[o + 2 * n + j]


@njit(cache=True, _nrt=False)
def nn_prologue(plant_kind, pp, alpha, sig, c2, s2, work, record):
    """The neural laws' input X = work[0:1 + 5n], and (if ``record``) f_rigid = Y θ
    into sig[F_TRUE] from the adaptive blocks' regressor (a chain: :func:`chain_f_rigid`),
    for the estimation error f̂ − f.  Returns the offset of the first free entry of ``work``."""
    n = sig.shape[1]
    nin = 1 + 5 * n
    nn_input(sig, work, 0)
    if plant_kind == plants.CHAIN:
        if record:
            chain_pass(pp, alpha, sig, work, nin)
            chain_f_rigid(pp, sig, work, nin)
        return nin + chain_scratch(pp)
    if record:
        regressor_control(plant_kind, sig, c2, s2, alpha, work, nin)
        f_rigid(plant_kind, pp, sig, work, nin)
    return nin + n * plants.n_params(plant_kind)
