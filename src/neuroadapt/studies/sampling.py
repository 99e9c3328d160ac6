"""Random and grid variations of scenario fields, for Monte Carlo sweeps and robust tuning.

A *parameter* names a scenario field by its dotted path and a distribution::

    {"path": "actuator.deadzone.d_plus", "kind": "uniform", "low": 0.3, "high": 0.4}
    {"path": "plant.p1", "kind": "normal", "mean": 1.0, "std": 0.1, "mode": "scale"}

Distributions: ``uniform`` (low, high), ``normal`` (mean, std), ``loguniform``
(0 < low <= high), ``integers`` (low..high, both included; e.g. the seed of a random
deadzone profile), ``choice`` (values, equally likely) and ``grid`` (values, enumerated).

``mode = "scale"`` multiplies the base scenario's value (e.g. payload: p1..p3 × s);
``mode = "absolute"`` (default) sets it.  Vector fields (e.g. ``simulation.q0``) take the
same draw on every entry unless ``per_entry = true``.

Sample ``i`` draws from its own generator, seeded by ``SeedSequence([seed, i])``:
any sample can be redrawn alone, and the draws do not depend on how samples are
chunked or scheduled.  Grid parameters enumerate their values in mixed radix over the
sample index (the first grid parameter varies slowest).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import numpy as np
from pydantic import Field, field_validator, model_validator

from .._config import Config
from ..errors import ScenarioError
from ..simulation.scenario.schema import Scenario


class _Param(Config):
    path: str = Field(description="Dotted scenario field path, e.g. actuator.deadzone.d_plus.")
    mode: Literal["absolute", "scale"] = Field("absolute", description="Set the value, or scale the base value.")
    per_entry: bool = Field(False, description="For vector fields: an independent draw per entry.")


class Uniform(_Param):
    kind: Literal["uniform"] = "uniform"
    low: float
    high: float

    @field_validator("low", "high")
    @classmethod
    def _no_negative_zero(cls, v: float) -> float:
        return v + 0.0  # −0.0 → 0.0: numpy's uniform(0.0, −0.0) refuses "high − low < 0"

    @model_validator(mode="after")
    def _check(self):
        if not self.low <= self.high:
            raise ValueError(f"uniform needs low <= high, got low = {self.low}, high = {self.high}")
        if not np.isfinite(self.high - self.low):  # the draw is low + (high − low)·u
            raise ValueError(f"uniform over [{self.low:g}, {self.high:g}]: the width high - low is beyond "
                             f"the largest float ({np.finfo(float).max:.4g}); narrow the range")
        return self

    def draw(self, rng, size):
        return rng.uniform(self.low, self.high, size)


class Normal(_Param):
    kind: Literal["normal"] = "normal"
    mean: float
    std: float = Field(ge=0)

    def draw(self, rng, size):
        return rng.normal(self.mean, self.std, size)


class LogUniform(_Param):
    kind: Literal["loguniform"] = "loguniform"
    low: float = Field(gt=0)
    high: float = Field(gt=0)

    @model_validator(mode="after")
    def _check(self):
        if not self.low <= self.high:
            raise ValueError(f"loguniform needs 0 < low <= high, got low = {self.low}, high = {self.high}")
        return self

    def draw(self, rng, size):
        return np.exp(rng.uniform(np.log(self.low), np.log(self.high), size))


_INT64 = np.iinfo(np.int64)


class Integers(_Param):
    kind: Literal["integers"] = "integers"
    low: int = Field(ge=_INT64.min, le=_INT64.max, description="Smallest value (included), a 64-bit integer.")
    high: int = Field(ge=_INT64.min, le=_INT64.max, description="Largest value (included), a 64-bit integer.")

    @model_validator(mode="after")
    def _check(self):
        if not self.low <= self.high:
            raise ValueError(f"integers needs low <= high, got low = {self.low}, high = {self.high}")
        if self.high - self.low > _INT64.max:
            raise ValueError(f"integers over [{self.low}, {self.high}]: high - low must fit a 64-bit "
                             f"integer (at most {_INT64.max})")
        return self

    def draw(self, rng, size):
        return rng.integers(self.low, self.high, size, endpoint=True)


class Choice(_Param):
    kind: Literal["choice"] = "choice"
    values: list[Any] = Field(min_length=1)

    def draw(self, rng, size):
        idx = rng.integers(0, len(self.values), size)
        return np.array(self.values, dtype=object)[idx]


class Grid(_Param):
    kind: Literal["grid"] = "grid"
    values: list[Any] = Field(min_length=1)


Param = Annotated[Union[Uniform, Normal, LogUniform, Integers, Choice, Grid], Field(discriminator="kind")]


def _get(data: dict, path: str):
    node: Any = data
    for k in path.split("."):
        if not isinstance(node, dict) or k not in node:
            return None
        node = node[k]
    return node


def _field_info(base: Scenario, path: str):
    """The pydantic field at ``path`` (scenario names, e.g. ``plant.model``), or None.

    The walk follows the base scenario's values (so ``controller.*`` is the base's own
    controller kind) and, where a section is unset (``plant.payload``), its type."""
    model: Any = base
    info = None
    for k in path.split("."):
        cls = model if isinstance(model, type) else type(model)
        fields = getattr(cls, "model_fields", None)
        if not fields:
            return None
        names = {(f.alias or name): name for name, f in fields.items()}
        if k not in names:
            return None
        info = fields[names[k]]
        value = getattr(model, names[k]) if not isinstance(model, type) else None
        if value is None:
            value = next((a for a in (info.annotation, *get_args(info.annotation))
                          if isinstance(a, type) and hasattr(a, "model_fields")), None)
        model = value
    return info


def _field_exists(base: Scenario, path: str) -> bool:
    """Whether ``path`` names a field of the base scenario's schema."""
    return _field_info(base, path) is not None


def field_paths(base: Scenario) -> list[str]:
    """Every dotted field path of the base scenario's schema (sections' fields, not the
    sections themselves)."""
    out = []

    def walk(model, prefix):
        for name in type(model).model_fields:
            v = getattr(model, name)
            if hasattr(type(v), "model_fields"):
                walk(v, f"{prefix}{name}.")
            else:
                out.append(prefix + name)
    walk(base, "")
    return out


def _is_list_field(base: Scenario, path: str) -> bool:
    """Whether the schema types the field at ``path`` as a list (e.g. simulation.q0)."""
    ann = _field_info(base, path).annotation
    return any(get_origin(a) is list for a in (ann, *get_args(ann)))


def _vector_len(base: Scenario, path: str, current: Any) -> int | None:
    """Entries of a vector field: those of its base value, or one per joint if unset."""
    if isinstance(current, list):
        return len(current)
    if current is None and _is_list_field(base, path):
        return base.plant.n
    return None


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_numeric(v: Any) -> bool:
    """A number or a non-empty list of numbers (what ``mode = "scale"`` can multiply)."""
    return _is_number(v) or (isinstance(v, list) and bool(v) and all(_is_number(x) for x in v))


def check(base: Scenario, params: list[Param]) -> None:
    """Reject unknown or repeated field paths, and scaling of fields without a numeric
    base value or by values that are not numbers."""
    data = base.to_dict()
    seen: set[str] = set()
    for p in params:
        if p.path in seen:
            raise ScenarioError(f"parameter path {p.path!r} is given twice; give each field one distribution")
        seen.add(p.path)
        if not _field_exists(base, p.path):
            from ..errors import did_you_mean

            raise ScenarioError(f"parameter path {p.path!r} is not a field of the scenario"
                                f"{did_you_mean(p.path, field_paths(base))} "
                                f"(e.g. actuator.deadzone.d_plus, plant.p1, simulation.q0)")
        if p.mode != "scale":
            continue
        current = _get(data, p.path)
        if current is None:
            raise ScenarioError(f"parameter {p.path!r}: mode 'scale' needs a base value, and the base "
                                "scenario leaves this field at its default (None); use mode 'absolute'")
        if not _is_numeric(current):
            shown = repr(current) if len(repr(current)) <= 60 else repr(current)[:57] + "..."
            raise ScenarioError(f"parameter {p.path!r}: mode 'scale' multiplies the base value, which is "
                                f"{shown}, not a number or a list of numbers; use mode 'absolute'")
        for v in getattr(p, "values", ()):
            n = len(current) if isinstance(current, list) else None
            if not (_is_number(v) or (n is not None and isinstance(v, list) and len(v) == n and _is_numeric(v))):
                raise ScenarioError(f"parameter {p.path!r}: mode 'scale' multiplies by each of values, and "
                                    f"{v!r} is not a number" + (f" or a list of {n} numbers" if n else ""))


def n_grid(params: list[Param]) -> int:
    """Number of grid points (product of grid sizes; 1 without grid parameters)."""
    return math.prod(len(p.values) for p in params if isinstance(p, Grid))


def extremes(p: Param, limit: int = 32) -> list[Any]:
    """The ends of the support of ``p``: ``[low, high]`` of uniform, loguniform and
    integers; the values of choice and grid (the first ``limit``); none of normal, whose
    support is unbounded.  :func:`neuroadapt.studies.sweep.plan` checks these up front."""
    if isinstance(p, (Uniform, LogUniform, Integers)):
        return [p.low] if p.low == p.high else [p.low, p.high]
    if isinstance(p, (Choice, Grid)):
        return list(p.values[:limit])
    return []


def overrides(base: Scenario, params: list[Param], seed: int, index: int,
              fixed: dict[str, Any] | None = None) -> dict[str, Any]:
    """The field overrides of sample ``index`` (a pure function of seed and index).

    ``fixed`` maps parameter paths to draws used instead of the random ones (transformed
    the same way: scaled, repeated over a vector); the other parameters keep their draws
    of sample ``index``.
    """
    fixed = fixed or {}
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    data = base.to_dict()
    sizes = [len(p.values) for p in params if isinstance(p, Grid)]
    # mixed radix, first grid parameter slowest; the grid repeats every n_grid samples
    combo = _digits(index % n_grid(params), sizes)
    out: dict[str, Any] = {}
    gi = 0
    for p in params:
        current = _get(data, p.path)
        n_vec = _vector_len(base, p.path, current)
        is_vec = n_vec is not None
        size = n_vec if (is_vec and p.per_entry) else None
        if isinstance(p, Grid):
            v: Any = p.values[int(combo[gi])]
            gi += 1
        else:
            v = p.draw(rng, size)
        if p.path in fixed:
            v = fixed[p.path]
        v = v.tolist() if isinstance(v, np.ndarray) else (v.item() if isinstance(v, np.generic) else v)
        if p.mode == "scale":
            if is_vec:
                vs = v if isinstance(v, list) else [v] * len(current)
                v = [c * s for c, s in zip(current, vs)]
            else:
                v = current * v
        elif is_vec and not isinstance(v, list):
            v = [v] * n_vec
        out[p.path] = v
    return out


def _digits(k: int, sizes: list[int]) -> list[int]:
    """``k`` in mixed radix ``sizes``, the last digit fastest (numpy's ``unravel_index``
    in C order, on Python integers: no int64 overflow for a large grid)."""
    out = []
    for size in reversed(sizes):
        k, d = divmod(k, size)
        out.append(d)
    return out[::-1]


def sample(base: Scenario, params: list[Param], seed: int, index: int) -> Scenario:
    """Scenario of sample ``index``."""
    return base.with_overrides(overrides(base, params, seed, index))
