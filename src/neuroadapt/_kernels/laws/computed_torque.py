"""Computed torque (inverse dynamics): τ = M̂(q)(q̈_d − K_d ė − K_p e) + b̂(q, q̇).

Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control* (2006), §8.3; Craig,
*Introduction to Robotics*, ch. 10.  With the exact model (M̂ = M, b̂ = b) and τ_in = τ
the error obeys ë + K_d ė + K_p e = 0 on every joint.

Two ways to the same τ.  In general (any plant, any sensing) one inverse-dynamics pass
of the law's own model at the measured (q, q̇) (:func:`law_computed_torque`).  On a chain
under ideal sensing (a continuous controller, no predictor: the measured state is the
plant's) the model is the plant with its inertial parameters times s = ``model_error``,
armature A and friction F exact (docs/conventions.md §4.7), and every rigid-body term is
linear in the inertial parameters, so with the plant's M = M_rb + A and
b = c + F (c = C q̇ + g):

.. math:: \\hat M a + \\hat b = s M_{rb} a + s c + A a + F = s (M a + c) + (1 - s) A a + F,

from the M(q) and b(q, q̇) the plant's forward dynamics forms at that state anyway
(:func:`law_on_plant`; :func:`..plants.form_into`): n² multiply-adds instead of an RNEA.
The two agree to rounding (tests/test_computed_torque.py).  ``plant_model`` says that the
model is the plant's so (always, from a scenario); with 0.0 the law always takes the
inverse-dynamics pass.
"""

from __future__ import annotations

from numba import njit

from .. import chain, plants
from . import _chain_ops
from ..layout import at, slots
from ..signals import E, E_DOT, QD_M, Q_M, QDD_DES, TAU

CODE = 8
#: ``model_error``: s, the factor on the model's inertial parameters; ``plant_model``:
#: 1.0 if ``model`` is the plant's own parameter array with the inertial parameters times
#: s (so :func:`law_on_plant` may stand for it; always so from a scenario), 0.0 for any
#: other model (the inverse-dynamics pass always); ``model``: the law's own plant
#: parameter array, last so that it runs to the end of ``cp``.
PARAMS = ("kp", "kd", "model_error", "plant_model", "model")
S_KP, S_KD, S_MODEL_ERROR, S_PLANT_MODEL, S_MODEL = slots(PARAMS)


@njit(cache=True, _nrt=False, inline='always')
def _acceleration(cp, sig, work):
    """a = q̈_d − K_d ė − K_p e into work[0:n]."""
    okp = at(cp, S_KP)
    okd = at(cp, S_KD)
    for j in range(sig.shape[1]):
        work[j] = sig[QDD_DES, j] - cp[okd + j] * sig[E_DOT, j] - cp[okp + j] * sig[E, j]


@njit(cache=True, _nrt=False)
def law_computed_torque(plant_kind, cp, sig, work):
    """a = q̈_d − K_d ė − K_p e into work[0:n], then τ = M̂ a + b̂ by one inverse-dynamics
    pass of the model at the measured (q, q̇) (a z-axis chain: the chain's z-axis RNEA
    :func:`..chain.rnea`; another chain: the fused RNEA :func:`._chain_ops.rnea`; else
    :func:`..plants.inverse_dynamics`); the model's work array is work[n:]."""
    n = sig.shape[1]
    model = cp[at(cp, S_MODEL):]
    _acceleration(cp, sig, work)
    if plant_kind == plants.CHAIN:
        if chain.all_revolute_z(model):
            chain.rnea(model, sig[Q_M], sig[QD_M], work[0:n], work[n:], sig[TAU])
        else:
            _chain_ops.rnea(model, sig[Q_M], sig[QD_M], work[0:n], work[n:], sig[TAU])
    else:
        plants.inverse_dynamics(plant_kind, model, sig[Q_M], sig[QD_M], work[0:n], work[n:], sig[TAU])
    return False


@njit(cache=True, _nrt=False, inline='always')
def plant_model(cp):
    """True if the law's model is the plant's with its inertial parameters times s."""
    return cp[at(cp, S_PLANT_MODEL)] != 0.0


@njit(cache=True, _nrt=False, inline='always')
def law_on_plant(cp, sig, work, pws):
    """τ = s (M a + c) + (1 − s) A a + F (module docstring) on a chain, from the plant's
    M (lower triangle), c and F that :func:`..chain.dynamics_form` left in its work
    array ``pws`` at the measured state, which must be the plant's own (ideal sensing);
    a = q̈_d − K_d ė − K_p e into work[0:n], A the armature of the law's model.  M a
    column by column (τ += M[:, j] a_j: n independent sums, where a row-by-row dot
    product would be one chain of dependent additions per joint)."""
    n = sig.shape[1]
    s = cp[at(cp, S_MODEL_ERROR)]
    model = cp[at(cp, S_MODEL):]
    _acceleration(cp, sig, work)
    o = chain.formed_at(n)
    L = o + 2 * n  # M[i, j] = pws[L + i n + j] for j ≤ i
    for i in range(n):
        sig[TAU, i] = 0.0
    for j in range(n):
        aj = work[j]
        for i in range(j):  # M[i, j] = M[j, i], row j of the lower triangle
            sig[TAU, i] += pws[L + j * n + i] * aj
        for i in range(j, n):  # column j of the lower triangle
            sig[TAU, i] += pws[L + i * n + j] * aj
    for i in range(n):
        arm = model[chain.HEADER + i * chain.STRIDE + 33]
        sig[TAU, i] = s * (sig[TAU, i] + pws[o + i]) + (1.0 - s) * arm * work[i] + pws[o + n + i]
    return False
