"""State feedback on the one-link motor."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..._kernels.laws import state_feedback as kernel
from ._law import Context, Law
from ._registry import register


@register
class StateFeedback(Law):
    """State feedback τ = −K x + N q_d, x = [q, q̇] (4.5), block ControlInput (one link).

    K is the thesis gain [1, 0.05] unless ``poles`` are given, in which case K places
    the closed-loop poles of A − B K on the model (4.4)/(4.8) (scipy ``place_poles``).
    The resulting poles are reported in the metrics either way (docs/conventions.md §5.5).
    """

    kind: Literal["state_feedback"] = "state_feedback"
    K: list[float] = Field([1.0, 0.05], description="Feedback gain [K1, K2] on x = [q, q̇].")
    poles: list[list[float]] | None = Field(
        None, description="Desired closed-loop poles as [re, im] pairs; overrides K.")
    feedforward: float = Field(1.0, description="Gain N on q_d (the block feeds q_d directly).")

    label = "State feedback"
    colour = "#56b4e9"
    equations = "(4.5), (4.8)"
    plants = ("one_link",)
    kernel = kernel
    gains = ("K",)

    @model_validator(mode="after")
    def _check(self):
        if len(self.K) != 2:
            raise ValueError(f"K must have 2 entries [K1, K2], got {len(self.K)}")
        if self.poles is not None:
            if len(self.poles) != 2 or any(len(p) != 2 for p in self.poles):
                raise ValueError("poles must be two [re, im] pairs")
        return self

    def gain(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """K: the given one, or the gain that places ``poles`` as the eigenvalues of A − B K.

        Raises ValueError naming ``controller.poles`` if they cannot be placed: with one
        input a pole may appear once only, a complex pole needs its conjugate, and the
        gain must come out finite.
        """
        if self.poles is None:
            return np.array(self.K, dtype=float)
        from scipy.signal import place_poles

        p = np.array([complex(a, b) for a, b in self.poles])
        try:
            K = place_poles(A, B, p).gain_matrix.reshape(-1)
        except ValueError as err:  # scipy's own reason (repeated, not conjugate, not placeable)
            raise ValueError(f"controller.poles = {self.poles} cannot be placed: {err} (give two distinct "
                             "real poles [[a, 0], [b, 0]] or a conjugate pair [[a, w], [a, -w]])") from None
        if not np.all(np.isfinite(K)):
            raise ValueError(f"controller.poles = {self.poles} give a non-finite gain K = {K.tolist()}")
        return K

    def check(self, ctx: Context) -> None:
        self.gain(*ctx.plant.model().state_space())  # the poles must be placeable on this plant

    def _gain(self, ctx: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        A, B = ctx.plant.model().state_space()
        return self.gain(A, B), A, B

    def values(self, ctx: Context):
        return {"K": self._gain(ctx)[0], "feedforward": self.feedforward}

    def info(self, ctx: Context):
        K, A, B = self._gain(ctx)
        poles = np.linalg.eigvals(A - B @ K[None, :])
        return {"gain_K": K.tolist(),
                "closed_loop_poles": [[float(p.real), float(p.imag)] for p in sorted(poles, key=lambda z: z.imag)]}

    def gain_text(self) -> str:
        return f"K = [{', '.join(f'{x:.4g}' for x in self.K)}] on x = [q, q̇]"
