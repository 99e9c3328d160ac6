"""Errors raised at the boundary: bad input and numerical divergence."""

from __future__ import annotations

import difflib
import re
import types
import typing

import numpy as np


def did_you_mean(word: str, choices, n: int = 1) -> str:
    """``"; did you mean 'simulation'?"`` for the closest of ``choices`` to ``word``
    (:func:`difflib.get_close_matches`, case-insensitive), or ``""`` if none is close."""
    choices = [str(c) for c in choices]
    lower = {c.lower(): c for c in choices}
    hits = difflib.get_close_matches(str(word).lower(), list(lower), n=n, cutoff=0.6)
    if not hits:
        return ""
    return "; did you mean " + " or ".join(repr(lower[h]) for h in hits) + "?"


def _unwrap(t):
    """The type inside Annotated[...] and Optional[...]."""
    while True:
        origin = typing.get_origin(t)
        if origin is typing.Annotated:
            t = typing.get_args(t)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(t) if a is not type(None)]
            if len(args) != 1:
                return t
            t = args[0]
        else:
            return t


def _is_model(t) -> bool:
    return isinstance(t, type) and hasattr(t, "model_fields")


def _members(t) -> dict[str, type]:
    """A discriminated union of models: tag value → model (empty for anything else)."""
    if typing.get_origin(t) not in (typing.Union, types.UnionType):
        return {}
    out = {}
    for a in typing.get_args(t):
        if _is_model(a) and "kind" in a.model_fields:
            out[str(a.model_fields["kind"].default)] = a
    return out


def _walk(model, loc) -> tuple[list[str], type | None, str | None]:
    """Follow a pydantic error location through the schema.

    Returns the user's field path (without the tags pydantic puts in for a tagged
    union), the model that holds the last key (for the allowed names) and the tag.
    """
    path: list[str] = []
    t, parent, tag = model, None, None
    for part in loc:
        t = _unwrap(t) if t is not None else None
        members = _members(t) if t is not None else {}
        if members and str(part) in members:
            t, tag = members[str(part)], str(part)
            continue
        path.append(str(part))
        if t is not None and typing.get_origin(t) is list and isinstance(part, int):
            (t,) = typing.get_args(t) or (None,)
        elif _is_model(t):
            parent = t
            f = t.model_fields.get(str(part))
            t = f.annotation if f is not None else None
        else:
            t, parent = None, None
    return path, parent, tag


def _bound(ctx: dict, key: str) -> str:
    v = ctx.get(key)
    return f"{v:g}" if isinstance(v, float) else str(v)


#: pydantic error type → a plain sentence (``{…}`` from the error's context).
_PLAIN = {
    "missing": "is required",
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be <= {le}",
    "finite_number": "must be a finite number (not nan or inf)",
    "bool_type": "must be true or false",
    "bool_parsing": "must be true or false",
    "int_type": "must be a whole number",
    "int_parsing": "must be a whole number",
    "int_from_float": "must be a whole number",
    "float_type": "must be a number",
    "float_parsing": "must be a number",
    "string_type": "must be text (a quoted string)",
    "list_type": "must be a list, e.g. [1.0, 2.0]",
    "dict_type": "must be a section (a TOML table), not a single value",
    "model_type": "must be a section (a TOML table), not a single value",
    "model_attributes_type": "must be a section (a TOML table), not a single value",
    "too_short": "must have at least {min_length} entries",
    "too_long": "must have at most {max_length} entries",
}


def _plain(e: dict, where: str, parent, tag: str | None) -> tuple[str, bool]:
    """A validation error as a plain sentence, and whether it already names its value."""
    kind, ctx, value = e["type"], e.get("ctx") or {}, e.get("input")
    key = where.rsplit(".", 1)[-1]
    if kind == "extra_forbidden":
        names = list(parent.model_fields) if parent is not None else []
        what = "section" if isinstance(value, dict) else "field"
        owner = f" of controller kind {tag!r}" if tag else ""
        return (f"unknown {what}{owner}{did_you_mean(key, names)}"
                + (f"; allowed: {', '.join(names)}" if names else ""), True)
    if kind == "union_tag_invalid":
        tags = re.findall(r"'([^']*)'", str(ctx.get("expected_tags", "")))
        return (f"{ctx.get('tag')!r} does not exist{did_you_mean(str(ctx.get('tag')), tags)}; "
                f"allowed: {', '.join(tags)}", True)
    if kind == "union_tag_not_found":
        return f"needs a {ctx.get('discriminator', 'kind')!s} key", True
    if kind == "literal_error":
        allowed = re.findall(r"'([^']*)'", str(ctx.get("expected", "")))
        return (f"{value!r} is not allowed{did_you_mean(str(value), allowed)}; "
                f"allowed: {', '.join(allowed)}", True)
    if kind in _PLAIN:
        return _PLAIN[kind].format(**{k: _bound(ctx, k) for k in ctx}), False
    msg = re.sub(r"^(Value|Assertion) error, ", "", e["msg"])
    msg = re.sub(r"^Input should be ", "must be ", msg)
    return msg, kind == "value_error"


class ScenarioError(ValueError):
    """A scenario (or a field of it) is invalid.  The message names the field, the
    value given and what is allowed."""

    def __init__(self, message: str, problems: list[dict] | None = None):
        super().__init__(message)
        self.problems = problems or []

    @classmethod
    def from_validation(cls, err, prefix: str = "", model=None, what: str = "scenario") -> "ScenarioError":
        """Each error of a pydantic ``ValidationError`` as ``field 'a.b': <plain message>
        (got value); did you mean …; allowed: …``.

        Parameters
        ----------
        err : pydantic.ValidationError
        prefix : str
            Put before every field path (e.g. ``"base."``).
        model : type, optional
            The validated model, to name the allowed fields of an unknown key and to drop
            the tag of a tagged union (``controller.mlnn.L`` → ``controller.L``).
        what : str
            The thing validated, for the first line ("invalid scenario:").
        """
        problems = []
        lines = []
        for e in err.errors(include_url=False):
            path, parent, tag = _walk(model, e["loc"]) if model is not None else (
                [str(p) for p in e["loc"]], None, None)
            loc = prefix + ".".join(path) if path else prefix.rstrip(".")
            value = e.get("input")
            # the number-type check of _config.Config runs on the section and names its field
            m = re.match(r"Value error, field '([^']+)' (.*)$", e["msg"], re.S)
            if m:
                loc = f"{loc}.{m.group(1)}" if loc else m.group(1)
                msg, named = m.group(2), True
            else:
                msg, named = _plain(e, loc, parent, tag)
                if e["type"] == "union_tag_invalid":
                    loc = f"{loc}.{str((e.get('ctx') or {}).get('discriminator', 'kind')).strip(chr(39))}".lstrip(".")
            shown = repr(value)
            if len(shown) > 80:
                shown = shown[:77] + "..."
            # a cross-field rule (a model validator) gets the whole section as input: its
            # message names the fields and values itself
            whole = named or isinstance(value, dict) or e["type"] == "missing"
            text = msg + ("" if whole else f" (got {shown})")
            if not loc:  # a rule on the whole scenario: the message names its fields
                first = re.match(r"([A-Za-z_]\w*(?:\.\w+)+)", msg)
                problems.append({"field": first.group(1) if first else "", "value": shown, "message": msg})
                lines.append(text)
                continue
            problems.append({"field": loc, "value": shown, "message": msg})
            owner = f" (controller kind {tag!r})" if tag and e["type"] != "extra_forbidden" else ""
            lines.append(f"field '{loc}'{owner}: {text}")
        return cls(f"invalid {what}:\n  " + "\n  ".join(lines), problems)


class UserCodeError(ScenarioError):
    """The user's own code (``controller.kind = "python"``) failed: it raised an exception
    or returned something that is not a torque.  The message names the callable and the
    time; ``user_traceback`` is the traceback of the user's exception (their frames only,
    shown by the command line), or None for a bad return."""

    def __init__(self, message: str, user_traceback: str | None = None):
        super().__init__(message)
        self.user_traceback = user_traceback


class SimulationDiverged(RuntimeError):
    """The closed loop left the finite / bounded region.  Carries the time and state."""

    def __init__(self, t: float, state: dict[str, np.ndarray], bound: float):
        self.t = float(t)
        self.state = state
        self.bound = bound
        worst = []
        for name, v in state.items():
            v = np.asarray(v, dtype=float).reshape(-1)
            bad = ~(np.abs(v) <= bound)
            if bad.any():
                worst.append(f"{name}={np.array2string(v[bad][:4], precision=4)}")
        shown = ", ".join(worst) or "(none)"
        q = np.array2string(np.asarray(state.get("q", [])), precision=4)
        super().__init__(
            f"simulation diverged at t = {self.t:.6g} s: state entries non-finite or beyond "
            f"|x| <= {bound:g}: {shown}; q = {q}")


class SolverFailed(SimulationDiverged):
    """scipy's ``solve_ivp`` stopped before the horizon for a reason of its own (e.g. a
    step size below the spacing of floats) while the recorded state was still finite.

    Not a divergence of the closed loop, but the run did not finish either: it is handled
    as one (exit code 3, a "diverged" row in a batch) and its message is the solver's.
    """

    def __init__(self, method: str, t: float, state: dict[str, np.ndarray], reason: str):
        RuntimeError.__init__(
            self, f"solve_ivp ({method}) gave up at t = {float(t):.6g} s, before the horizon: {reason} "
                  "(loosen simulation.rtol / simulation.atol, or choose another simulation.ivp_method "
                  "or simulation.method = 'rk4')")
        self.t = float(t)
        self.state = state
        self.bound = float("nan")
        self.reason = reason


class Disagreement(RuntimeError):
    """Two implementations of one closed loop give different results (``neuroadapt bench``)."""
