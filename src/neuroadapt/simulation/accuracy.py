r"""The step that meets ``simulation.tolerance``: step halving with the observed order.

A scenario that gives ``simulation.tolerance`` ε [rad] instead of ``simulation.dt`` runs
RK4 at a step chosen by :func:`choose_step`, which bounds the *trajectory error*

.. math:: e(h) = \max_{t_k} \max_j |q_j^{(h)}(t_k) - q_j(t_k)|,

:math:`q^{(h)}` the RK4 solution at step h, q the exact one, :math:`t_k` the grid of the
coarsest pilot step :math:`h_0` (every one of its steps).

**Method** (Richardson's estimate on the global solution, with the order measured, not
assumed).  Pilot runs at :math:`h_0, h_0/2, h_0/4, \dots` (each the whole scenario) give the
differences :math:`d_k = \max_{t_k} |q^{(h_{k-1})} - q^{(h_k)}|`.  With
:math:`e(h) \approx C h^p`, :math:`d_k \approx C h_k^p (2^p - 1)`, so the observed order of
the last three runs and the error estimate of a run at :math:`h_k` are

.. math:: p = \log_2 (d_{k-1} / d_k), \qquad \hat e(h_k) = d_k / (2^p - 1),

p clipped to [:data:`P_MIN`, :data:`P_MAX`].  RK4 converges at first order only on the
deadzone arms (p ≈ 1, irregularly: the inverse deadzone jumps at τ = 0, the right-hand side
is discontinuous and the loop slides along the switch), so the fourth order is never
assumed; a smooth loop shows p ≈ 4 and its estimate uses it.  The halving stops at the
first level whose estimate (or the one before's, with the newer p) is at most
:data:`SAFETY` · ε, and that step is the run's; its estimate is reported in the metrics
(``error_estimate``, with ``dt`` and ``error_order``).  Measured on the thesis arm
(docs/performance.md), :math:`\hat e` is within a factor 0.4–2.6 of the true error for
every law at the steps a tolerance ≥ 1e-6 rad chooses, hence the safety factor 1/3.

**Steps.**  The step is a whole fraction G / m of the scenario's grid G
(:func:`neuroadapt.simulation.scenario.schema.step_grid`: it divides the horizon, the
controller period and every actuator delay), the first one the largest such step at most
:data:`START_DT` and at most horizon / :data:`MIN_INTERVALS`.  A pilot that diverges before
any has finished is discarded and the step halved (too coarse for RK4's stability); one
that diverges after a coarser one finished is the run's divergence.  The pilots cost
less than twice the chosen run's steps (a geometric series), and the pilot at the step
chosen is the run (it records what the run records, every ``simulation.record_dt``, and
is bit-identical to the run at that step): nothing is simulated again, unless recording
both the run's samples and the comparison grid would take more than three times the run's
own (:class:`neuroadapt.simulation.simulate.Pilots`).  A tolerance whose predicted step
:math:`h_k (\mathrm{SAFETY}\,\varepsilon / \hat e(h_k))^{1/q}`, q = max(p, 1), would need more than
``MAX_STEPS`` steps is refused, naming the smallest tolerance reachable within them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ..errors import ScenarioError, SimulationDiverged
from .scenario.files import MAX_STEPS
from .scenario.schema import Scenario, step_grid

#: Largest first pilot step [s].
START_DT = 1e-2
#: The first pilot step is at most horizon / MIN_INTERVALS (the error is compared on its grid).
MIN_INTERVALS = 100
#: The chosen step's estimate must be at most SAFETY · tolerance.
SAFETY = 1.0 / 3.0
#: The observed order is clipped to [P_MIN, P_MAX] (RK4: at most 4; below 0.5, a
#: difference that does not shrink, the estimate 2.4 d is conservative).
P_MIN, P_MAX = 0.5, 4.0



@dataclass(frozen=True)
class StepChoice:
    """The step chosen for a tolerance and what it rests on.

    ``dt`` the step [s]; ``estimate`` :math:`\\hat e(dt)` [rad]; ``order`` the observed p;
    ``pilots`` the (step, difference to the run at twice the step) of every pilot pair
    [s, rad]; ``pilot_steps`` the RK4 steps the pilots took (discarded diverging ones
    included).
    """

    dt: float
    estimate: float
    order: float
    pilots: tuple[tuple[float, float], ...] = field(default=())
    pilot_steps: int = 0



def _steps(s: Scenario, h: Fraction) -> int:
    return round(Fraction(s.simulation.horizon).limit_denominator(10**9) / h)



def _pilot(s: Scenario, h: Fraction, stride: int, run) -> np.ndarray:
    return run(s.with_overrides({"simulation.dt": float(h)}), stride)



def _order(pilots: list[tuple[float, float]]) -> float:
    """The observed order: the least-squares slope of log d against log h over every pilot
    pair (two pairs: log₂ of their ratio), clipped to [P_MIN, P_MAX]."""
    h = np.array([x for x, _ in pilots])
    d = np.array([y for _, y in pilots])
    if np.any(d <= 0.0):  # a difference of exactly 0: nothing left to resolve at that step
        return P_MAX
    return float(np.clip(np.polyfit(np.log(h), np.log(d), 1)[0], P_MIN, P_MAX))



def _estimate(d: float, p: float) -> float:
    """Richardson's :math:`d / (2^q - 1)` with q = min(p, 1): an order above 1 seen between
    coarse pilots is not trusted (at finer steps the first-order part from the switch at
    τ = 0 takes over, and half of it is missing from d), so the estimate is never below d."""
    return d / (2.0 ** min(p, 1.0) - 1.0)



def choose_step(s: Scenario, run: Callable) -> StepChoice:
    """The largest pilot step whose estimated trajectory error meets ``simulation.tolerance``.

    Parameters
    ----------
    s : Scenario
        With ``simulation.tolerance`` set (``simulation.dt`` unset).
    run : callable
        ``run(s_h, k)``: q of the scenario ``s_h`` (``s`` at a pilot step, its own
        recording) every ``k`` steps (the comparison grid), by
        :class:`neuroadapt.simulation.simulate.Pilots` (passed in: this module sits below
        it), which keeps the pilots: the one at the step chosen is the run.

    Returns
    -------
    StepChoice

    Raises
    ------
    ScenarioError
        If the tolerance needs more than ``MAX_STEPS`` steps (naming the smallest reachable).
    SimulationDiverged
        If a pilot diverges after a coarser one has finished.
    """
    tol = s.simulation.tolerance
    if tol is None:
        raise ValueError("choose_step needs a scenario with simulation.tolerance")
    grid = step_grid(s)
    horizon = Fraction(s.simulation.horizon).limit_denominator(10**9)
    first = min(Fraction(START_DT).limit_denominator(10**9), horizon / MIN_INTERVALS)
    h = grid / max(1, math.ceil(grid / first))
    target = SAFETY * tol
    h0, q_prev, pilots, spent, last_err = None, None, [], 0, None
    while True:
        n = _steps(s, h)
        if n > MAX_STEPS:
            break
        stride = 1 if h0 is None else round(h0 / h)
        try:
            q = _pilot(s, h, stride, run)
        except SimulationDiverged as err:
            spent += n
            if h0 is not None:
                raise
            last_err, h = err, h / 2
            continue
        spent += n
        if h0 is None:
            h0 = h
        if q_prev is not None:
            pilots.append((float(h), float(np.max(np.abs(q - q_prev)))))
        q_prev = q
        if len(pilots) >= 2:
            h2, d2 = pilots[-1]
            p = _order(pilots)
            e2 = _estimate(d2, p)
            e1 = e2 + d2  # the run at 2 h2 against the finer one: e(2h) ≤ e(h) + d
            for hk, ek in ((2 * h2, e1), (h2, e2)):
                if ek <= target:
                    return StepChoice(hk, ek, p, tuple(pilots), spent)
            q = max(p, 1.0)  # refuse only what even the (optimistic) order max(p, 1) cannot reach
            need = h2 * (target / e2) ** (1.0 / q)
            if s.simulation.horizon / need > MAX_STEPS:
                h_min = s.simulation.horizon / MAX_STEPS
                best = e2 * (h_min / h2) ** q / SAFETY
                raise ScenarioError(
                    f"simulation.tolerance = {tol:g} rad needs a step of about {need:.3g} s (observed order "
                    f"p = {p:.2f}, estimated error {e2:.3g} rad at dt = {h2:.4g} s), more than "
                    f"{MAX_STEPS:,} steps over simulation.horizon = {s.simulation.horizon:g} s; the smallest "
                    f"tolerance reachable is about {best:.2g} rad (or shorten the horizon)")
        h = h / 2
    if h0 is None and last_err is not None:
        raise last_err
    raise ScenarioError(f"simulation.tolerance = {tol:g} rad is not met within {MAX_STEPS:,} steps over "
                        f"simulation.horizon = {s.simulation.horizon:g} s (differences of the pilot runs: "
                        + ", ".join(f"{d:.2g} rad at dt = {hk:.3g} s" for hk, d in pilots[-3:])
                        + "); ask for a larger tolerance or shorten the horizon")



def metrics(choice: StepChoice | None) -> dict:
    """The metrics a tolerance adds to a run: ``dt`` [s], ``error_estimate`` [rad] and
    ``error_order`` (the observed p); none for a run at a given step."""
    if choice is None:
        return {}
    return {"dt": choice.dt, "error_estimate": choice.estimate, "error_order": choice.order}
