"""The sections of a scenario: plant, actuator, reference and simulation settings."""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from ..._config import Config
from ..._kernels import actuators as _ka
from ..._kernels import plants as _kp
from ...definitions import actuators as _act
from ...errors import ScenarioError
from .files import MAX_STEPS

PosFloat = Annotated[float, Field(gt=0)]



PerJoint = _act.PerJoint



class Payload(Config):
    """A point mass added to the last link of a chain (:meth:`neuroadapt.definitions.models.Chain.with_payload`)."""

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
    from ...definitions import models

    return models.load(name)



def _model_stamp(name: str) -> tuple:
    """Modification time and size of a model file (a bundled name: ()), so that an edited
    file is read again."""
    path = Path(os.path.expanduser(name))  # Path.expanduser raises on an unknown ~user
    if path.suffix in (".xml", ".urdf") and path.is_file():
        st = path.stat()
        return (st.st_mtime_ns, st.st_size)
    return ()



def _spaced(n: int) -> str:
    """50000000 → "50 000 000"."""
    return f"{n:,}".replace(",", " ")



class Plant(Config):
    """The manipulator.  Two links: (2.9) with the PLANT block's values; one link: (2.7);
    chain: a serial arm read from a model file (``plant.model``, see :mod:`neuroadapt.definitions.models`)."""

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
                               description="Chain: a bundled model (neuroadapt.definitions.models.available()) "
                                           "or the path of a URDF or MJCF file; in a scenario file a relative "
                                           "path is taken from that file's folder.")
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
            from ...definitions.models import available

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
        """The plant object: :class:`~neuroadapt.definitions.models.TwoLinkArm`,
        :class:`~neuroadapt.definitions.models.OneLinkMotor`, or the :class:`~neuroadapt.definitions.models.Chain`
        with this scenario's payload, gravity and friction applied."""
        from ...definitions.models import OneLinkMotor, TwoLinkArm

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
    only if the element is in the chain; see :mod:`neuroadapt.definitions.actuators`.
    A deadzone compensator in the chain (``adaptive_deadzone_inverse``, ``nn_deadzone``)
    replaces the inverse (3.2), which must then be off; its output is the command u.
    """

    deadzone: Deadzone = Field(default_factory=Deadzone)
    inverse: InverseDeadzone = Field(default_factory=InverseDeadzone)
    chain: list[_act.ElementName] = Field(
        [], description="Elements between u and the deadzone, in order: saturation, backlash, "
                        "backlash_inverse, adaptive_backlash_inverse, deadband, delay, smooth_deadzone, and the "
                        "deadzone compensators adaptive_deadzone_inverse, nn_deadzone (these with inverse.enabled = false) "
                        "(default: none).")
    saturation: _act.Saturation = Field(default_factory=_act.Saturation)
    backlash: _act.Backlash = Field(default_factory=_act.Backlash)
    backlash_inverse: _act.BacklashInverse = Field(default_factory=_act.BacklashInverse)
    deadband: _act.Deadband = Field(default_factory=_act.Deadband)
    delay: _act.Delay = Field(default_factory=_act.Delay)
    smooth_deadzone: _act.SmoothDeadzone = Field(default_factory=_act.SmoothDeadzone)
    adaptive_backlash_inverse: _act.AdaptiveBacklashInverse = Field(default_factory=_act.AdaptiveBacklashInverse)
    predictor: _act.Predictor = Field(default_factory=_act.Predictor)
    adaptive_deadzone_inverse: _act.AdaptiveDeadzoneInverse = Field(default_factory=_act.AdaptiveDeadzoneInverse)
    nn_deadzone: _act.NNDeadzone = Field(default_factory=_act.NNDeadzone)

    def check(self, n: int, dt: float, horizon: float, effort_limits=None) -> None:
        """Per-joint lengths of every deadzone and inverse parameter, then the chain
        (:func:`neuroadapt.definitions.actuators.check_chain`)."""
        dz = self.deadzone
        if dz.joints is not None and len(dz.joints) != n:
            raise ValueError(f"actuator.deadzone.joints = {dz.joints} must have {n} entries (one per joint)")
        for f in Deadzone.PER_JOINT:
            _act.per_joint(getattr(dz, f), n, f"actuator.deadzone.{f}")
        for f in ("dbar_plus", "dbar_minus"):
            _act.per_joint(getattr(self.inverse, f), n, f"actuator.inverse.{f}")
        _act.check_chain(self, n, dt, horizon, effort_limits)

    def initial_state(self, n: int, dt: float) -> np.ndarray:
        """The chain's discrete state at t = 0 (see :func:`neuroadapt.definitions.actuators.pack_chain`)."""
        return _act.pack_chain(self, n, dt)[1]

    def pack(self, n: int, horizon: float, dt: float = 1e-4, effort_limits=None,
             period: float | None = None) -> np.ndarray:
        """The actuator array ``ap`` of :mod:`neuroadapt._kernels.actuators` for n joints;
        ``effort_limits``: the saturation's default limits (a chain model's); ``period``:
        a sampled controller's T_s (the compensators adapt at its samples)."""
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
        return np.array(head + prof + _act.pack_chain(self, n, dt, effort_limits, period)[0], dtype=float)



class SineTerm(Config):
    amplitude: list[float] = Field(description="Amplitude per joint [rad].")
    omega: list[float] = Field(description="Angular frequency per joint [rad/s].")
    phase: list[float] | None = Field(None, description="Phase per joint [rad] (default 0).")



class Reference(Config):
    """Desired path q_d(t) per joint, with its first two derivatives, of one of four kinds.

    ``sinusoid``: q_d = offset + amplitude sin(ω t + φ) (+ harmonics); the default is the
    thesis path (5.50), q_d = 2.5 + 1.2 sin t on every joint.  ``constant``: q_d = offset.
    ``quintic``: point to point through ``waypoints`` at ``times``, at rest at each (the
    rest-to-rest quintic between two waypoints, :func:`neuroadapt.definitions.references.quintic`),
    holding the first waypoint before its time and the last after its time.  ``recorded``:
    the samples of a CSV or Parquet ``file`` (a column ``t`` [s], one column per joint)
    through a C² cubic spline, q̇_d and q̈_d its derivatives
    (:func:`neuroadapt.definitions.references.spline`); the data must cover [0, simulation.horizon].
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
                from ...definitions.references import quintic

                if not np.isfinite(quintic(t, w).c).all():
                    raise ValueError(f"reference.waypoints and reference.times = {t} give a path that is not a "
                                     "finite number (waypoints too far apart for float or times too close together)")
        if self.kind == "recorded":
            if not self.file.strip():
                raise ValueError(f"reference.file = {self.file!r} is empty; give a CSV or Parquet file")
            if self.columns is not None:
                from ...definitions.references import TIME_COLUMN

                for c in self.columns:
                    if not c.strip() or c.strip() == TIME_COLUMN or self.columns.count(c) > 1:
                        raise ValueError(f"reference.columns = {self.columns}: {c!r} cannot name a joint "
                                         f"column (names must be distinct, not empty and not {TIME_COLUMN!r})")
        return self

    def recorded(self, n: int):
        """``(t, q, rp)`` of a recorded reference (:func:`neuroadapt.definitions.references.recorded`)."""
        from ...definitions.references import recorded

        cols = None if self.columns is None else [c.strip() for c in self.columns]
        return recorded(self.file, cols, n)

    def pack(self, n: int) -> np.ndarray:
        from ...definitions import references as _ref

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



#: Default recording interval of runs longer than :data:`RECORD_ALL_UP_TO` [s].
RECORD_DT_DEFAULT = 1e-3
#: Runs up to this horizon record every step by default [s].
RECORD_ALL_UP_TO = 1.0


def default_record_every(horizon: float, dt: float) -> int:
    r"""Steps between recorded samples when neither ``simulation.record_dt`` nor
    ``simulation.stride`` is set: every step for horizons up to :data:`RECORD_ALL_UP_TO`
    (1 s), else the whole number of steps nearest to :data:`RECORD_DT_DEFAULT` (1 ms),
    at least one:

    .. math:: m = \max\bigl(1, \operatorname{round}(10^{-3}\,\mathrm{s} / dt)\bigr).

    1 ms is the recording ``reproduce thesis`` draws its figures from, and thousands of
    samples per period of the thesis cases' signals (the path and the deadzone widths move
    at ≤ 1 rad/s, periods ≥ 6 s); a 10 s thesis
    MLNN run then records 10 001 samples (13 MB) instead of 100 001 (130 MB).  See
    docs/conventions.md §6.
    """
    if horizon <= RECORD_ALL_UP_TO:
        return 1
    return max(1, round(RECORD_DT_DEFAULT / dt))
#: The step of a scenario that gives neither simulation.dt nor simulation.tolerance [s].
DEFAULT_DT = 1e-4



#: Smallest simulation.tolerance accepted [rad]: the pilot runs' differences must stay far
#: above the rounding of the states (about 1e-15 relative).
MIN_TOLERANCE = 1e-10



class Simulation(Config):
    """Horizon, integrator, initial conditions, recording and seed."""

    horizon: PosFloat = Field(10.0, description="Final time T [s].")
    dt: PosFloat | None = Field(None, description="Integration step [s] (RK4); default 1e-4, the thesis's sampling "
                                              "time, unless simulation.tolerance is given (give at most one).",
                              json_schema_extra={"unset_means": DEFAULT_DT})
    tolerance: PosFloat | None = Field(
        None, description="Largest trajectory error max_t |q(t) − q_exact(t)| [rad] instead of a step: RK4 at the "
                          "largest step found to meet it (neuroadapt.simulation.accuracy); not with simulation.dt.")
    method: Literal["rk4", "switch", "solve_ivp"] = Field(
        "rk4", description="rk4 (compiled, fixed step), switch (compiled RK4 that locates the inverse deadzone's "
                           "switch at τ = 0 and slides on it: its order survives the switch) or solve_ivp "
                           "(scipy, check).")
    ivp_method: Literal["RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"] = Field(
        "DOP853", description="solve_ivp method.")
    rtol: PosFloat = Field(1e-8, description="solve_ivp relative tolerance.")
    atol: PosFloat = Field(1e-10, description="solve_ivp absolute tolerance.")
    max_step: PosFloat | None = Field(None, description="solve_ivp largest step [s] (default: no limit).")
    record_dt: PosFloat | None = Field(
        None, description="Recording interval [s], a whole number of steps dt (default: 1 ms for runs longer "
                          "than 1 s, else every step); the metrics use every step.")
    stride: Annotated[int, Field(ge=1, le=MAX_STEPS)] | None = Field(
        None, description="record_dt in steps (record every stride-th step, at most 50 000 000); set one of the two.")
    q0: list[float] | None = Field(None, description="Initial joint angles [rad] (default q_d(0)).")
    qd0: list[float] | None = Field(None, description="Initial joint velocities [rad/s] (default 0).")
    seed: Annotated[int, Field(ge=0)] = Field(0, description="Seed of the random initial weights.")
    divergence_bound: PosFloat = Field(1e6, description="A state entry beyond this magnitude is divergence.")

    @model_validator(mode="after")
    def _grid(self):
        if self.record_dt is not None and self.stride is not None:
            raise ValueError(f"simulation.record_dt = {self.record_dt:g} s and simulation.stride = {self.stride} "
                             "are both set; set one of them (stride is record_dt in steps of simulation.dt)")
        if self.tolerance is not None:
            if self.dt is not None:
                raise ValueError(f"give simulation.dt = {self.dt:g} or simulation.tolerance = {self.tolerance:g}, "
                                 "not both (a tolerance chooses the step)")
            if self.method != "rk4":
                use = "simulation.dt" if self.method == "switch" else "simulation.rtol / simulation.atol"
                raise ValueError(f"simulation.tolerance = {self.tolerance:g} chooses the RK4 step; with "
                                 f"simulation.method = {self.method!r} use {use}")
            if self.tolerance < MIN_TOLERANCE:
                raise ValueError(f"simulation.tolerance = {self.tolerance:g} rad is below {MIN_TOLERANCE:g} rad, "
                                 "what differences of floating-point runs can resolve")
            return self
        if self.dt is None:  # the default step, set after validation so that it does not count as given
            object.__setattr__(self, "dt", DEFAULT_DT)
        if self.dt > self.horizon:
            raise ValueError(f"dt = {self.dt:g} must not exceed horizon = {self.horizon:g}")
        steps = self.horizon / self.dt  # inf if it overflows (dt = 5e-324)
        if not steps <= MAX_STEPS:
            raise ValueError(f"horizon / dt = {self.horizon:g} / {self.dt:g} = {steps:.4g} steps; at most "
                             f"{_spaced(MAX_STEPS)} are allowed")
        n = round(steps)
        if abs(n * self.dt - self.horizon) > 1e-9 * self.horizon:
            raise ValueError(f"horizon = {self.horizon:g} must be a whole number of steps dt = {self.dt:g}")
        if self.record_dt is not None:
            every = self.record_dt / self.dt
            m = round(every) if every <= MAX_STEPS else 0
            if m < 1 or abs(m * self.dt - self.record_dt) > 1e-9 * self.record_dt:
                lo = max(1, min(math.floor(every), MAX_STEPS))
                near = " or ".join(f"{k * self.dt:g} s ({k} step{'s' if k > 1 else ''})"
                                   for k in dict.fromkeys((lo, min(lo + 1, MAX_STEPS))))
                raise ValueError(f"simulation.record_dt = {self.record_dt:g} s must be a whole number (>= 1, at most "
                                 f"{_spaced(MAX_STEPS)}) of steps simulation.dt = {self.dt:g} s (allowed: e.g. "
                                 f"{near})")
        return self

    @property
    def n_steps(self) -> int:
        if self.dt is None:
            raise ScenarioError("simulation.tolerance: the step is chosen when the run starts "
                                "(neuroadapt.simulation.accuracy.choose_step), there is no step count before")
        return round(self.horizon / self.dt)

    @property
    def record_every(self) -> int:
        r"""Steps between recorded samples: ``stride``, else ``record_dt / dt``, else the
        default :func:`default_record_every` (a :data:`RECORD_DT_DEFAULT` interval for runs
        longer than :data:`RECORD_ALL_UP_TO` seconds, every step for shorter ones)."""
        if self.stride is not None:
            return self.stride
        if self.record_dt is not None:
            return round(self.record_dt / self.dt)
        return default_record_every(self.horizon, self.dt)
