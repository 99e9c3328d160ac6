"""PID per joint."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..._kernels.laws import pid as kernel
from ._law import Context, Law, matrix
from ._registry import register


@register
class PID(Law):
    """PID on −e per joint: τ = −(K_p e + K_i ∫e dt + K_d ė) (4.2), block Two Link PID.

    Runs on every plant; the gains have one entry per joint (defaults: the thesis's for
    two links, (4.2)'s for one link; a chain's must be given)."""

    kind: Literal["pid"] = "pid"
    kp: list[float] = Field([12.0, 6.0], description="Proportional gain per joint (one link: 4).")
    ki: list[float] = Field([3.0, 3.0], description="Integral gain per joint (one link: 3).")
    kd: list[float] = Field([10.0, 12.0], description="Derivative gain per joint (one link: 12).")

    label = "PID"
    colour = "#e69f00"
    equations = "(4.2)"
    kernel = kernel
    gains = ("kp", "ki", "kd")
    joint_fields = ("kp", "ki", "kd")
    one_link_defaults = {"kp": [4.0], "ki": [3.0], "kd": [12.0]}

    def values(self, ctx: Context):
        n = ctx.n
        return {name: matrix(getattr(self, name), (n,), name) for name in ("kp", "ki", "kd")}

    def state_shapes(self, ctx: Context):
        return {"integral_e": (ctx.n,)}

    def gain_text(self) -> str:
        return super().gain_text().replace("kp", "Kp").replace("ki", "Ki").replace("kd", "Kd") + " on −e"
