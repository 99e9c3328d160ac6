"""What every control law declares, once: the base class of the law configurations.

A law is one module of :mod:`neuroadapt.definitions.laws`: a configuration class (a pydantic model
whose fields are the law's parameters, with defaults and meaning) that declares, as
class attributes, its label, equations, plants, kernel, feedback gains and estimate, and
implements the few methods below.  Its kernel module (``neuroadapt._kernels.laws``)
declares ``CODE`` and ``PARAMS``; the parameter array is generated from ``PARAMS`` and
:meth:`Law.values` by :func:`neuroadapt._kernels.layout.pack`, and the state vector from
:meth:`Law.state_shapes` and :meth:`Law.initial_state`.  Everything else — scenario
validation, the ``controllers`` listing, effort matching, reports — reads these.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from ..._config import Config
from ..._kernels import layout

Leakage = Literal["none", "sigma", "sigma_e"]
Variant = Literal["thesis", "corrected"]
PosFloat = Annotated[float, Field(gt=0)]
#: Kernel codes from here on are extension laws' (the shipped dispatch has those below).
FIRST_EXTENSION_CODE = 100
NonNegFloat = Annotated[float, Field(ge=0)]


@dataclass(frozen=True)
class Packed:
    """A controller ready for the kernel: kind code, parameters, initial states, names."""

    code: int
    params: np.ndarray
    x0: np.ndarray
    states: dict[str, tuple[int, tuple[int, ...]]]  # name -> (offset, shape)
    info: dict | None = None
    #: A law written in Python (:mod:`neuroadapt.definitions.laws.python`): what the Python sample loop
    #: calls (:mod:`neuroadapt.simulation.python_loop`); None for a compiled law.
    call: Any = None


@dataclass(frozen=True)
class Context:
    """What a law may know of the loop it is packed into.

    ``n`` joints; ``plant`` the scenario's plant section (``kind``, ``code``,
    ``model()``, ``effort_limits``); ``seed`` the scenario seed; ``q0``, ``qd0`` the
    initial state (None when only shapes are asked for).
    """

    n: int
    plant: Any
    seed: int = 0
    q0: np.ndarray | None = None
    qd0: np.ndarray | None = None

    def rng(self, stream: int) -> np.random.Generator:
        """Independent, reproducible stream ``stream`` of the scenario seed."""
        return np.random.default_rng(np.random.SeedSequence([self.seed, stream]))


def matrix(value, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a float array of ``shape``, or ValueError naming ``controller.NAME``."""
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"controller.{name} must have shape {shape}, got {a.shape}")
    return a


def finite_width(name: str, a: float) -> None:
    """U(−a, a) is drawn as −a + 2a·u: 2a must be a finite float (a < 8.98e307)."""
    if not np.isfinite(2.0 * a):
        raise ValueError(f"controller.{name} = {a:g}: the interval ±{name} is wider than the largest "
                         f"float; need {name} <= {np.finfo(float).max / 2:.4g}")


class Law(Config):
    """Fields every law has; subclasses add theirs and the declarations below."""

    alpha: PosFloat = Field(2.0, description="α of the filtered error r = ė + α e (5.2).")
    period: PosFloat | None = Field(
        None, description="Sample period T_s [s] of a digital (sampled-data, ZOH) controller, a whole "
                          "number of simulation.dt; default: continuous (see neuroadapt._kernels.sampled).")

    #: Name in tables and legends.
    label: ClassVar[str] = ""
    #: One colour per law (Okabe & Ito's colour-blind-safe palette where it reaches).
    colour: ClassVar[str] = "#7f7f7f"
    #: The equations implemented (thesis numbers or paper).
    equations: ClassVar[str] = "—"
    #: The plant kinds the law runs on.
    plants: ClassVar[tuple[str, ...]] = ("one_link", "two_link", "chain")
    #: The kernel module (``CODE``, ``PARAMS``) in neuroadapt._kernels.laws.
    kernel: ClassVar[ModuleType]
    #: The feedback gains that effort matching scales by one factor.
    gains: ClassVar[tuple[str, ...]] = ()
    #: What the estimate f̂ estimates, or None if the law has none.
    estimates: ClassVar[str | None] = None
    #: Variants (``controller.variant``), if the law has them.
    variants: ClassVar[tuple[str, ...]] = ()
    #: Fields filled in on the one-link motor where the user gave none (the thesis's chapter 4).
    one_link_defaults: ClassVar[dict[str, Any]] = {}
    #: State name → the field holding its initial value (None: zeros, or :meth:`initial_state`).
    initial_fields: ClassVar[dict[str, str]] = {}
    #: Where the gain on r changes during a run (:meth:`gain_on_r` of the states), what its
    #: floor :meth:`gain_floor` is made of, for the reports' unequal-gains note; None: the
    #: gain on r, if any, is constant.
    gain_floor_text: ClassVar[str | None] = None
    #: Fields with one entry per joint (checked against the plant's n by the scenario).
    joint_fields: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def kind_name(cls) -> str:
        return cls.model_fields["kind"].default

    @classmethod
    def summary(cls) -> str:
        """The one-line description: the first line of the docstring."""
        return (cls.__doc__ or "").strip().splitlines()[0]

    # -- what the scenario checks ----------------------------------------------------------
    def per_joint(self) -> list[tuple[str, Any]]:
        """(field path below ``controller.``, value) of every field that must have one entry
        per joint; by default the ``joint_fields``."""
        return [(f, getattr(self, f)) for f in self.joint_fields]

    def check(self, ctx: Context) -> None:
        """Checks that need the plant (ValueError naming the field); by default none."""

    # -- what the kernel gets -------------------------------------------------------------
    def values(self, ctx: Context) -> dict[str, Any]:
        """The value of every name of the kernel's ``PARAMS``."""
        return {}

    def state_shapes(self, ctx: Context) -> dict[str, tuple[int, ...]]:
        """The law's states in state-vector order: name → shape (row-major)."""
        return {}

    def initial_state(self, ctx: Context) -> dict[str, np.ndarray]:
        """Initial value of each state: its ``initial_fields`` field if set, else zeros."""
        out = {}
        for name, shape in self.state_shapes(ctx).items():
            field = self.initial_fields.get(name)
            v = getattr(self, field) if field else None
            out[name] = np.zeros(shape) if v is None else matrix(v, shape, field)
        return out

    def initial_shapes(self, ctx: Context) -> dict[str, tuple[int, ...]]:
        """Field → required shape of the fields that give an initial state."""
        shapes = self.state_shapes(ctx)
        return {f: shapes[s] for s, f in self.initial_fields.items() if s in shapes}

    def info(self, ctx: Context) -> dict:
        """Extra facts of the packed law for the run's metrics (e.g. a computed gain)."""
        return {}

    def pack(self, ctx: Context) -> Packed:
        """The kernel's arrays, generated from the declarations."""
        cp = layout.pack(self.alpha, self.kernel.PARAMS, self.values(ctx))
        x0, states, off = [], {}, 0
        init = self.initial_state(ctx)
        for name, shape in self.state_shapes(ctx).items():
            v = np.asarray(init[name], dtype=float).reshape(-1)
            states[name] = (off, shape)
            x0.append(v)
            off += v.size
        return Packed(self.kernel.CODE, cp, np.concatenate(x0) if x0 else np.zeros(0), states,
                      self.info(ctx))

    # -- what the reports get -------------------------------------------------------------
    def true_parameters(self, ctx: Context) -> tuple[str, np.ndarray] | None:
        """(state name, the true value it estimates), for the parameter-error metric; None
        if the law estimates no parameter vector."""
        return None

    def gain_on_r(self, states: dict[str, np.ndarray] | None = None):
        """The feedback gain on r (a number, or over time from the recorded ``states``);
        None if the law has no gain on r (PID, state feedback, open loop)."""
        return None

    def gain_floor(self) -> float | None:
        """The least effective gain on r over a run (what the reports' unequal-gains note
        compares); by default :meth:`gain_on_r` without states."""
        g = self.gain_on_r()
        return None if g is None else float(g)

    def gain_text(self) -> str:
        """The feedback gains in words, for the reports: ``name = value`` of each of
        :attr:`gains`, followed by "on r" where the law has a gain on r."""
        parts = []
        for g in self.gains:
            v = getattr(self, g)
            parts.append(f"{g} = " + ("[" + ", ".join(f"{x:.4g}" for x in v) + "]" if isinstance(v, list)
                                      else f"{v:.4g}"))
        return ", ".join(parts) + (" on r" if self.gain_on_r() is not None else "")
