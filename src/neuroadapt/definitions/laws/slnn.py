"""Single-layer neuroadaptive control."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from ..._kernels.laws import slnn as kernel
from ._law import Context, Law, Leakage, NonNegFloat, PosFloat, Variant, finite_width
from ._registry import register
from .adaptive import LEAK


@register
class SLNN(Law):
    """Single-layer neuroadaptive control (§5.3, block SLNN).

    τ = −Ŵᵀ φ(X) − K r, Ŵ̇ = Γ_w φ rᵀ − Γ_w ℓ Ŵ (5.16)–(5.17), X = [1, q, q̇, q_d, q̇_d, q̈_d].
    ``thesis``: every hidden unit gets Σ X (V ≡ 1) and the last unit stays 0 (docs/conventions.md §5.2).
    ``corrected``: a fixed input layer V, uniform in ±V_scale from the seed, all L units.
    """

    kind: Literal["slnn"] = "slnn"
    variant: Variant = Field("thesis", description="thesis (block as written) or corrected.")
    L: Annotated[int, Field(ge=1, le=200)] = Field(10, description="Number of hidden units.")
    K: PosFloat = Field(5.0, description="Feedback gain on r.")
    Gamma_w: NonNegFloat = Field(10.0, description="Output-weight adaptation gain Γ_w.")
    sigma: NonNegFloat = Field(0.1, description="Leakage gain σ.")
    leakage: Leakage = Field("sigma_e", description="Leakage: none, sigma or sigma_e (σ‖e‖).")
    V_scale: PosFloat = Field(0.3, description="Corrected variant: fixed V uniform in ±V_scale (the width "
                                                "2 V_scale must be a finite float).")
    W_hat0: list[list[float]] | None = Field(None, description="Initial Ŵ(0), shape (L+1, n) (default 0).")

    label = "Single-layer NN"
    colour = "#0072b2"
    equations = "(5.16)–(5.17)"
    plants = ("one_link", "two_link", "chain")
    kernel = kernel
    gains = ("K",)
    estimates = "f through Ŵᵀ φ(X)"
    variants = ("thesis", "corrected")
    initial_fields = {"W_hat": "W_hat0"}

    @model_validator(mode="after")
    def _width(self):
        finite_width("V_scale", self.V_scale)
        return self

    def values(self, ctx: Context):
        nin = 1 + 5 * ctx.n
        V = np.zeros((nin, self.L))
        if self.variant == "corrected":
            V = ctx.rng(2).uniform(-self.V_scale, self.V_scale, (nin, self.L))
        return {"L": self.L, "K": self.K, "Gamma_w": self.Gamma_w, "sigma": self.sigma,
                "leakage": LEAK[self.leakage], "corrected": 0.0 if self.variant == "thesis" else 1.0, "V": V}

    def state_shapes(self, ctx: Context):
        return {"W_hat": (self.L + 1, ctx.n)}

    def gain_on_r(self, states=None):
        return self.K
