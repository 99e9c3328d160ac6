"""The scenario: one validated, frozen document of every section (:class:`Scenario`)."""

from __future__ import annotations

import math
import os
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
from pydantic import Field, ValidationError, model_validator

from ..._config import Config
from ...definitions import actuators as _act
from ...definitions import controllers as ctl
from ...definitions import sensors as _sens
from ...errors import ScenarioError
from .files import _SECTIONS, MAX_SEGMENTS, MAX_STEPS, _drop_none, _plain, nesting_problem, read_toml
from .sections import Actuator, Plant, Reference, Simulation, _spaced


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
        if dt is None:  # simulation.tolerance: every step is a whole fraction G / m of the common grid
            grid = step_grid(self)
            if not horizon / grid <= MAX_STEPS:
                raise ValueError(f"simulation.tolerance: the step must divide simulation.horizon = {horizon:g} s"
                                 + (f", controller.period = {self.controller.period:g} s" if self.controller.period else "")
                                 + (" and actuator.delay.delay" if "delay" in self.actuator.chain else "")
                                 + f"; their common grid {float(grid):.4g} s needs more than {_spaced(MAX_STEPS)} steps")
            dt = float(grid)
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
        _act.check_predictor(self.actuator, self.plant.n, dt, horizon, period, self.simulation.method)
        stateful = [c for c in self.actuator.chain if c in _act.STATEFUL]
        if self.simulation.method == "switch":
            self._switch_served()
        if self.simulation.method != "rk4" and (stateful or period is not None):
            what = f"actuator.chain elements {stateful}" if stateful else "controller.period"
            raise ValueError(f"{what} need simulation.method = 'rk4' (discrete states stepped on the "
                             f"fixed grid), not {self.simulation.method!r}")
        return self

    def _switch_served(self) -> None:
        """Refuse what ``simulation.method = "switch"`` cannot serve: it locates the switch of the
        inverse deadzone (3.2) of a continuous law, so the actuator must be the deadzone (constant
        or sinusoidal widths) and its inverse alone (docs/conventions.md §6)."""
        allowed = "simulation.method = 'switch' serves "
        if self.controller.kind == "python":
            raise ValueError(f"controller.kind = 'python': {allowed}the compiled laws only (a law written in "
                             "Python runs in its own sample loop); use simulation.method = 'rk4'")
        if self.actuator.chain:
            raise ValueError(f"actuator.chain = {list(self.actuator.chain)}: {allowed}the deadzone and its inverse "
                             "only (an empty chain: each further element is a switch or a discrete state of its "
                             "own); use simulation.method = 'rk4'")
        if self.actuator.deadzone.kind == "random":
            raise ValueError(f"actuator.deadzone.kind = 'random': {allowed}the deadzone kinds 'none', 'constant' "
                             "and 'sinusoidal' (random widths jump in time); use simulation.method = 'rk4'")
        if self.controller.period is not None:
            raise ValueError(f"controller.period = {self.controller.period:g} s: {allowed}continuous controllers "
                             "only (a sampled controller holds its torque between samples); use "
                             "simulation.method = 'rk4'")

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
        from ..._kernels import references as _kr

        n = self.plant.n
        d = self.model_dump(mode="json", by_alias=True)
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
        the thesis's one-link gains, :attr:`neuroadapt.definitions.laws.Law.one_link_defaults`),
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
        """A new scenario with fields replaced by dotted path: ``{"simulation.dt": 1e-3}``.

        Overrides of ``simulation`` fields only rebuild that section (from its plain data,
        as every override does) and validate the scenario with the other sections as they
        are: they are frozen and their own data are unchanged, and the scenario's checks
        across sections all run again.  The same scenario as through the plain data, in a
        tenth of the time (a tolerance's pilot runs and sweeps over the step take this path).
        """
        if not overrides:
            return self
        if all(p.startswith("simulation.") and p.count(".") == 1 for p in overrides):
            sim = {"simulation": self.simulation.model_dump(mode="json", exclude_none=True, by_alias=True)}
            for path, value in overrides.items():
                set_path(sim, path, value)
            data = {k: getattr(self, k) for k in type(self).model_fields}
            data["simulation"] = sim["simulation"]
            try:
                return Scenario.model_validate(data)
            except ValidationError as err:
                raise ScenarioError.from_validation(err, model=Scenario) from None
        data = self.to_dict()
        for path, value in overrides.items():
            set_path(data, path, value)
        return Scenario.from_dict(data)



def step_grid(s: Scenario) -> Fraction:
    r"""The common grid G [s] of the steps a tolerance may choose: every step is dt = G / m.

    The step must divide the horizon T, the controller period :math:`T_s`, every
    actuator delay :math:`\tau_d` and ``simulation.record_dt`` (the sampled controller,
    the delay line and the recording run on whole steps).  Each is read as a fraction (``Fraction.limit_denominator(10**9)``: 0.001 is
    1/1000), and G is their greatest common divisor: T = 10, :math:`T_s` = 0.001 give
    G = 0.001.
    """
    def frac(x: float) -> Fraction:
        return Fraction(x).limit_denominator(10**9)

    values = [s.simulation.horizon]
    if s.controller.period is not None:
        values.append(s.controller.period)
    if s.simulation.record_dt is not None:
        values.append(s.simulation.record_dt)
    if "delay" in s.actuator.chain:
        (delays,) = _act.element_values(s.actuator, "delay", s.plant.n, s.plant.effort_limits)
        values += [float(d) for d in delays if d > 0]
    fracs = [frac(v) for v in values]
    num = math.gcd(*(f.numerator * (math.lcm(*(g.denominator for g in fracs)) // f.denominator) for f in fracs))
    return Fraction(num, math.lcm(*(g.denominator for g in fracs)))



def _files_from(data: dict, folder: Path) -> dict:
    """``data`` with its relative file paths taken from ``folder`` (the scenario file's)
    and made absolute: ``reference.file``, and ``plant.model`` when it is not a bundled
    model's name.  Every copy of the scenario (``with_overrides``, a sweep's workers, the
    ``scenario.toml`` beside results) then reads the same file."""
    for section, key in (("reference", "file"), ("plant", "model")):
        sec = data.get(section)
        f = sec.get(key) if isinstance(sec, dict) else None
        if not (isinstance(f, str) and f.strip() and "\0" not in f) or Path(os.path.expanduser(f)).is_absolute():
            continue
        if key == "model" and _is_bundled(f):
            continue
        data = {**data, section: {**sec, key: os.path.abspath(folder / f)}}
    return data


def _is_bundled(name: str) -> bool:
    from ...definitions import models

    return name in models.available()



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
                from ...errors import did_you_mean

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
    if keys[:1] == ["simulation"] and keys[-1] in _RECORDING:
        node.pop(_RECORDING[keys[-1]], None)  # one recording interval: the one just set
    if keys[:1] == ["simulation"] and keys[1:] in (["dt"], ["tolerance"]):
        node.pop("tolerance" if keys[1] == "dt" else "dt", None)  # one of them sets the step
    node[keys[-1]] = _plain(value)


#: simulation.record_dt and simulation.stride set the same thing (in seconds, in steps).
_RECORDING = {"record_dt": "stride", "stride": "record_dt"}



def _and(names) -> str:
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]



def switched_controller(c: dict, kind: str, variant: str | None = None) -> dict:
    """The ``[controller]`` section ``c`` switched to ``kind`` and ``variant``: the rule of
    :meth:`Scenario.with_controller`, on the plain data of a scenario."""
    from ...errors import did_you_mean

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



def refresh_controllers() -> None:
    """Make the scenario schema accept every registered law (called by
    :func:`neuroadapt.definitions.laws.register` for a law registered after this module was imported).

    ``Scenario.controller`` is the discriminated union of the registered laws; it is
    rebuilt in place, so the messages and field paths of a bad ``[controller]`` are the
    same for a registered law as for a shipped one.  No other model embeds the union
    (the study files hold kind names, checked against the live registry).
    """
    ctl.ControllerConfig = ctl.config_union()
    Scenario.model_fields["controller"].annotation = ctl.ControllerConfig
    Scenario.model_rebuild(force=True)
