"""Classical adaptive (Slotine–Li) law: one link (4.17)–(4.23), two links (5.6)–(5.7),
a chain (the same law with the chain's θ, Y θ̂ and Yᵀ r in O(n), :func:`._common.chain_adaptive`)."""

from __future__ import annotations

from numba import njit

from .. import plants
from ..layout import at, slots
from ..signals import E_DOT, F_HAT, F_TRUE, QD_M, QDD_DES, R, TAU
from ._common import chain_adaptive, chain_adaptive_frames, f_rigid, leakage, regressor_control

CODE = 3
#: ``leakage``: the code of :mod:`._common` (LEAK_NONE, LEAK_SIGMA, LEAK_SIGMA_E).
PARAMS = ("K", "Gamma", "sigma", "leakage")
S_K, S_GAMMA, S_SIGMA, S_LEAK = slots(PARAMS)


@njit(cache=True, _nrt=False, inline='always')
def law_adaptive(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record):
    """τ = −Y θ̂ − k r, θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂ (two links, a chain); τ = −Y Φ̂ − K r (one link)."""
    alpha = cp[0]
    K = cp[at(cp, S_K)]
    Gamma = cp[at(cp, S_GAMMA)]
    ell = leakage(int(cp[at(cp, S_LEAK)]), cp[at(cp, S_SIGMA)], sig)
    if plant_kind == plants.ONE_LINK:
        # Y = [−q̇, −q̈_d + α ė], Φ = [B, J]: τ = −Y Φ̂ − K r,
        # Φ̂̇ = Γ Yᵀ r − Γ ℓ Φ̂  (4.17), (4.23), AdaptiveControl block
        y0 = -sig[QD_M, 0]
        y1 = -sig[QDD_DES, 0] + alpha * sig[E_DOT, 0]
        r = sig[R, 0]
        fh = y0 * xv[xo] + y1 * xv[xo + 1]
        sig[F_HAT, 0] = fh
        if record:
            sig[F_TRUE, 0] = y0 * pp[1] + y1 * pp[0]
        sig[TAU, 0] = -fh - K * r
        dxv[dxo] = Gamma * y0 * r - Gamma * ell * xv[xo]
        dxv[dxo + 1] = Gamma * y1 * r - Gamma * ell * xv[xo + 1]
        return True
    if plant_kind == plants.CHAIN:
        # Y = −Y_SL: τ = Y_SL θ̂ − k r, θ̂̇ = −Γ Y_SLᵀ r − Γ ℓ θ̂, θ̂ of 13 n entries
        chain_adaptive(pp, alpha, K, Gamma, ell, sig, xv, xo, dxv, dxo, work, record)
        return True
    # τ = −Y θ̂ − k r, θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂  (5.6), (5.7), AdaptiveController block
    regressor_control(plant_kind, sig, c2, s2, alpha, work, 0)
    if record:
        f_rigid(plant_kind, pp, sig, work, 0)
    for i in range(2):
        fh = 0.0
        for k in range(7):
            fh += work[i * 7 + k] * xv[xo + k]
        sig[F_HAT, i] = fh
        sig[TAU, i] = -fh - K * sig[R, i]
    r0 = sig[R, 0]
    r1 = sig[R, 1]
    for k in range(7):
        dxv[dxo + k] = Gamma * (work[k] * r0 + work[7 + k] * r1) - Gamma * ell * xv[xo + k]
    return True



@njit(cache=True, _nrt=False, inline='always')
def law_on_frames(pp, cp, sig, xv, xo, dxv, dxo, work, pws, record):
    """:func:`law_adaptive` on a z-axis chain under ideal sensing, with the link rotations
    the plant's :func:`..chain.dynamics_form` left in its work array ``pws`` at the same q
    (:func:`._common.chain_adaptive_frames`): the same numbers, 7 sin/cos pairs and
    rotations fewer an evaluation."""
    ell = leakage(int(cp[at(cp, S_LEAK)]), cp[at(cp, S_SIGMA)], sig)
    chain_adaptive_frames(pp, cp[0], cp[at(cp, S_K)], cp[at(cp, S_GAMMA)], ell, sig, xv, xo, dxv, dxo, work,
                          record, pws)
    return True
