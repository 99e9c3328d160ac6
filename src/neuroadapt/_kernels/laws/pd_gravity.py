"""PD plus gravity compensation: τ = −K_p e − K_d ė + ĝ(q).

Takegaki & Arimoto (1981), ASME J. Dyn. Syst. Meas. Control 103(2), 119–125; Spong,
Hutchinson & Vidyasagar (2006), §8.2.  ĝ is the gravity torque of the law's own model
(zero on the horizontal thesis arm and the one-link motor, where the law is plain PD).
"""

from __future__ import annotations

from numba import njit

from .. import plants
from ..layout import at, slots
from ..signals import E, E_DOT, Q_M, TAU

CODE = 9
#: ``model``: as :mod:`.computed_torque`'s, last so that it runs to the end of ``cp``.
PARAMS = ("kp", "kd", "model")
S_KP, S_KD, S_MODEL = slots(PARAMS)


@njit(cache=True, _nrt=False)
def law_pd_gravity(plant_kind, cp, sig, work):
    """ĝ(q) of the model at the measured q into τ (:func:`..plants.gravity`; work[0:]
    is the model's work array), then τ = −(K_p e + K_d ė) + ĝ per joint."""
    n = sig.shape[1]
    okp = at(cp, S_KP)
    okd = at(cp, S_KD)
    plants.gravity(plant_kind, cp[at(cp, S_MODEL):], sig[Q_M], work, sig[TAU])
    for j in range(n):
        sig[TAU, j] = -(cp[okp + j] * sig[E, j] + cp[okd + j] * sig[E_DOT, j]) + sig[TAU, j]
    return False
