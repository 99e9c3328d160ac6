"""Multilayer neuroadaptive control."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..._kernels import spectral
from ..._kernels.laws import mlnn as kernel
from ._law import Context, Law, NonNegFloat, PosFloat, Variant, finite_width, matrix
from ._registry import register


@register
class MLNN(Law):
    """Multilayer neuroadaptive control (§5.4, block MLNN).

    σ̂ = [1, σ(V̂ᵀX)], τ = −Ŵᵀσ̂ − K r − e − c_v (v̄ + ‖V̂‖)² r − c_w (w̄ + ‖Ŵ‖)² r,
    Ŵ̇ = Γ_w (σ̂ − σ̂' V̂ᵀX) rᵀ, V̂̇ = Γ_v X rᵀ Ŵᵀ σ̂' (5.37)–(5.38).
    ``thesis``: σ̂' = 0.5 (1 − σ²), no σ-modification, spectral norms (docs/conventions.md §5.1, §5.3, §5.7).
    ``corrected``: σ̂' = σ (1 − σ), σ-modification −Γ_w σ_w Ŵ, −Γ_v σ_v V̂ (5.44)–(5.45),
    Frobenius norms as in the proof (5.40)–(5.47).
    """

    kind: Literal["mlnn"] = "mlnn"
    variant: Variant = Field("thesis", description="thesis (block as written) or corrected.")
    L: Annotated[int, Field(ge=1, le=200)] = Field(10, description="Number of hidden units.")
    K: PosFloat = Field(5.0, description="Feedback gain on r.")
    Gamma_w: NonNegFloat = Field(10.0, description="Output-weight adaptation gain Γ_w.")
    Gamma_v: NonNegFloat = Field(10.0, description="Input-weight adaptation gain Γ_v.")
    sigma_w: NonNegFloat = Field(0.1, description="σ-modification gain σ_w (corrected variant).")
    sigma_v: NonNegFloat = Field(0.1, description="σ-modification gain σ_v (corrected variant).")
    c_v: NonNegFloat = Field(5.0, description="Robust-term gain on (v̄ + ‖V̂‖)² r (block: 5).")
    v_bar: NonNegFloat = Field(2.0, description="Bound v̄ in the robust term (block: 2).")
    c_w: NonNegFloat = Field(5.0, description="Robust-term gain on (w̄ + ‖Ŵ‖)² r (block: 5).")
    w_bar: NonNegFloat = Field(3.0, description="Bound w̄ in the robust term (block: 3).")
    V_init_scale: NonNegFloat = Field(0.1, description="V̂(0) uniform in ±V_init_scale from the seed "
                                                       "(the width 2 V_init_scale must be a finite float).")
    W_hat0: list[list[float]] | None = Field(None, description="Initial Ŵ(0), shape (L+1, n) (default 0).")
    V_hat0: list[list[float]] | None = Field(None, description="Initial V̂(0), shape (1+5n, L) (default random).")

    label = "Multilayer NN"
    colour = "#d55e00"
    equations = "(5.37)–(5.38), (5.44)–(5.45)"
    plants = ("one_link", "two_link", "chain")
    kernel = kernel
    gains = ("K", "c_v", "c_w")
    estimates = "f through Ŵᵀ σ(V̂ᵀ X)"
    variants = ("thesis", "corrected")
    initial_fields = {"W_hat": "W_hat0", "V_hat": "V_hat0"}
    gain_floor_text = "MLNN: K + c_v v̄² + c_w w̄², its robust terms"

    @field_validator("V_init_scale")
    @classmethod
    def _no_negative_zero(cls, v: float) -> float:
        return v + 0.0  # −0.0 → 0.0: numpy's uniform(0.0, −0.0) refuses "high − low < 0"

    @model_validator(mode="after")
    def _width(self):
        finite_width("V_init_scale", self.V_init_scale)
        return self

    def values(self, ctx: Context):
        thesis = self.variant == "thesis"
        return {"L": self.L, "K": self.K, "Gamma_w": self.Gamma_w, "Gamma_v": self.Gamma_v,
                "sigma_w": self.sigma_w, "sigma_v": self.sigma_v, "c_v": self.c_v, "v_bar": self.v_bar,
                "c_w": self.c_w, "w_bar": self.w_bar,
                "deriv": kernel.DERIV_THESIS if thesis else kernel.DERIV_LOGISTIC,
                "sigma_mod": 0.0 if thesis else 1.0,
                "norm": spectral.NORM_SPECTRAL if thesis else spectral.NORM_FROBENIUS}

    def state_shapes(self, ctx: Context):
        return {"W_hat": (self.L + 1, ctx.n), "V_hat": (1 + 5 * ctx.n, self.L)}

    def initial_state(self, ctx: Context):
        nin = 1 + 5 * ctx.n
        W0 = np.zeros((self.L + 1, ctx.n)) if self.W_hat0 is None else matrix(self.W_hat0, (self.L + 1, ctx.n), "W_hat0")
        if self.V_hat0 is None:
            V0 = ctx.rng(1).uniform(-self.V_init_scale, self.V_init_scale, (nin, self.L))
        else:
            V0 = matrix(self.V_hat0, (nin, self.L), "V_hat0")
        return {"W_hat": W0, "V_hat": V0}

    def gain_on_r(self, states=None):
        """K + c_v (v̄ + ‖V̂‖)² + c_w (w̄ + ‖Ŵ‖)² (spectral norms in the thesis variant,
        Frobenius in the corrected one, docs/conventions.md §5.7); without ``states`` its
        floor K + c_v v̄² + c_w w̄²."""
        if states is None:
            return self.K + self.c_v * self.v_bar ** 2 + self.c_w * self.w_bar ** 2
        order = 2 if self.variant == "thesis" else "fro"
        nW = np.linalg.norm(states["W_hat"], ord=order, axis=(1, 2))
        nV = np.linalg.norm(states["V_hat"], ord=order, axis=(1, 2))
        return self.K + self.c_v * (self.v_bar + nV) ** 2 + self.c_w * (self.w_bar + nW) ** 2

    def gain_text(self) -> str:
        lo = self.gain_floor()
        return (f"K = {self.K:.4g}, c_v = {self.c_v:.4g}, c_w = {self.c_w:.4g}: K plus the robust terms "
                f"c_v (v̄ + ‖V̂‖)² + c_w (w̄ + ‖Ŵ‖)², an effective gain on r of at least K + c_v v̄² + c_w w̄² = "
                f"{lo:.4g} (and −e)")
