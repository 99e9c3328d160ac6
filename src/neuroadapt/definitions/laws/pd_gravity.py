"""PD plus gravity compensation."""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..._kernels.laws import pd_gravity as kernel
from ._law import Context
from ._model import ModelBased, model_of
from ._registry import register


@register
class PDGravity(ModelBased):
    """PD plus gravity compensation: τ = −K_p e − K_d ė + ĝ(q).

    Takegaki & Arimoto (1981); Spong, Hutchinson & Vidyasagar (2006), §8.2.  With the exact
    gravity a set point q* is reached with no steady-state error for any K_p, K_d > 0, where
    plain PD (``pid`` with K_i = 0) rests at e = −K_p⁻¹ g(q* + e).  ĝ is the gravity torque of
    the law's model (``model_error`` scales it, docs/conventions.md §4.7).  On the horizontal
    thesis arm and the one-link motor ĝ = 0 and the law is plain PD.  Default gains:
    K_p,j = ω_n² M̂_jj(q₀), K_d,j = 2 ζ ω_n M̂_jj(q₀) (each joint alone, the others held,
    at the model's inertia at the initial pose).  No estimate.
    """

    kind: Literal["pd_gravity"] = "pd_gravity"

    label = "PD + gravity"
    colour = "#999933"
    equations = "Takegaki & Arimoto (1981); Spong, Hutchinson & Vidyasagar (2006) §8.2"
    kernel = kernel

    def scale(self, ctx: Context) -> np.ndarray:
        q0 = np.zeros(ctx.n) if ctx.q0 is None else np.asarray(ctx.q0, dtype=float)
        return np.diag(model_of(ctx.plant, self.model_error).mass_matrix(q0)).copy()

    def _default_text(self):
        w2, d = f"{self.omega_n ** 2:.4g}", f"{2.0 * self.zeta * self.omega_n:.4g}"
        return f"{w2} M̂_jj(q₀)", f"{d} M̂_jj(q₀)"
