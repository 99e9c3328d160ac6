"""The dispatch of the control-law kernels (one module per law in :mod:`.laws`).

Each law maps (t, measurement, reference, controller state, params) to the controller
torque τ, the derivative of its own states, and (for the adaptive and neural laws) its
estimate f̂ of the unknown dynamics f in M ṙ = f + τ − C r.

Calling convention (few array arguments, see :mod:`.signals`): a law reads the
measurement, the reference, e and ė from rows of the signal array ``sig`` and writes
r, τ, f̂ and f_rigid there; its states are ``xv[xo:xo + n_states]`` and their
derivatives go to ``dxv[dxo:…]``; ``work`` is flat scratch indexed by offsets.

The dispatcher :func:`law` and the small laws (PID, adaptive) are inlined into the
right-hand side (``inline='always'``): a call with a dozen array arguments costs tens of
ns, as much as the whole adaptive law.  The large neural and composite laws stay calls;
inlining them too doubled the cold compile time (≈ 50 → 85 s) for no measured gain.

The parameters ``cp`` of every law follow :mod:`.layout`: α (r = ė + α e (5.2); for laws
that do not use r it only sets the reported r) in ``cp[0]``, then the law's ``PARAMS``
by slot.  This dispatch is the one place of the kernels that asks which law runs.
"""

from __future__ import annotations

from numba import njit

from . import chain, plants
from .laws import adaptive, composite, computed_torque, mlnn, open_loop, pd_gravity, pid, slnn, state_feedback
from .laws._common import LEAK_NONE, LEAK_SIGMA, LEAK_SIGMA_E, chain_scratch, logistic  # noqa: F401 (re-exported)
from .laws.mlnn import DERIV_LOGISTIC, DERIV_THESIS, activation_derivative  # noqa: F401 (re-exported)
from .signals import E, E_DOT, R
from .spectral import NORM_FROBENIUS, NORM_SPECTRAL  # noqa: F401 (re-exported)

OPEN_LOOP = open_loop.CODE
PID = pid.CODE
STATE_FEEDBACK = state_feedback.CODE
ADAPTIVE = adaptive.CODE
SLNN = slnn.CODE
MLNN = mlnn.CODE
COMPOSITE = composite.CODE
COMPUTED_TORQUE = computed_torque.CODE
PD_GRAVITY = pd_gravity.CODE

# ``warm`` carries values from one evaluation to the next: the warm start of the
# spectral-norm iteration (:mod:`.spectral`).


@njit(cache=True)
def work_size(ckind, plant_kind, pp, cp):
    """Length of the laws' flat scratch ``work``."""
    n = plants.n_joints(plant_kind, pp)
    L = 0
    if ckind == SLNN:
        L = int(cp[int(cp[slnn.S_L])])
    elif ckind == MLNN:
        L = int(cp[int(cp[mlnn.S_L])])
    # an upper bound: the composite law's Y, G, R (3 n p) and ε (n), the neural input
    # (1 + 5n), the MLNN's vectors (4 L + 2) and the spectral norm's scratch (≤ 3 L² + 3 L);
    # on a chain the laws' scratch (laws._common.chain_scratch, with the chain's work
    # array) replaces Y, and the composite law's G, R (2 n p, p = 13 n) and ε (n) follow it
    if plant_kind == plants.CHAIN:
        p = chain.n_theta(pp)
        size = chain_scratch(pp) + 2 * n * p + 2 * n + (1 + 5 * n) + 4 * L + 2 + 3 * L * L + 3 * L
    else:
        p = plants.n_params(plant_kind)
        size = 3 * n * p + 2 * n + (1 + 5 * n) + 4 * L + 2 + 3 * L * L + 3 * L
    if ckind == COMPUTED_TORQUE or ckind == PD_GRAVITY:
        # the model-based laws: the commanded acceleration (n) and the model's dynamics work
        size = max(size, n + plants.work_size(plant_kind, pp))
    return size


@njit(cache=True)
def warm_size(ckind, cp, n):
    """Length of the ``warm`` array: the MLNN's top singular vectors of V̂ and Ŵ."""
    return mlnn.warm_size(cp, n) if ckind == MLNN else 4


@njit(cache=True, _nrt=False, inline='always')
def law(ckind, plant_kind, pp, cp, t, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record):
    """Evaluate one control law.  Returns True if the law has an estimate f̂.

    Writes r (5.2), τ, the state derivative ``dxv[dxo:]``, and for estimating laws f̂
    and, if ``record`` (the signals are kept: first RK4 stage, sample instants), the true
    rigid-body part f_rigid = Y θ (dz = 0) of the same regressor into ``sig[F_TRUE]``.
    c2, s2: cos and sin of the measured q₂ (1, 0 for one link).
    """
    n = sig.shape[1]
    alpha = cp[0]
    for j in range(n):
        sig[R, j] = sig[E_DOT, j] + alpha * sig[E, j]
    if ckind == MLNN:
        return mlnn.law_mlnn(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record)
    if ckind == ADAPTIVE:
        return adaptive.law_adaptive(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record)
    if ckind == PID:
        return pid.law_pid(cp, sig, xv, xo, dxv, dxo)
    if ckind == SLNN:
        return slnn.law_slnn(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record)
    if ckind == COMPOSITE:
        return composite.law_composite(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record)
    if ckind == STATE_FEEDBACK:
        return state_feedback.law_state_feedback(cp, sig)
    if ckind == COMPUTED_TORQUE:
        return computed_torque.law_computed_torque(plant_kind, cp, sig, work)
    if ckind == PD_GRAVITY:
        return pd_gravity.law_pd_gravity(plant_kind, cp, sig, work)
    return open_loop.law_open_loop(cp, t, sig)


@njit(cache=True, _nrt=False, inline='always')
def on_plant(ckind, plant_kind, cp, zaxis):
    """True if the law, evaluated at the plant's own state (ideal sensing: a continuous
    controller and no predictor), takes what the plant's forward dynamics forms at that
    state (:func:`.plants.form_into`) instead of computing it again: computed torque on a
    chain whose model is the plant's takes M(q) and b(q, q̇)
    (:func:`.laws.computed_torque.law_on_plant`), the adaptive law on a z-axis chain
    (``zaxis``: :func:`.plants.z_axes`) the link rotations
    (:func:`.laws.adaptive.law_on_frames`)."""
    if plant_kind == plants.CHAIN:
        if ckind == COMPUTED_TORQUE:
            return computed_torque.plant_model(cp)
        if ckind == ADAPTIVE:
            return zaxis
    return False


@njit(cache=True, _nrt=False, inline='always')
def law_on_plant(ckind, pp, cp, sig, xv, xo, dxv, dxo, work, pws, record):
    """:func:`law` for a law of :func:`on_plant`, the plant's M, b and link rotations formed
    in its work array ``pws``: r (5.2), τ, the state derivative and f̂ (and, if
    ``record``, f_rigid) as :func:`law`.  Returns True if the law has an estimate f̂."""
    alpha = cp[0]
    for j in range(sig.shape[1]):
        sig[R, j] = sig[E_DOT, j] + alpha * sig[E, j]
    if ckind == ADAPTIVE:
        return adaptive.law_on_frames(pp, cp, sig, xv, xo, dxv, dxo, work, pws, record)
    if ckind == COMPUTED_TORQUE:
        return computed_torque.law_on_plant(cp, sig, work, pws)
    return False
