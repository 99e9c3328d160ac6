"""Errors raised at the boundary: bad input and numerical divergence."""

from __future__ import annotations

import re

import numpy as np


class ScenarioError(ValueError):
    """A scenario (or a field of it) is invalid.  The message names the field, the
    value given and what is allowed."""

    def __init__(self, message: str, problems: list[dict] | None = None):
        super().__init__(message)
        self.problems = problems or []

    @classmethod
    def from_validation(cls, err, prefix: str = "") -> "ScenarioError":
        problems = []
        lines = []
        for e in err.errors(include_url=False):
            loc = ".".join(str(p) for p in e["loc"])
            loc = f"{prefix}{loc}" if loc else prefix.rstrip(".") or "(scenario)"
            value = e.get("input")
            # the number-type check of _config.Config runs on the section and names its field
            m = re.match(r"Value error, field '([^']+)' (.*)$", e["msg"], re.S)
            if m:
                loc, e = f"{loc}.{m.group(1)}", {**e, "msg": m.group(2), "type": "number_type"}
                value = None
            shown = repr(value)
            if len(shown) > 80:
                shown = shown[:77] + "..."
            problems.append({"field": loc, "value": shown, "message": e["msg"]})
            # a cross-field rule (a model validator) gets the whole section as input: its
            # message names the fields and values itself
            whole = (e["type"] == "value_error" and isinstance(value, dict)) or e["type"] == "number_type"
            lines.append(f"field '{loc}': {e['msg']}" + ("" if whole else f" (got {shown})"))
        return cls("invalid scenario:\n  " + "\n  ".join(lines), problems)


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
