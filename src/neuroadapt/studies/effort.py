"""Effort-matched comparison: scale a controller's feedback gains until its RMS torque on
the nominal scenario equals a target, so that a lower error is not just a higher gain.

The feedback gains scaled by one factor s > 0 are, per controller kind:

* ``pid``: kp, ki, kd;  ``state_feedback``: K;
* ``adaptive``, ``composite``, ``slnn``: K (the gain on r);
* ``mlnn``: K and the robust-term gains c_v, c_w (together the gain on r);
* ``open_loop``: amplitude and offset.

s is found by bisection on log s until the RMS torque is within ``rtol`` of the target.
The bisection needs the target bracketed by the RMS torques at the ends of ``bracket``
and RMS τ(s) monotone in between (rising or falling).  That is not so everywhere: once
a controller tracks well, its RMS torque is close to the torque the path itself needs,
and for the adaptive and SLNN laws it falls, then rises again with s; choose ``bracket``
on one branch.
"""

from __future__ import annotations

import math

from ..errors import ScenarioError, SimulationDiverged
from ..simulation.scenario.schema import Scenario
from ..simulation.simulate import simulate


def scaled(scenario: Scenario, s: float) -> Scenario:
    """The scenario with the controller's feedback gains (the law's declared
    :attr:`~neuroadapt.definitions.laws.Law.gains`) multiplied by ``s``."""
    c = scenario.controller
    over = {}
    for g in c.gains:
        v = getattr(c, g)
        if v is None:
            continue
        over[f"controller.{g}"] = [s * x for x in v] if isinstance(v, list) else s * v
    return scenario.with_overrides(over)


def _rms_tau(scenario: Scenario) -> float:
    try:
        return simulate(scenario).metrics["rms_tau"]
    except SimulationDiverged:
        return math.inf


def match_effort(scenario: Scenario, target_rms_tau: float, rtol: float = 0.01,
                 bracket: tuple[float, float] = (1e-2, 1e2), max_iter: int = 40) -> tuple[Scenario, dict]:
    """Scale the feedback gains so that RMS τ = ``target_rms_tau`` (within ``rtol``).

    Returns the scaled scenario and ``{"scale", "rms_tau", "iterations"}``.  Raises
    :class:`ScenarioError` if the target is not reachable within ``bracket``.
    """
    if not target_rms_tau > 0:
        raise ScenarioError(f"target RMS torque must be > 0, got {target_rms_tau}")
    c = scenario.controller
    if not [g for g in c.gains if getattr(c, g, None) is not None]:
        raise ScenarioError(f"effort matching scales a law's feedback gains; controller.kind = {c.kind!r} "
                            "declares none (its gains are not known to neuroadapt), so it cannot be "
                            "effort-matched: leave it out of --match-effort, or match it by hand")
    lo, hi = bracket
    f_lo, f_hi = _rms_tau(scaled(scenario, lo)), _rms_tau(scaled(scenario, hi))
    # RMS τ may also fall with s on a bracket (an NN's weights grow at a low gain on r)
    increasing = f_lo <= f_hi
    if not min(f_lo, f_hi) <= target_rms_tau <= max(f_lo, f_hi):
        raise ScenarioError(
            f"target RMS torque {target_rms_tau:g} N m is not reachable by scaling the "
            f"{scenario.controller.kind} gains by {lo:g}..{hi:g} (RMS torque {f_lo:.4g}..{f_hi:.4g} N m)")
    s, f = 1.0, _rms_tau(scenario)
    for it in range(1, max_iter + 1):
        s = math.sqrt(lo * hi)
        f = _rms_tau(scaled(scenario, s))
        if abs(f - target_rms_tau) <= rtol * target_rms_tau:
            return scaled(scenario, s), {"scale": s, "rms_tau": f, "iterations": it}
        if (f < target_rms_tau) == increasing:
            lo = s
        else:
            hi = s
    raise ScenarioError(f"effort matching did not reach RMS torque {target_rms_tau:g} within "
                        f"{max_iter} bisection steps (last scale {s:.4g}, RMS torque {f:.4g})")
