"""Scenarios: one validated, frozen description of a run (plant, actuator, reference,
controller, simulation), loadable from and writable to TOML, with presets.

Field paths such as ``"simulation.dt"`` or ``"actuator.deadzone.kind"`` address any
field; :func:`preset` and the command line's ``--set`` take them.
"""

from __future__ import annotations

import copy
import functools
import math
import os
import re
import sys
import tomllib
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
import tomli_w
from pydantic import Field, ValidationError, model_validator

from . import actuators as _act
from . import controllers as ctl
from . import sensors as _sens
from ._config import Config
from ._files import read_regular
from ._kernels import actuators as _ka
from ._kernels import plants as _kp
from .errors import ScenarioError

PosFloat = Annotated[float, Field(gt=0)]
PerJoint = _act.PerJoint


class Payload(Config):
    """A point mass added to the last link of a chain (:meth:`neuroadapt.models.Chain.with_payload`)."""

    mass: float = Field(0.0, ge=0, description="Payload mass [kg].")
    com: list[float] = Field([0.0, 0.0, 0.0], description="Its position in the last link's frame [m].")

    @model_validator(mode="after")
    def _three(self):
        if len(self.com) != 3:
            raise ValueError(f"plant.payload.com = {self.com} must have 3 entries (x, y, z in the last link's frame)")
        return self


class Friction(Config):
    """Per-joint friction of a chain, replacing the model file's (a number for every joint
    or one per joint): F_i = f_v,i q̇_i + f_c,i tanh(q̇_i / w_i) (sign(q̇_i) for w_i = 0)."""

    viscous: PerJoint | None = Field(None, description="Viscous friction f_v per joint [N m s/rad] (default: the file's).")
    coulomb: PerJoint | None = Field(None, description="Coulomb friction f_c per joint [N m] (default: the file's).")
    width: PerJoint | None = Field(None, description="Coulomb tanh width w per joint [rad/s]; 0: sign (default: the file's).")


@functools.lru_cache(maxsize=16)
def _load_model(name: str, stamp: tuple):
    from . import models

    return models.load(name)


def _model_stamp(name: str) -> tuple:
    """Modification time and size of a model file (a bundled name: ()), so that an edited
    file is read again."""
    path = Path(os.path.expanduser(name))  # Path.expanduser raises on an unknown ~user
    if path.suffix in (".xml", ".urdf") and path.is_file():
        st = path.stat()
        return (st.st_mtime_ns, st.st_size)
    return ()

#: Largest scenario, sweep or tune file read [bytes] (real files are a few kB).
MAX_FILE_BYTES = 4 * 2**20
#: Deepest nesting of tables and arrays in such a document (the schemas need 5).
MAX_DEPTH = 32
#: Most steps horizon / dt of one run.
MAX_STEPS = 50_000_000
#: Most constant segments of a random deadzone profile over the horizon.
MAX_SEGMENTS = 1_000_000


def _spaced(n: int) -> str:
    """50000000 → "50 000 000"."""
    return f"{n:,}".replace(",", " ")


class Plant(Config):
    """The manipulator.  Two links: (2.9) with the PLANT block's values; one link: (2.7);
    chain: a serial arm read from a model file (``plant.model``, see :mod:`neuroadapt.models`)."""

    kind: Literal["two_link", "one_link", "chain"] = Field(
        "two_link", description="two_link (2.9), one_link (2.7) or chain (a model file).")
    p1: PosFloat = Field(3.473, description="p1 = I1 + I2 + m2 l1² [kg m²] (two links).")
    p2: PosFloat = Field(0.242, description="p2 = m2 l1 lc2, the cos q2 coefficient [kg m²] (two links).")
    p3: PosFloat = Field(0.196, description="p3 = I2 = M22 [kg m²] (two links).")
    fv1: float = Field(5.3, ge=0, description="Viscous friction of joint 1 [N m s] (two links).")
    fv2: float = Field(1.1, ge=0, description="Viscous friction of joint 2 [N m s] (two links).")
    J: PosFloat = Field(1.0 / 33.13, description="Inertia J [kg m²] (one link; 1/J = 33.13).")
    B: float = Field(0.33 / 33.13, ge=0, description="Viscous friction B [N m s] (one link; B/J = 0.33).")
    # the file is ``plant.model`` in scenarios (the attribute is ``source``: ``model()`` is
    # the plant object, as for the closed forms)
    source: str | None = Field(None, alias="model",
                               description="Chain: a bundled model (neuroadapt.models.available()) "
                                           "or the path of a URDF or MJCF file.")
    payload: Payload | None = Field(None, description="Chain: a point mass on the last link (default: none).")
    gravity: list[float] | None = Field(None, description="Chain: gravity vector in base coordinates [m/s²] "
                                                          "(default: the file's).")
    friction: Friction | None = Field(None, description="Chain: per-joint friction (default: the file's).")

    @model_validator(mode="after")
    def _positive_mass(self):
        # det M(q) = p1 p3 − p3² − p2² cos² q2 must stay > 0 for every q2 (Property 2.1),
        # written p3 (p1 − p3) > p2 p2: products overflow to inf (never an exception) and
        # the comparison stays right unless both sides overflow (then it refuses)
        if self.kind == "two_link" and not self.p3 * (self.p1 - self.p3) > self.p2 * self.p2:
            raise ValueError(f"p1 = {self.p1:g}, p2 = {self.p2:g}, p3 = {self.p3:g} give a mass matrix that "
                             "is not positive definite for every q2; need p1 p3 > p3² + p2²")
        return self

    @model_validator(mode="after")
    def _chain_fields(self):
        given = [f for f, a in (("model", "source"), ("payload", "payload"), ("gravity", "gravity"),
                                ("friction", "friction")) if getattr(self, a) is not None]
        if self.kind != "chain":
            if given:
                raise ValueError(f"plant.{given[0]} applies to plant.kind = 'chain' only, not {self.kind!r}")
            return self
        if self.source is None:
            from .models import available

            raise ValueError("plant.model is required for plant.kind = 'chain': a bundled model "
                             f"({', '.join(available())}) or the path of a URDF or MJCF file")
        try:
            base = self._base()
        except ScenarioError as err:
            raise ValueError(f"plant.model = {self.source!r}: {err}") from None
        n = base.n
        if self.gravity is not None and len(self.gravity) != 3:
            raise ValueError(f"plant.gravity = {self.gravity} must have 3 entries (base coordinates)")
        if self.friction is not None:
            for f in ("viscous", "coulomb", "width"):
                v = getattr(self.friction, f)
                if v is not None and np.any(_act.per_joint(v, n, f"plant.friction.{f}") < 0):
                    raise ValueError(f"plant.friction.{f} = {v} must be >= 0")
        return self

    def _base(self):
        """The chain as read from ``plant.model`` (cached), without this scenario's overrides."""
        return _load_model(self.source, _model_stamp(self.source))

    @property
    def n(self) -> int:
        if self.kind == "chain":
            return self._base().n
        return 2 if self.kind == "two_link" else 1

    @property
    def code(self) -> int:
        return {"two_link": _kp.TWO_LINK, "one_link": _kp.ONE_LINK, "chain": _kp.CHAIN}[self.kind]

    def model(self):
        """The plant object: :class:`~neuroadapt.models.TwoLinkArm`,
        :class:`~neuroadapt.models.OneLinkMotor`, or the :class:`~neuroadapt.models.Chain`
        with this scenario's payload, gravity and friction applied."""
        from .models import OneLinkMotor, TwoLinkArm

        if self.kind == "two_link":
            return TwoLinkArm(self.p1, self.p2, self.p3, self.fv1, self.fv2)
        if self.kind == "one_link":
            return OneLinkMotor(self.J, self.B)
        ch = self._base()
        if self.payload is not None:
            ch = ch.with_payload(self.payload.mass, self.payload.com)
        if self.gravity is not None:
            ch = ch.with_gravity(self.gravity)
        if self.friction is not None:
            ch = ch.with_friction(self.friction.viscous, self.friction.coulomb, self.friction.width)
        return ch

    @property
    def effort_limits(self) -> np.ndarray | None:
        """The chain model's joint effort limits (None for the closed forms or a file without them)."""
        return self._base().effort_limits if self.kind == "chain" else None

    def pack(self) -> np.ndarray:
        m = self.model()
        return m.pack() if self.kind == "chain" else m.params()


class Deadzone(Config):
    """Input deadzone (3.1) with widths d⁺(t) > 0 > d⁻(t), per joint.

    Default profile (docs/conventions.md §3.1): d⁺ = 0.35 + 0.05 sin(0.5 t), d⁻ = −0.14 − 0.04 sin(0.7 t),
    the same on every joint.  Every width parameter is a number (every joint) or a list
    with one value per joint.
    """

    kind: Literal["none", "constant", "sinusoidal", "random"] = Field(
        "sinusoidal", description="none, constant, sinusoidal, or random piecewise-constant.")
    joints: list[bool] | None = Field(None, description="Deadzone on per joint (default: all on).")
    d_plus: PerJoint = Field(0.35, description="d⁺ (constant) or its mean (sinusoidal) [N m], per joint.")
    d_minus: PerJoint = Field(-0.14, description="d⁻ (constant) or its mean (sinusoidal) [N m], per joint.")
    d_plus_amplitude: PerJoint = Field(0.05, description="Sinusoidal: amplitude of d⁺ [N m], per joint.")
    d_plus_omega: PerJoint = Field(0.5, description="Sinusoidal: angular frequency of d⁺ [rad/s], per joint.")
    d_plus_phase: PerJoint = Field(0.0, description="Sinusoidal: phase of d⁺ [rad], per joint.")
    d_minus_amplitude: PerJoint = Field(-0.04, description="Sinusoidal: amplitude of d⁻ [N m], per joint.")
    d_minus_omega: PerJoint = Field(0.7, description="Sinusoidal: angular frequency of d⁻ [rad/s], per joint.")
    d_minus_phase: PerJoint = Field(0.0, description="Sinusoidal: phase of d⁻ [rad], per joint.")
    segment: PosFloat = Field(1.0, description="Random: duration of each constant segment [s]; at most "
                                                "1 000 000 segments over simulation.horizon.")
    d_plus_range: list[float] = Field([0.3, 0.4], description="Random: d⁺ uniform in [lo, hi] [N m].")
    d_minus_range: list[float] = Field([-0.18, -0.1], description="Random: d⁻ uniform in [lo, hi] [N m].")
    seed: int = Field(0, ge=0, description="Random: seed of the width sequence.")

    #: the per-joint fields, in the order of a joint's sinusoidal profile block
    PER_JOINT: ClassVar[tuple[str, ...]] = ("d_plus", "d_plus_amplitude", "d_plus_omega", "d_plus_phase",
                 "d_minus", "d_minus_amplitude", "d_minus_omega", "d_minus_phase")

    @model_validator(mode="after")
    def _check(self):
        def a(f):
            return np.atleast_1d(np.asarray(getattr(self, f), dtype=float))

        if np.any(a("d_plus") <= 0):
            raise ValueError(f"actuator.deadzone.d_plus = {self.d_plus} must be > 0")
        if np.any(a("d_minus") >= 0):
            raise ValueError(f"actuator.deadzone.d_minus = {self.d_minus} must be < 0")
        for f in ("d_plus_omega", "d_minus_omega"):
            if np.any(a(f) < 0):
                raise ValueError(f"actuator.deadzone.{f} = {getattr(self, f)} must be >= 0")
        if self.kind == "sinusoidal":
            # d⁺(t) > 0 > d⁻(t) for all t (per joint; other lengths are refused by the scenario)
            for mean, amp, sign, rule in (("d_plus", "d_plus_amplitude", 1, "> 0 (d⁺(t) > 0)"),
                                          ("d_minus", "d_minus_amplitude", -1, "< 0 (d⁻(t) < 0)")):
                m, w = a(mean), np.abs(a(amp))
                if m.size == w.size or 1 in (m.size, w.size):
                    edge = m - sign * w
                    if np.any(sign * edge <= 0):
                        op = "-" if sign > 0 else "+"
                        raise ValueError(f"{mean} {op} |{amp}| = {_show(edge)} must stay {rule}")
        for name, rng, sign in (("d_plus_range", self.d_plus_range, 1), ("d_minus_range", self.d_minus_range, -1)):
            if len(rng) != 2 or not rng[0] <= rng[1] or not (sign * rng[0] > 0 and sign * rng[1] > 0):
                raise ValueError(f"{name} = {rng} must be [lo, hi] with lo <= hi, "
                                 f"{'both > 0' if sign > 0 else 'both < 0'}")
        return self


def _show(a: np.ndarray) -> str:
    """One number as before (``0.3``), several as a list."""
    return f"{a[0]:g}" if a.size == 1 else "[" + ", ".join(f"{x:g}" for x in a) + "]"


class InverseDeadzone(Config):
    """Inverse deadzone (3.2), block Inv_DZ, built on the upper bounds d̄⁺, d̄⁻ of the widths
    (a number for every joint, or one per joint)."""

    enabled: bool = Field(True, description="Apply the inverse deadzone to the controller torque.")
    dbar_plus: PerJoint = Field(0.4, description="d̄⁺ ≥ 0 [N m], per joint.")
    dbar_minus: PerJoint = Field(-0.18, description="d̄⁻ ≤ 0 [N m], per joint.")

    @model_validator(mode="after")
    def _signs(self):
        if np.any(np.asarray(self.dbar_plus, dtype=float) < 0):
            raise ValueError(f"actuator.inverse.dbar_plus = {self.dbar_plus} must be >= 0")
        if np.any(np.asarray(self.dbar_minus, dtype=float) > 0):
            raise ValueError(f"actuator.inverse.dbar_minus = {self.dbar_minus} must be <= 0")
        return self


class Actuator(Config):
    """Actuator: controller torque τ → inverse deadzone (3.2) → u → ``chain`` elements,
    in the listed order → deadzone (3.1) → τ_in, on every joint.

    ``chain`` is empty by default (the thesis actuator).  Each element's parameters
    live in the section of its name (``actuator.saturation.u_max`` …) and are used
    only if the element is in the chain; see :mod:`neuroadapt.actuators`.
    """

    deadzone: Deadzone = Field(default_factory=Deadzone)
    inverse: InverseDeadzone = Field(default_factory=InverseDeadzone)
    chain: list[_act.ElementName] = Field(
        [], description="Elements between u and the deadzone, in order: saturation, backlash, "
                        "backlash_inverse, deadband, delay, smooth_deadzone (default: none).")
    saturation: _act.Saturation = Field(default_factory=_act.Saturation)
    backlash: _act.Backlash = Field(default_factory=_act.Backlash)
    backlash_inverse: _act.BacklashInverse = Field(default_factory=_act.BacklashInverse)
    deadband: _act.Deadband = Field(default_factory=_act.Deadband)
    delay: _act.Delay = Field(default_factory=_act.Delay)
    smooth_deadzone: _act.SmoothDeadzone = Field(default_factory=_act.SmoothDeadzone)

    def check(self, n: int, dt: float, horizon: float, effort_limits=None) -> None:
        """Per-joint lengths of every deadzone and inverse parameter, then the chain
        (:func:`neuroadapt.actuators.check_chain`)."""
        dz = self.deadzone
        if dz.joints is not None and len(dz.joints) != n:
            raise ValueError(f"actuator.deadzone.joints = {dz.joints} must have {n} entries (one per joint)")
        for f in Deadzone.PER_JOINT:
            _act.per_joint(getattr(dz, f), n, f"actuator.deadzone.{f}")
        for f in ("dbar_plus", "dbar_minus"):
            _act.per_joint(getattr(self.inverse, f), n, f"actuator.inverse.{f}")
        _act.check_chain(self, n, dt, horizon, effort_limits)

    def initial_state(self, n: int, dt: float) -> np.ndarray:
        """The chain's discrete state at t = 0 (see :func:`neuroadapt.actuators.pack_chain`)."""
        return _act.pack_chain(self, n, dt)[1]

    def pack(self, n: int, horizon: float, dt: float = 1e-4, effort_limits=None) -> np.ndarray:
        """The actuator array ``ap`` of :mod:`neuroadapt._kernels.actuators` for n joints;
        ``effort_limits``: the saturation's default limits (a chain model's)."""
        dz = self.deadzone
        kind = {"none": _ka.DZ_NONE, "constant": _ka.DZ_CONSTANT, "sinusoidal": _ka.DZ_SINUSOIDAL,
                "random": _ka.DZ_RANDOM}[dz.kind]
        on = np.array(dz.joints if dz.joints is not None else [True] * n, dtype=float)
        pj = {f: _act.per_joint(getattr(dz, f), n, f"actuator.deadzone.{f}") for f in Deadzone.PER_JOINT}
        if dz.kind == "constant":
            block = np.stack([pj["d_plus"], pj["d_minus"]], axis=1)  # (n, 2): a joint's parameters
            prof = [*pj["d_plus"], *pj["d_minus"]]
        elif dz.kind == "sinusoidal":
            block = np.stack([pj[f] for f in Deadzone.PER_JOINT], axis=1)  # (n, 8), joint-major
            prof = list(block.reshape(-1))
        elif dz.kind == "random":
            n_seg = int(math.floor(horizon / dz.segment)) + 1
            rng = np.random.default_rng(np.random.SeedSequence([dz.seed, 3]))
            w = np.empty((n_seg, n, 2))
            w[:, :, 0] = rng.uniform(dz.d_plus_range[0], dz.d_plus_range[1], (n_seg, n))
            w[:, :, 1] = rng.uniform(dz.d_minus_range[0], dz.d_minus_range[1], (n_seg, n))
            block = None
            prof = [dz.segment, n_seg, *w.reshape(-1)]
        else:
            block = None
            prof = []
        # the joint whose widths each joint copies: the first with the same switch and profile
        same = list(range(n))
        if block is not None:
            for j in range(n):
                same[j] = next(i for i in range(j + 1) if on[i] == on[j] and np.array_equal(block[i], block[j]))
        blocks = [on, _act.per_joint(self.inverse.dbar_plus, n, "actuator.inverse.dbar_plus"),
                  _act.per_joint(self.inverse.dbar_minus, n, "actuator.inverse.dbar_minus"), np.array(same, float)]
        head = [float(kind), float(self.inverse.enabled), float(n), 0.0, 0.0]
        head += [x for b in blocks for x in b]
        head[_ka.PROFILE_AT] = float(len(head))
        head[_ka.CHAIN_AT] = float(len(head) + len(prof))
        return np.array(head + prof + _act.pack_chain(self, n, dt, effort_limits)[0], dtype=float)


class SineTerm(Config):
    amplitude: list[float] = Field(description="Amplitude per joint [rad].")
    omega: list[float] = Field(description="Angular frequency per joint [rad/s].")
    phase: list[float] | None = Field(None, description="Phase per joint [rad] (default 0).")


class Reference(Config):
    """Desired path q_d(t) per joint, with its first two derivatives, of one of four kinds.

    ``sinusoid``: q_d = offset + amplitude sin(ω t + φ) (+ harmonics); the default is the
    thesis path (5.50), q_d = 2.5 + 1.2 sin t on every joint.  ``constant``: q_d = offset.
    ``quintic``: point to point through ``waypoints`` at ``times``, at rest at each (the
    rest-to-rest quintic between two waypoints, :func:`neuroadapt.references.quintic`),
    holding the first waypoint before its time and the last after its time.  ``recorded``:
    the samples of a CSV or Parquet ``file`` (a column ``t`` [s], one column per joint)
    through a C² cubic spline, q̇_d and q̈_d its derivatives
    (:func:`neuroadapt.references.spline`); the data must cover [0, simulation.horizon].
    """

    kind: Literal["sinusoid", "constant", "quintic", "recorded"] = Field(
        "sinusoid", description="sinusoid, constant set-point, quintic (waypoints) or recorded (a data file).")
    offset: list[float] | None = Field(None, description="Sinusoid, constant: offset per joint [rad] (default 2.5).")
    amplitude: list[float] | None = Field(None, description="Sinusoid: amplitude per joint [rad] (default 1.2).")
    omega: list[float] | None = Field(None, description="Sinusoid: angular frequency per joint [rad/s] (default 1).")
    phase: list[float] | None = Field(None, description="Sinusoid: phase per joint [rad] (default 0).")
    harmonics: list[SineTerm] = Field([], description="Sinusoid: extra sine terms added to the sinusoid.")
    waypoints: list[list[float]] | None = Field(
        None, description="Quintic (required): the joint positions at each waypoint, one entry per joint each [rad].")
    times: list[float] | None = Field(
        None, description="Quintic (required): the time of each waypoint [s], strictly increasing, the first >= 0.")
    file: str | None = Field(
        None, description="Recorded (required): a CSV (header row) or Parquet file with a column t [s] and one "
                          "column per joint [rad]; a relative path is taken from the scenario file's folder.")
    columns: list[str] | None = Field(
        None, description="Recorded: the joint columns in joint order (default q1 ... qn, and then the file "
                          "holds no other columns than t and those).")

    #: The fields of each kind (a field of another kind is refused; switching
    #: ``reference.kind`` with ``--set`` drops the fields the new kind does not have).
    FIELDS: ClassVar[dict[str, tuple[str, ...]]] = {
        "sinusoid": ("offset", "amplitude", "omega", "phase", "harmonics"),
        "constant": ("offset", "amplitude", "omega", "phase", "harmonics"),
        "quintic": ("waypoints", "times"),
        "recorded": ("file", "columns"),
    }

    @model_validator(mode="after")
    def _kind_fields(self):
        mine = self.FIELDS[self.kind]
        for f in type(self).model_fields:
            if f == "kind" or f in mine or getattr(self, f) in (None, []):
                continue
            owners = " or ".join(repr(k) for k, fs in self.FIELDS.items() if f in fs)
            raise ValueError(f"reference.{f} applies to reference.kind = {owners} only, not {self.kind!r}")
        for f in mine:
            if f in ("waypoints", "times", "file") and getattr(self, f) is None:
                need = {"quintic": "waypoints and reference.times (one time per waypoint)",
                        "recorded": "file (a CSV or Parquet file with a column t and one column per joint)"}
                raise ValueError(f"reference.{f} is required for reference.kind = {self.kind!r}: give "
                                 f"reference.{need[self.kind]}")
        if self.kind == "quintic":
            t, w = self.times, self.waypoints
            if len(t) == 0 or len(t) != len(w):
                raise ValueError(f"reference.times has {len(t)} entries and reference.waypoints {len(w)}: "
                                 "give one time per waypoint (at least one)")
            if t[0] < 0:
                raise ValueError(f"reference.times = {t}: the first time must be >= 0 (the run starts at 0)")
            for i in range(len(t) - 1):
                if not t[i + 1] > t[i]:
                    raise ValueError(f"reference.times = {t} must be strictly increasing: entry {i + 1} "
                                     f"({t[i + 1]:g}) is not after entry {i} ({t[i]:g})")
            if len({len(p) for p in w}) == 1:
                from .references import quintic

                if not np.isfinite(quintic(t, w).c).all():
                    raise ValueError(f"reference.waypoints and reference.times = {t} give a path that is not a "
                                     "finite number (waypoints too far apart for float or times too close together)")
        if self.kind == "recorded":
            if not self.file.strip():
                raise ValueError(f"reference.file = {self.file!r} is empty; give a CSV or Parquet file")
            if self.columns is not None:
                from .references import TIME_COLUMN

                for c in self.columns:
                    if not c.strip() or c.strip() == TIME_COLUMN or self.columns.count(c) > 1:
                        raise ValueError(f"reference.columns = {self.columns}: {c!r} cannot name a joint "
                                         f"column (names must be distinct, not empty and not {TIME_COLUMN!r})")
        return self

    def recorded(self, n: int):
        """``(t, q, rp)`` of a recorded reference (:func:`neuroadapt.references.recorded`)."""
        from .references import recorded

        cols = None if self.columns is None else [c.strip() for c in self.columns]
        return recorded(self.file, cols, n)

    def pack(self, n: int) -> np.ndarray:
        from . import references as _ref

        if self.kind == "quintic":
            return _ref.pack(_ref.quintic(self.times, self.waypoints))
        if self.kind == "recorded":
            return self.recorded(n)[2]

        def v(x, d):
            return np.full(n, d) if x is None else np.asarray(x, dtype=float)
        off = v(self.offset, 2.5)
        if self.kind == "constant":
            return np.concatenate([[0.0], off])
        terms = [(v(self.amplitude, 1.2), v(self.omega, 1.0), v(self.phase, 0.0))]
        terms += [(v(h.amplitude, 0.0), v(h.omega, 0.0), v(h.phase, 0.0)) for h in self.harmonics]
        rp = [float(len(terms))]
        for j in range(n):
            rp.append(off[j])
            for a, w, p in terms:
                rp += [a[j], w[j], p[j]]
        return np.array(rp)

    def vectors(self):
        """(field, value) of every per-joint vector (one entry per joint each)."""
        yield "offset", self.offset
        yield "amplitude", self.amplitude
        yield "omega", self.omega
        yield "phase", self.phase
        for i, h in enumerate(self.harmonics):
            yield f"harmonics.{i}.amplitude", h.amplitude
            yield f"harmonics.{i}.omega", h.omega
            yield f"harmonics.{i}.phase", h.phase
        for i, w in enumerate(self.waypoints or []):
            yield f"waypoints.{i}", w
        yield "columns", self.columns


class Simulation(Config):
    """Horizon, integrator, initial conditions, recording and seed."""

    horizon: PosFloat = Field(10.0, description="Final time T [s].")
    dt: PosFloat = Field(1e-4, description="Integration step [s] (RK4), the thesis's sampling time.")
    method: Literal["rk4", "solve_ivp"] = Field("rk4", description="rk4 (compiled, fixed step) or solve_ivp (scipy, check).")
    ivp_method: Literal["RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"] = Field(
        "DOP853", description="solve_ivp method.")
    rtol: PosFloat = Field(1e-8, description="solve_ivp relative tolerance.")
    atol: PosFloat = Field(1e-10, description="solve_ivp absolute tolerance.")
    max_step: PosFloat | None = Field(None, description="solve_ivp largest step [s] (default: dt·stride).")
    stride: Annotated[int, Field(ge=1, le=MAX_STEPS)] = Field(1, description="Record every stride-th step (at most 50 000 000).")
    q0: list[float] | None = Field(None, description="Initial joint angles [rad] (default q_d(0)).")
    qd0: list[float] | None = Field(None, description="Initial joint velocities [rad/s] (default 0).")
    seed: Annotated[int, Field(ge=0)] = Field(0, description="Seed of the random initial weights.")
    divergence_bound: PosFloat = Field(1e6, description="A state entry beyond this magnitude is divergence.")

    @model_validator(mode="after")
    def _grid(self):
        if self.dt > self.horizon:
            raise ValueError(f"dt = {self.dt:g} must not exceed horizon = {self.horizon:g}")
        steps = self.horizon / self.dt  # inf if it overflows (dt = 5e-324)
        if not steps <= MAX_STEPS:
            raise ValueError(f"horizon / dt = {self.horizon:g} / {self.dt:g} = {steps:.4g} steps; at most "
                             f"{_spaced(MAX_STEPS)} are allowed")
        n = round(steps)
        if abs(n * self.dt - self.horizon) > 1e-9 * self.horizon:
            raise ValueError(f"horizon = {self.horizon:g} must be a whole number of steps dt = {self.dt:g}")
        return self

    @property
    def n_steps(self) -> int:
        return round(self.horizon / self.dt)


class Scenario(Config):
    """A complete closed-loop experiment."""

    name: str = Field("custom", description="Name shown in reports.")
    description: str = Field("", description="Free text.")
    plant: Plant = Field(default_factory=Plant)
    actuator: Actuator = Field(default_factory=Actuator)
    reference: Reference = Field(default_factory=Reference)
    controller: ctl.ControllerConfig = Field(default_factory=ctl.MLNN)
    simulation: Simulation = Field(default_factory=Simulation)
    sensors: _sens.Sensors = Field(default_factory=_sens.Sensors)

    @model_validator(mode="before")
    @classmethod
    def _one_link_defaults(cls, data: Any):
        if not isinstance(data, dict):
            return data
        plant = data.get("plant")
        kind = plant.get("kind") if isinstance(plant, dict) else getattr(plant, "kind", None)
        c = data.get("controller")
        if kind == "one_link" and isinstance(c, dict) and isinstance(c.get("kind", "mlnn"), str):
            law = ctl.KINDS.get(c.get("kind", "mlnn"))
            extra = law.one_link_defaults if law is not None else {}
            data = {**data, "controller": {**extra, **c}}
        return data

    @model_validator(mode="after")
    def _shapes(self):
        n = self.plant.n
        c = self.controller
        kind = c.kind
        if self.plant.kind not in c.plants:
            allowed = ", ".join(k for k, law in ctl.KINDS.items() if self.plant.kind in law.plants)
            raise ValueError(f"controller.kind = {kind!r} is not available for plant.kind = "
                             f"{self.plant.kind!r}: it runs on {', '.join(c.plants)} "
                             f"(allowed: {allowed})")
        checks = [(f"reference.{k}", v) for k, v in self.reference.vectors()]
        checks += [("simulation.q0", self.simulation.q0), ("simulation.qd0", self.simulation.qd0)]
        checks += [(f"controller.{f}", v) for f, v in c.per_joint()]
        for path, v in checks:
            if v is not None and len(v) != n:
                raise ValueError(f"{path} = {v} must have {n} entries (one per joint)")
        ctx = ctl.Context(n, self.plant)
        for name, shape in c.initial_shapes(ctx).items():
            v = getattr(c, name, None)
            if v is not None and np.shape(np.asarray(v, dtype=object)) != shape:
                raise ValueError(f"controller.{name} must have shape {shape}, got {np.shape(np.asarray(v, dtype=object))}")
        c.check(ctx)
        return self

    @model_validator(mode="after")
    def _recorded(self):
        ref, horizon = self.reference, self.simulation.horizon
        if ref.kind != "recorded":
            return self
        t = ref.recorded(self.plant.n)[0]
        if t[0] > 0.0:
            raise ValueError(f"reference.file = {ref.file!r}: the data start at t = {t[0]:g} s, after the "
                             "run's start at 0; the t column must cover [0, simulation.horizon]")
        if horizon > t[-1]:
            raise ValueError(f"simulation.horizon = {horizon:g} s runs past the data of reference.file = "
                             f"{ref.file!r} (t from {t[0]:g} to {t[-1]:g} s); allowed: a horizon of at most "
                             f"{t[-1]:g} s, or a longer recording")
        return self

    @model_validator(mode="after")
    def _hardware(self):
        # actuator chain, sampled-data period and sensors against the fine grid dt; every
        # buffer they need (delay lines, random widths, noise) is bounded by the horizon
        dt, horizon = self.simulation.dt, self.simulation.horizon
        dz = self.actuator.deadzone
        if dz.kind == "random" and not horizon / dz.segment <= MAX_SEGMENTS:
            raise ValueError(f"actuator.deadzone.segment = {dz.segment:g} s gives simulation.horizon / segment = "
                             f"{horizon / dz.segment:.4g} segments; at most {_spaced(MAX_SEGMENTS)} are "
                             f"allowed (segment >= {horizon / MAX_SEGMENTS:g} s)")
        self.actuator.check(self.plant.n, dt, horizon, self.plant.effort_limits)
        period = self.controller.period
        if period is not None:
            if period > horizon:
                raise ValueError(f"controller.period = {period:g} s must not exceed simulation.horizon = "
                                 f"{horizon:g} s")
            m = round(period / dt)
            if m < 1 or abs(m * dt - period) > 1e-9 * period:
                raise ValueError(f"controller.period = {period:g} s must be a whole number (>= 1) of "
                                 f"steps simulation.dt = {dt:g} s")
        _sens.check(self.sensors, period, self.plant.n, horizon)
        stateful = [c for c in self.actuator.chain if c in _act.STATEFUL]
        if self.simulation.method != "rk4" and (stateful or period is not None):
            what = f"actuator.chain elements {stateful}" if stateful else "controller.period"
            raise ValueError(f"{what} need simulation.method = 'rk4' (discrete states stepped on the "
                             f"fixed grid), not {self.simulation.method!r}")
        return self

    # ---- conversions -------------------------------------------------------------
    def to_dict(self) -> dict:
        return self.model_dump(mode="json", exclude_none=True, by_alias=True)

    def to_toml(self, path: str | Path | None = None) -> str:
        text = tomli_w.dumps(self.to_dict())
        if path is not None:
            Path(path).write_text(text)
        return text

    def resolved(self) -> "Scenario":
        """The same run with every default that stands for a value written out.

        Unset (None) fields that mean a value become that value: the path's ``offset``
        (2.5), ``amplitude`` (1.2), ``omega`` (1), ``phase`` (0) per joint and the
        harmonics' phases (0); the initial state ``simulation.q0`` = q_d(0) and
        ``simulation.qd0`` = 0; ``actuator.deadzone.joints`` (all on); the initial
        estimates θ̂(0) and Ŵ(0) (zero).  It simulates to the same bits as ``self``.
        Fields whose unset value means "none" (``controller.period``, the encoder, the
        velocity filter, ``simulation.max_step``) and the random ``V_hat0`` (drawn from
        ``simulation.seed``) stay unset.
        """
        from ._kernels import references as _kr

        n = self.plant.n
        d = self.model_dump(mode="json")
        ref = d["reference"]
        for key, default in (("offset", 2.5), ("amplitude", 1.2), ("omega", 1.0), ("phase", 0.0)):
            if ref[key] is None and self.reference.kind in ("sinusoid", "constant"):
                ref[key] = [default] * n
        for h in ref["harmonics"]:
            if h["phase"] is None:
                h["phase"] = [0.0] * n
        sim = d["simulation"]
        if sim["q0"] is None:
            q_des0 = np.zeros(n)
            _kr.evaluate(self.reference.pack(n), 0.0, n, q_des0, np.zeros(n), np.zeros(n))
            sim["q0"] = q_des0.tolist()
        if sim["qd0"] is None:
            sim["qd0"] = [0.0] * n
        dz = d["actuator"]["deadzone"]
        if dz["joints"] is None:
            dz["joints"] = [True] * n
        c = d["controller"]
        for name, shape in self.controller.initial_shapes(ctl.Context(n, self.plant)).items():
            if name != "V_hat0" and c.get(name, 0) is None:
                c[name] = np.zeros(shape).tolist()
        return Scenario.from_dict(_drop_none(d))

    def unset_fields(self) -> dict[str, str]:
        """Dotted path → description of every field left unset (None) in this scenario."""
        out = {}

        def walk(model, prefix):
            for name, field in type(model).model_fields.items():
                v = getattr(model, name)
                if v is None:
                    out[prefix + name] = field.description or ""
                elif hasattr(type(v), "model_fields"):
                    walk(v, f"{prefix}{name}.")
                elif isinstance(v, list):
                    for i, x in enumerate(v):
                        if hasattr(type(x), "model_fields"):
                            walk(x, f"{prefix}{name}.{i}.")
        walk(self, "")
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "Scenario":
        problem = nesting_problem(data)
        if problem:
            raise ScenarioError(f"invalid scenario: {problem}")
        try:
            return cls.model_validate(data)
        except ValidationError as err:
            raise ScenarioError.from_validation(err, model=cls) from None

    @classmethod
    def from_toml(cls, path: str | Path) -> "Scenario":
        data = read_toml(path, "scenario file")
        if not data:
            raise ScenarioError(f"{path}: empty scenario file (expected sections such as [plant], [controller])")
        return cls.from_dict(_files_from(data, Path(path).parent))

    def with_controller(self, kind: str, variant: str | None = None) -> "Scenario":
        """This scenario under the controller ``kind`` (and ``variant``).

        The one way to switch a scenario's controller.  The same kind keeps this
        scenario's gains; another kind starts from its defaults (on the one-link motor,
        the thesis's one-link gains, :attr:`neuroadapt.laws.Law.one_link_defaults`),
        keeping the variant where the new law has it and the sample period
        ``controller.period`` (it belongs to the hardware, not to the law).  ``variant``
        then sets ``controller.variant``.

        Raises
        ------
        ScenarioError
            An unknown kind (naming the nearest and the allowed ones), a variant for a law
            without variants or a variant the law does not have, or a law not available
            on this plant.
        """
        data = self.to_dict()
        data["controller"] = switched_controller(data["controller"], kind, variant)
        return Scenario.from_dict(data)

    def with_overrides(self, overrides: dict[str, Any] | None) -> "Scenario":
        """A new scenario with fields replaced by dotted path: ``{"simulation.dt": 1e-3}``."""
        if not overrides:
            return self
        data = self.to_dict()
        for path, value in overrides.items():
            set_path(data, path, value)
        return Scenario.from_dict(data)


def _files_from(data: dict, folder: Path) -> dict:
    """``data`` with a relative ``reference.file`` taken from ``folder`` (the scenario
    file's) and made absolute, so that every copy of the scenario (``with_overrides``, a
    sweep's workers, the ``scenario.toml`` beside results) reads the same file."""
    ref = data.get("reference")
    f = ref.get("file") if isinstance(ref, dict) else None
    if isinstance(f, str) and f.strip() and "\0" not in f and not Path(os.path.expanduser(f)).is_absolute():
        data = {**data, "reference": {**ref, "file": os.path.abspath(folder / f)}}
    return data


def _drop_none(d):
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_none(v) for v in d]
    return d


def load(spec: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """A preset name (``"thesis-2link"``) or a scenario TOML file, with dotted-path overrides."""
    if str(spec) in PRESETS:
        return preset(str(spec), overrides=overrides)
    path = Path(spec)
    if not path.exists():
        from .errors import did_you_mean

        raise ScenarioError(f"{str(spec)!r} is neither a preset{did_you_mean(str(spec), PRESETS)} "
                            f"(allowed: {', '.join(PRESETS)}) nor an existing file")
    return Scenario.from_toml(path).with_overrides(overrides)


def read_toml(path: str | Path, what: str, error: type[ScenarioError] = ScenarioError) -> dict:
    """The TOML file ``path`` as a dict; an unreadable or invalid file raises ``error``
    with a message that starts with ``what`` (e.g. "sweep file") and the path.

    Only a regular file of at most :data:`MAX_FILE_BYTES` is read (a folder, a device
    such as ``/dev/zero`` or a FIFO is refused without blocking), and its tables and
    arrays may nest at most :data:`MAX_DEPTH` deep.
    """
    raw = read_regular(path, what, MAX_FILE_BYTES, "a TOML file", "; not a scenario, sweep or tune file", error)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{what} {path}: not a UTF-8 text (TOML) file") from None
    try:
        data = parse_toml(text)
    except ValueError as err:
        raise error(f"{what} {path}: {err}") from None
    problem = nesting_problem(data)
    if problem:
        raise error(f"{what} {path}: {problem}")
    return data


def parse_toml(text: str) -> dict:
    """``tomllib.loads`` with its failures as ValueError messages a user can act on: not
    TOML, nested too deeply for the parser, an integer of more digits than Python converts."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"not valid TOML: {err}") from None
    except RecursionError:
        raise ValueError(f"arrays or inline tables nested too deeply for the TOML reader (at most "
                         f"{MAX_DEPTH} levels are allowed)") from None
    except ValueError as err:  # int() refuses more than sys.get_int_max_str_digits() digits
        m = re.search(r"[0-9][0-9_]{%d,}" % (sys.get_int_max_str_digits() - 1), text)
        if m is None:
            raise ValueError(f"not valid TOML: {err}") from None
        line = text.count("\n", 0, m.start()) + 1
        start = text.rfind("\n", 0, m.start()) + 1
        head = text[start:m.start()].strip()
        raise ValueError(f"line {line}: {head[:60]!r} is followed by an integer of {len(m.group())} digits; "
                         f"at most {sys.get_int_max_str_digits()} digits are allowed") from None


def nesting_problem(value: Any, limit: int = MAX_DEPTH) -> str | None:
    """Why ``value`` (dicts and lists) nests too deeply, naming where; None if it does not.

    Walks iteratively: a document nested thousands deep must not exhaust Python's stack.
    """
    stack = [(value, 0, "")]
    while stack:
        node, depth, where = stack.pop()
        if isinstance(node, (dict, list)):
            if depth >= limit:
                shown = where if len(where) <= 60 else where[:57] + "..."
                return (f"tables and arrays nested more than {limit} levels deep (at {shown!r}); "
                        "the scenario, sweep and tune formats need a few")
            items = node.items() if isinstance(node, dict) else enumerate(node)
            for k, v in items:
                stack.append((v, depth + 1, f"{where}.{k}" if where else str(k)))
    return None


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def set_path(data: dict, path: str, value: Any) -> None:
    """Set ``data[a][b][c] = value`` for ``path = "a.b.c"``; unknown sections are an error."""
    keys = path.split(".")
    if not all(keys):
        raise ScenarioError(f"field path {path!r} is not a dotted path such as 'simulation.dt'")
    node = data
    for i, k in enumerate(keys[:-1]):
        nxt = node.get(k) if isinstance(node, dict) else None
        if nxt is None:
            if k in _SECTIONS.get(".".join(keys[:i]), ()):
                nxt = node[k] = {}
            else:
                from .errors import did_you_mean

                names = [n for n, v in node.items() if isinstance(v, dict)] if isinstance(node, dict) else []
                names = list(dict.fromkeys(names + list(_SECTIONS.get(".".join(keys[:i]), ()))))
                raise ScenarioError(f"field path {path!r}: no section {'.'.join(keys[:i + 1])!r}"
                                    f"{did_you_mean(k, names)}"
                                    + (f" (sections here: {', '.join(names)})" if names else ""))
        if not isinstance(nxt, dict):
            raise ScenarioError(f"field path {path!r}: {'.'.join(keys[:i + 1])!r} is a value, not a section")
        node = nxt
    if keys == ["controller", "kind"] and node.get("kind") != value:
        # a new kind starts from that kind's defaults (Scenario.with_controller); a kind
        # that does not exist is left to the schema, which names the allowed ones
        new = (switched_controller(node, value) if isinstance(value, str) and value in ctl.KINDS
               else {"kind": value})
        node.clear()
        node.update(new)
    if keys == ["reference", "kind"] and node.get("kind", "sinusoid") != value and value in Reference.FIELDS:
        for k in [k for k in node if k != "kind" and k not in Reference.FIELDS[value]]:
            del node[k]
    node[keys[-1]] = _plain(value)


def _and(names) -> str:
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def switched_controller(c: dict, kind: str, variant: str | None = None) -> dict:
    """The ``[controller]`` section ``c`` switched to ``kind`` and ``variant``: the rule of
    :meth:`Scenario.with_controller`, on the plain data of a scenario."""
    from .errors import did_you_mean

    law = ctl.KINDS.get(kind) if isinstance(kind, str) else None
    if law is None:
        raise ScenarioError(f"controller {kind!r} does not exist{did_you_mean(str(kind), ctl.KINDS)} "
                            f"(allowed: {', '.join(ctl.KINDS)})")
    if kind == c.get("kind"):
        new = dict(c)  # the same law keeps its gains
    else:
        new = {"kind": kind}
        if c.get("variant") in law.variants:
            new["variant"] = c["variant"]
        if c.get("period") is not None:
            new["period"] = c["period"]
    if variant is not None:
        if not law.variants:
            raise ScenarioError(f"variant applies to {_and(k for k, cls in ctl.KINDS.items() if cls.variants)} "
                                f"only, not to controller {kind!r}")
        if variant not in law.variants:
            raise ScenarioError(f"controller {kind!r}: variant {variant!r} does not exist"
                                f"{did_you_mean(str(variant), law.variants)} (allowed: {', '.join(law.variants)})")
        new["variant"] = variant
    return new


_SECTIONS = {"": ("plant", "actuator", "reference", "controller", "simulation", "sensors"),
             "actuator": ("deadzone", "inverse", *_act.ELEMENTS), "plant": ("payload", "friction")}


# ---- presets ------------------------------------------------------------------------
PRESETS: dict[str, dict] = {
    "thesis-2link": {
        "description": "Planar two-link arm with time-varying deadzone and inverse deadzone, "
                       "path (5.50), 10 s at dt = 1e-4 (thesis chapter 5).",
        "plant": {"kind": "two_link"},
        "controller": {"kind": "mlnn"},
    },
    "thesis-1link": {
        "description": "One-link motor (4.8) with time-varying deadzone and inverse deadzone, "
                       "q_d = 2.5 + 1.2 sin t, 10 s at dt = 1e-4 (thesis chapter 4).",
        "plant": {"kind": "one_link"},
        "controller": {"kind": "adaptive"},
    },
}


#: The joint-space arm presets: a smooth sinusoid about a pose inside the joint limits,
#: PID, a thesis-style deadzone on every joint scaled to that joint's torque range, and the
#: drives' torque limits (saturation at the model's effort limits).
_ARM_PRESETS = {
    "panda-track": {
        "model": "panda", "label": "Franka-Panda-class 7-joint arm",
        # Franka's "ready" pose; ±0.3 rad stays inside every joint's limits
        "pose": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
        "kp": [200.0, 600.0, 400.0, 350.0, 20.0, 20.0, 10.0],
        "kd": [20.0, 60.0, 40.0, 35.0, 2.0, 2.0, 1.0],
        "ki": [100.0, 300.0, 200.0, 175.0, 10.0, 10.0, 5.0],
    },
    "ur5e-track": {
        "model": "ur5e", "label": "UR5e-class 6-joint arm",
        # the usual home pose (upper arm horizontal, forearm up, wrist down)
        "pose": [0.0, -1.571, 1.571, -1.571, -1.571, 0.0],
        "kp": [400.0, 1000.0, 350.0, 20.0, 10.0, 5.0],
        "kd": [40.0, 100.0, 35.0, 2.0, 1.0, 0.5],
        "ki": [200.0, 500.0, 175.0, 10.0, 5.0, 2.5],
    },
}
#: Amplitude [rad] and angular frequency [rad/s] of every joint's path in the arm presets.
ARM_AMPLITUDE = 0.3
ARM_OMEGA = 1.0
#: The torque range [N m] the thesis deadzone widths are taken relative to: joint j's widths
#: and inverse bounds are the thesis values times τ_max,j / THESIS_TORQUE_RANGE.
THESIS_TORQUE_RANGE = 10.0


def scaled_deadzone(effort_limits) -> dict:
    """The thesis deadzone (d⁺ = 0.35 + 0.05 sin 0.5t, d⁻ = −0.14 − 0.04 sin 0.7t, inverse
    bounds d̄⁺ = 0.4, d̄⁻ = −0.18 [N m]) scaled per joint by c_j = τ_max,j / 10 N m, as the
    ``actuator.deadzone`` and ``actuator.inverse`` sections (frequencies and phases unchanged).

    The thesis arm's drives deliver torques of a few N m; 10 N m is taken as its torque
    range, so the mean width d⁺ is 3.5 % and d̄⁺ 4 % of each joint's effort limit.
    """
    c = np.asarray(effort_limits, dtype=float) / THESIS_TORQUE_RANGE

    def s(x):
        return [round(float(x * cj), 9) for cj in c]
    dz = {"kind": "sinusoidal", "d_plus": s(0.35), "d_plus_amplitude": s(0.05), "d_plus_omega": 0.5,
          "d_minus": s(-0.14), "d_minus_amplitude": s(-0.04), "d_minus_omega": 0.7}
    return {"deadzone": dz, "inverse": {"dbar_plus": s(0.4), "dbar_minus": s(-0.18)}}


def _arm_preset(spec: dict) -> dict:
    from .models import load

    limits = load(spec["model"]).effort_limits
    n = len(spec["pose"])
    return {
        "plant": {"kind": "chain", "model": spec["model"]},
        "actuator": {**scaled_deadzone(limits), "chain": ["saturation"]},
        "reference": {"offset": spec["pose"], "amplitude": [ARM_AMPLITUDE] * n, "omega": [ARM_OMEGA] * n},
        "controller": {"kind": "pid", "kp": spec["kp"], "ki": spec["ki"], "kd": spec["kd"]},
    }


for _name, _spec in _ARM_PRESETS.items():
    PRESETS[_name] = {
        "description": f"{_spec['label']} (bundled model {_spec['model']!r}, gravity on), PID per joint, "
                       f"q_d = pose + {ARM_AMPLITUDE} sin t on every joint, thesis-style deadzone on every "
                       "joint scaled to its effort limit (× τ_max / 10 N m), saturation at the effort limits, "
                       "10 s at dt = 1e-4.",
        "controller": {"kind": "pid"},
        "build": _spec,
    }


def presets() -> dict[str, str]:
    """Preset names and their one-line descriptions."""
    return {k: v["description"] for k, v in PRESETS.items()}


def preset(name: str, controller: str | None = None, variant: str | None = None,
           overrides: dict[str, Any] | None = None) -> Scenario:
    """A validated, frozen preset scenario.

    Parameters
    ----------
    name : str
        ``"thesis-2link"``, ``"thesis-1link"``, ``"panda-track"`` or ``"ur5e-track"``
        (see :func:`presets`).  The arm presets scale the thesis deadzone to each joint:
        widths and inverse bounds times c_j = τ_max,j / 10 N m (:func:`scaled_deadzone`).
    controller : str, optional
        Controller kind (see :func:`neuroadapt.controllers.available`); default: the
        preset's (with the preset's gains; another kind starts from its defaults, the
        rule of :meth:`Scenario.with_controller`).
    variant : str, optional
        One of the law's variants (slnn / mlnn: ``"thesis"``, the default, or
        ``"corrected"``).
    overrides : dict, optional
        Dotted field paths to values, e.g. ``{"simulation.dt": 1e-3}``.
    """
    from .errors import did_you_mean

    if name not in PRESETS:
        raise ScenarioError(f"preset {name!r} does not exist{did_you_mean(name, PRESETS)} "
                            f"(allowed: {', '.join(PRESETS)})")
    data = copy.deepcopy(PRESETS[name])
    if "build" in data:
        data = {"description": data["description"], **_arm_preset(data.pop("build"))}
    if controller is not None or variant is not None:  # the preset's own kind keeps its gains
        data["controller"] = switched_controller(data["controller"], controller or data["controller"]["kind"], variant)
    kind = data["controller"]["kind"]
    data["name"] = f"{name}/{kind}" + (f"/{data['controller']['variant']}" if "variant" in data["controller"] else "")
    scenario = Scenario.from_dict(data)
    return scenario.with_overrides(overrides)


def refresh_controllers() -> None:
    """Make the scenario schema accept every registered law (called by
    :func:`neuroadapt.laws.register` for a law registered after this module was imported).

    ``Scenario.controller`` is the discriminated union of the registered laws; it is
    rebuilt in place, so the messages and field paths of a bad ``[controller]`` are the
    same for a registered law as for a shipped one.  No other model embeds the union
    (the study files hold kind names, checked against the live registry).
    """
    ctl.ControllerConfig = ctl.config_union()
    Scenario.model_fields["controller"].annotation = ctl.ControllerConfig
    Scenario.model_rebuild(force=True)
