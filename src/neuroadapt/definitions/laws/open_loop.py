"""The open-loop torque source."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..._config import Config
from ..._kernels.laws import open_loop as kernel
from ._law import Context, Law, matrix
from ._registry import register


class TorqueTerm(Config):
    """One more sine term of the open-loop torque, per joint."""

    amplitude: list[float] = Field(description="Amplitude per joint [N m].")
    omega: list[float] = Field(description="Angular frequency per joint [rad/s].")
    phase: list[float] | None = Field(None, description="Phase per joint [rad] (default 0).")


@register
class OpenLoop(Law):
    """Open-loop torque source τ_j(t) = offset_j + Σ_k a_jk sin(ω_jk t + φ_jk), per joint.

    The first term is ``amplitude``, ``omega``, ``phase``; ``harmonics`` adds more.  A
    constant torque is ``amplitude = 0`` (every joint) with the torque in ``offset``.
    Runs on every plant; the feedback signals (e, r) are recorded but not used.
    """

    kind: Literal["open_loop"] = "open_loop"
    offset: list[float] | None = Field(None, description="Torque offset per joint [N m] (default 0).")
    amplitude: list[float] | None = Field(None, description="Torque amplitude per joint [N m] (default 1).")
    omega: list[float] | None = Field(None, description="Angular frequency per joint [rad/s] (default 1).")
    phase: list[float] | None = Field(None, description="Phase per joint [rad] (default 0).")
    harmonics: list[TorqueTerm] = Field(
        [], description="Extra sine terms added to the torque: tables [[controller.harmonics]] with "
                        "amplitude [N m], omega [rad/s] and phase [rad] (default 0), one entry per joint each.")

    label = "Open loop"
    equations = "τ_j(t) = offset_j + Σ_k a_jk sin(ω_jk t + φ_jk) (no feedback)"
    colour = "#7f7f7f"
    kernel = kernel
    gains = ("amplitude", "offset")
    joint_fields = ("offset", "amplitude", "omega", "phase")

    def per_joint(self):
        out = super().per_joint()
        for i, h in enumerate(self.harmonics):
            out += [(f"harmonics.{i}.{f}", getattr(h, f)) for f in ("amplitude", "omega", "phase")]
        return out

    def values(self, ctx: Context):
        n = ctx.n

        def v(x, d):
            return np.full(n, d) if x is None else matrix(x, (n,), "open_loop vector")
        terms = [(v(self.amplitude, 1.0), v(self.omega, 1.0), v(self.phase, 0.0))]
        terms += [(v(h.amplitude, 0.0), v(h.omega, 0.0), v(h.phase, 0.0)) for h in self.harmonics]
        off = v(self.offset, 0.0)
        # the reference layout of neuroadapt._kernels.references: [K, (offset, (a, ω, φ) × K) per joint]
        rp = [float(len(terms))]
        for j in range(n):
            rp.append(off[j])
            for a, w, ph in terms:
                rp += [a[j], w[j], ph[j]]
        return {"torque": np.array(rp)}

    def gain_text(self) -> str:
        return "open loop (no feedback)"
