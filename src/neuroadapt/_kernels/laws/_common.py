"""Pieces several law kernels share: the leakage, the logistic unit, the network input,
the adaptive laws' regressor and the true rigid-body f for the estimation error.

On a chain (``plants.CHAIN``) the adaptive laws never form the n × 13 n regressor: one
fused outward and inward pass (:func:`._chain_ops.slotine_li`) gives Y θ̂ (the two-velocity
Newton–Euler recursion with the estimated parameters), θ̂̇ = −Γ Yᵀ r − Γ ℓ θ̂ (Yᵀ r by one
outward recursion) and, when recorded, the true f_rigid (the same recursion with the true
θ), all O(n) (:func:`chain_adaptive`; the neural laws' f_rigid: :func:`nn_prologue`).  Their
scratch is ``work[o:o + chain_scratch(pp)]``: q̇_r (n), q̈_r (n), Y θ̂ (n), Y θ (n), 12 n
spare, then the chain's work array.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import chain, plants
from . import _chain_ops
from ..signals import E, E_DOT, F_HAT, F_TRUE, Q_DES, Q_M, QD_DES, QD_M, QDD_DES, R, TAU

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


@njit(cache=True, _nrt=False, inline='always')
def input_layer(V, X, A, nin, L):
    """A = Vᵀ X for V (nin × L, row-major, a view indexed from 0): A_l = Σ_i V_il X_i, each
    sum in row order i = 0 … nin − 1 as a plain dot product, for four columns at a time,
    then two, then one (independent sums in registers; one column at a time would be one
    chain of nin dependent additions per unit, strided through V)."""
    l = 0
    while l + 4 <= L:
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        a3 = 0.0
        b = l
        for i in range(nin):
            xi = X[i]
            a0 += V[b] * xi
            a1 += V[b + 1] * xi
            a2 += V[b + 2] * xi
            a3 += V[b + 3] * xi
            b += L
        A[l] = a0
        A[l + 1] = a1
        A[l + 2] = a2
        A[l + 3] = a3
        l += 4
    if l + 2 <= L:
        a0 = 0.0
        a1 = 0.0
        b = l
        for i in range(nin):
            xi = X[i]
            a0 += V[b] * xi
            a1 += V[b + 1] * xi
            b += L
        A[l] = a0
        A[l + 1] = a1
        l += 2
    if l < L:
        a0 = 0.0
        b = l
        for i in range(nin):
            a0 += V[b] * X[i]
            b += L
        A[l] = a0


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
    """Length of a chain law's scratch: q̇_r, q̈_r, Y θ̂, Y θ, spare (16 n), the chain's work."""
    return 16 * chain.n_joints(pp) + chain.work_size(pp)


@njit(cache=True, _nrt=False, inline='always')
def chain_references(alpha, sig, work, o):
    """q̇_r = q̇_d − α e and q̈_r = q̈_d − α ė into work[o:o + n] and work[o + n:o + 2n]."""
    n = sig.shape[1]
    for j in range(n):
        work[o + j] = sig[QD_DES, j] - alpha * sig[E, j]
        work[o + n + j] = sig[QDD_DES, j] - alpha * sig[E_DOT, j]


@njit(cache=True, _nrt=False, inline='always')
def chain_adaptive(pp, alpha, K, Gamma, ell, sig, xv, xo, dxv, dxo, work, record):
    """The Slotine–Li part of the adaptive laws on a chain (Y = −Y_SL, θ̂ = xv[xo:xo + 13 n]):
    τ = Y_SL θ̂ − K r and f̂ = −Y_SL θ̂ into ``sig``, θ̂̇ = −Γ Y_SLᵀ r − Γ ℓ θ̂ into
    dxv[dxo:dxo + 13 n], and if ``record`` f_rigid = −Y_SL θ into sig[F_TRUE]; one fused
    pass (:func:`._chain_ops.slotine_li`) in ``work[0:chain_scratch(pp)]``."""
    n = sig.shape[1]
    p = 13 * n
    chain_references(alpha, sig, work, 0)
    _chain_ops.slotine_li(pp, xv[xo:xo + p], sig[Q_M], sig[QD_M], work[0:n], work[n:2 * n], sig[R], Gamma, ell,
                          True, record, work[16 * n:], work[2 * n:3 * n], dxv[dxo:dxo + p], work[3 * n:4 * n])
    _chain_adaptive_out(K, sig, work, record)


@njit(cache=True, _nrt=False, inline='always')
def chain_adaptive_frames(pp, alpha, K, Gamma, ell, sig, xv, xo, dxv, dxo, work, record, frames):
    """:func:`chain_adaptive` on a z-axis chain whose link rotations at the measured q are
    in ``frames``, the plant's work array after :func:`..chain.dynamics_form` at that q
    (ideal sensing): the pass takes them instead of computing them
    (:func:`._chain_ops.slotine_li_z`), the same numbers bit for bit."""
    n = sig.shape[1]
    p = 13 * n
    chain_references(alpha, sig, work, 0)
    _chain_ops.slotine_li_z(pp, xv[xo:xo + p], sig[Q_M], sig[QD_M], work[0:n], work[n:2 * n], sig[R], Gamma, ell,
                            True, record, work[16 * n:], frames, True, work[2 * n:3 * n], dxv[dxo:dxo + p],
                            work[3 * n:4 * n])
    _chain_adaptive_out(K, sig, work, record)


@njit(cache=True, _nrt=False, inline='always')
def _chain_adaptive_out(K, sig, work, record):
    """f̂ = −Y_SL θ̂, τ = −f̂ − K r and (``record``) f_rigid from the pass's Y θ̂, Y θ."""
    n = sig.shape[1]
    for i in range(n):
        fh = -work[2 * n + i]
        sig[F_HAT, i] = fh
        sig[TAU, i] = -fh - K * sig[R, i]
        if record:
            sig[F_TRUE, i] = -work[3 * n + i]


@njit(cache=True, _nrt=False)
def nn_prologue(plant_kind, pp, cp, s_L, s_K, s_Gamma_w, sig, c2, s2, work, record):
    """The neural laws' common start: their input X = work[0:1 + 5n] and (if ``record``)
    f_rigid = Y θ into sig[F_TRUE] from the adaptive blocks' regressor (a chain: the fused
    pass with the true θ only, :func:`._chain_ops.slotine_li`), for the estimation error
    f̂ − f.  ``s_L``, ``s_K``, ``s_Gamma_w``: the law's slots of L, K and Γ_w.  Returns
    (L, the offset of the first free entry of ``work``, K, Γ_w)."""
    n = sig.shape[1]
    nin = 1 + 5 * n
    L = int(cp[int(cp[s_L])])
    K = cp[int(cp[s_K])]
    Gamma_w = cp[int(cp[s_Gamma_w])]
    alpha = cp[0]
    nn_input(sig, work, 0)
    if plant_kind == plants.CHAIN:
        if record:
            chain_references(alpha, sig, work, nin)
            y = work[nin:nin + n]  # unused by the pass without θ̂
            _chain_ops.slotine_li(pp, y, sig[Q_M], sig[QD_M], work[nin:nin + n], work[nin + n:nin + 2 * n], y,
                                  0.0, 0.0, False, True, work[nin + 16 * n:], y, y, work[nin + 3 * n:nin + 4 * n])
            for j in range(n):
                sig[F_TRUE, j] = -work[nin + 3 * n + j]
        return L, nin + chain_scratch(pp), K, Gamma_w
    if record:
        regressor_control(plant_kind, sig, c2, s2, alpha, work, nin)
        f_rigid(plant_kind, pp, sig, work, nin)
    return L, nin + n * plants.n_params(plant_kind), K, Gamma_w
