"""Simulation: assemble the closed loop of a scenario and integrate it.

``method = "rk4"``: the compiled fixed-step classical RK4 (the reference integrator,
one compiled call, no Python in the time loop).  ``method = "switch"``: the same RK4 with
the inverse deadzone's switch at τ = 0 located and slid on (:mod:`neuroadapt._kernels.switch`),
so that it keeps its order through the switch.  ``method = "solve_ivp"``: scipy's
adaptive solvers on the very same compiled right-hand side, as an independent check.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._kernels import loop as _l
from .._kernels import references as _kr
from .._kernels.sensors import M as _SAMPLE_STEPS
from .._kernels.special import common, variant
from ..definitions.actuators import recorded, recorded_size
from ..definitions.laws import Context
from ..definitions.laws._extension import loop_for
from ..definitions.sensors import pack_hardware
from ..errors import ScenarioError, SimulationDiverged, SolverFailed
from . import accuracy
from . import metrics as _metrics
from .results import Result
from .scenario.schema import Scenario
from .scenario.sections import _model_stamp


@dataclass(frozen=True)
class Assembled:
    """A scenario packed into the kernel's arrays."""

    plant: int
    pp: np.ndarray
    ap: np.ndarray
    rp: np.ndarray
    ckind: int
    cp: np.ndarray
    x0: np.ndarray
    n: int
    states: dict[str, tuple[int, tuple[int, ...]]]
    info: dict = field(default_factory=dict)
    sp: np.ndarray | None = None  # sampled-data parameters (neuroadapt.definitions.sensors.pack_hardware)
    hs: np.ndarray | None = None  # initial hardware state; integrate a copy
    call: object | None = None  # a law in Python: run by neuroadapt.simulation.python_loop, not the compiled loop
    facts: tuple = ()  # what its loop is specialised to (neuroadapt._kernels.special.variant)



def _same(x, y) -> bool:
    """The same section: one object, or equal field by field."""
    return x is y or x == y



#: The packings :func:`_packed` keeps for later runs (oldest first).
_PACKS: dict[tuple, tuple[tuple, object]] = {}
#: How many packings :func:`_packed` keeps.
PACKS_KEPT = 64



def _packed(what: str, sections: tuple, args: tuple, make):
    """``make()``, or its value from an earlier call for ``what`` with the very same section
    objects and the same ``args``.

    Scenario sections are frozen (pydantic ``frozen=True``): what is packed from one
    object is the same on every call, given the hashable ``args`` it also depends on
    (joints, horizon, step, controller period, a model file's modification stamp).  The
    kept entries hold their sections, so an id is never that of another object while its
    entry is kept; the callers copy the arrays they hand out (a run may not change what
    the next one gets).  A ``make`` that raises keeps nothing.
    """
    key = (what, *map(id, sections), *args)
    hit = _PACKS.get(key)
    if hit is not None:  # its sections are held, so these ids are still theirs: the same objects
        return hit[1]
    value = make()
    for old in list(_PACKS)[:len(_PACKS) - PACKS_KEPT + 1]:  # the oldest beyond PACKS_KEPT
        _PACKS.pop(old, None)
    _PACKS[key] = (sections, value)
    return value



def _stamp(plant) -> tuple:
    """What a plant's packing depends on besides its section: a chain's model file
    (modification time and size, so that an edited file is read again)."""
    return ("chain", plant.source, _model_stamp(plant.source)) if plant.kind == "chain" else ()



def _reference(reference, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The packed reference ``rp`` and q_d(0)."""
    rp = reference.pack(n)
    return rp, _q_des0(rp, n)



def _q_des0(rp: np.ndarray, n: int) -> np.ndarray:
    """q_d(0) of the packed reference ``rp``."""
    q_des0 = np.zeros(n)
    _kr.evaluate(rp, 0.0, n, q_des0, np.zeros(n), np.zeros(n))
    return q_des0



def _actuator(s: Scenario) -> np.ndarray:
    """The packed actuator ``ap``."""
    sim = s.simulation
    return s.actuator.pack(s.plant.n, sim.horizon, sim.dt, s.plant.effort_limits, s.controller.period)



def _controller(s: Scenario, n: int, q0: np.ndarray, qd0: np.ndarray, stamp: tuple):
    """The controller packed for this plant, seed and initial state (:meth:`Law.pack`);
    a law written in Python is packed on every run (its callable may keep state)."""
    def make():
        return s.controller.pack(Context(n, s.plant, s.simulation.seed, q0, qd0))

    if s.controller.kind == "python":
        return make()
    return _packed("controller", (s.controller, s.plant), (stamp, s.simulation.seed, q0.tobytes(), qd0.tobytes()), make)



def _true_parameters(s: Scenario, n: int):
    """:meth:`Law.true_parameters` of the scenario's controller on its plant."""
    return _packed("true parameters", (s.controller, s.plant), (n, _stamp(s.plant)),
                   lambda: s.controller.true_parameters(Context(n, s.plant)))



def assemble(s: Scenario, like: tuple[Scenario, Assembled] | None = None) -> Assembled:
    """Pack a scenario for the compiled loop (initial state included).

    ``like``: another scenario and its packing (:func:`simulate_batch` passes the previous
    one of the batch); what depends only on sections the two share is taken from it, not
    packed again: the plant's array (same ``plant``), the reference's (same ``reference``
    too), the actuator's (same ``actuator`` on the same grid: horizon, dt, plant and
    controller period) and the sampled-data parameters and initial hardware state (same
    ``sensors`` too, and a controller state of the same size).  The shared arrays are
    read, never written, by the kernels (the hardware state is integrated on a copy).

    Otherwise what was packed from the same section objects before is copied
    (:func:`_packed`): the plant, the reference (not a recorded one: its file may change),
    the actuator, the hardware, and the controller for the same plant, seed and initial
    state (not a law written in Python).  A scenario is frozen, so its second run packs
    the same arrays as its first, without the Python work.

    A scenario with ``simulation.tolerance`` (no step yet) is packed at its grid step
    (:func:`~neuroadapt.simulation.scenario.schema.step_grid`), to check that it packs;
    :func:`simulate` packs it at the step chosen (:mod:`neuroadapt.simulation.accuracy`).
    """
    if s.simulation.dt is None:
        from .scenario.schema import step_grid

        s = s.with_overrides({"simulation.dt": float(step_grid(s))})
    p, pa = like if like is not None else (None, None)
    same_plant = p is not None and _same(s.plant, p.plant)
    same_grid = same_plant and _same_grid(s, p)
    same_actuator = same_grid and _same(s.actuator, p.actuator)
    sim = s.simulation
    n = s.plant.n
    stamp = _stamp(s.plant)
    if same_plant and _same(s.reference, p.reference):
        rp = pa.rp
        q_des0 = _q_des0(rp, n)
    elif s.reference.kind == "recorded":
        rp, q_des0 = _reference(s.reference, n)
    else:
        rp, q_des0 = (x.copy() for x in _packed("reference", (s.reference,), (n,), lambda: _reference(s.reference, n)))
    q0 = q_des0.copy() if sim.q0 is None else np.asarray(sim.q0, dtype=float)
    qd0 = np.zeros(n) if sim.qd0 is None else np.asarray(sim.qd0, dtype=float)
    packed = _controller(s, n, q0, qd0, stamp)
    info = copy.deepcopy(packed.info) if packed.info else {}
    x0 = np.concatenate([q0, qd0, packed.x0])
    states = {k: (2 * n + off, shape) for k, (off, shape) in packed.states.items()}
    nxc = packed.x0.size
    if same_actuator and _same(s.sensors, p.sensors) and x0.size == pa.x0.size:
        sp, hs = pa.sp, pa.hs
    else:
        hw = (n, sim.horizon, sim.dt, s.controller.period, nxc)
        sp, hs = (x.copy() for x in _packed("hardware", (s.actuator, s.sensors), hw, lambda: pack_hardware(s, nxc)))
    limits = s.plant.effort_limits
    grid = (n, sim.horizon, sim.dt, s.controller.period, stamp,
            None if limits is None else tuple(np.asarray(limits).tolist()))
    if same_actuator:
        ap = pa.ap
    else:
        ap = _packed("actuator", (s.actuator,), grid, lambda: _actuator(s)).copy()
    if same_actuator and _same(s.reference, p.reference):
        facts = pa.facts
    elif s.reference.kind == "recorded":
        facts = variant(ap, rp)
    else:
        facts = _packed("facts", (s.actuator, s.reference), grid, lambda: variant(ap, rp))
    if same_plant:
        plant, pp = pa.plant, pa.pp
    else:
        plant, pp = _packed("plant", (s.plant,), (stamp,), lambda: (s.plant.code, s.plant.pack()))
        pp = pp.copy()
    return Assembled(plant, pp, ap, rp, packed.code, packed.params.copy(), x0, n, states, info, sp, hs, packed.call,
                     facts)



def _theta_error(s: Scenario, a: Assembled, X: np.ndarray) -> np.ndarray | None:
    """‖θ̂ − θ‖ along the recorded states X (rigid-body part: dz varies in time), or None
    if the law estimates no parameter vector (:meth:`neuroadapt.definitions.laws.Law.true_parameters`)."""
    true = _true_parameters(s, a.n)
    if true is None:
        return None
    name, theta = true
    out = np.empty(X.shape[0])
    _l.estimate_error(np.ascontiguousarray(X), a.states[name][0], np.ascontiguousarray(theta, dtype=float), out)
    return out



def _state_dict(a: Assembled, X: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for name, (off, shape) in a.states.items():
        size = math.prod(shape)
        out[name] = X[:, off:off + size].reshape((X.shape[0],) + shape)
    return out



def actuator_estimates(s: Scenario, H: np.ndarray) -> dict[str, np.ndarray]:
    """The actuator compensators' recorded estimates by name (time first), from the
    recorded ``hs[1:1 + R]`` rows ``H`` (:func:`neuroadapt.definitions.actuators.recorded`)."""
    return {name: H[:, o:o + math.prod(shape)].reshape((H.shape[0],) + shape)
            for name, (o, shape) in recorded(s.actuator, s.plant.n).items()}



def _diverged(a: Assembled, t: float, x: np.ndarray, bound: float) -> SimulationDiverged:
    n = a.n
    state = {"q": x[:n], "qd": x[n:2 * n]}
    state.update({k: v[0] for k, v in _state_dict(a, x[None, :]).items()})
    return SimulationDiverged(t, state, bound)



#: A run is refused if its arrays would take more than this fraction of the memory
#: available when it starts (:func:`check_memory`).
MEMORY_FRACTION = 0.5
#: Allocations up to this many bytes are not checked against the available memory (asking
#: the system costs about 0.2 ms, a tenth of a short run).
MEMORY_UNCHECKED = 64 * 2**20



def recording_nbytes(s: Scenario, a: Assembled | None = None, every: int | None = None) -> int:
    r"""Bytes of the time series :func:`simulate` records for ``s``, before it allocates them.

    With :math:`N_{rec} = \lfloor N / m \rfloor + 1` recorded samples
    (:math:`N` = ``simulation.n_steps``, :math:`m` = ``simulation.record_every``, the
    steps per ``simulation.record_dt``), :math:`n_x` states (joints and controller
    states), :math:`n` joints and the 12 recorded signals per joint (``q_des`` … ``d_minus``)::

        bytes = 8 · N_rec · (n_x + 12 n + 2)          (rk4: states, signals, t, ‖θ̂ − θ‖)
        bytes = 8 · (N + 1) · (2 n_x + 12 n + 2)      (solve_ivp: its solution on every step
                                                       for the metrics, and our copy)

    Without ``a`` (the scenario not yet assembled, no kernel called) :math:`n_x` is taken
    as :math:`2n`, the plant's states alone: a lower bound, known at once.  ``every``:
    a recording every ``every`` steps instead of :math:`m` (a tolerance's pilot runs).
    """
    sim = s.simulation
    n = s.plant.n
    ivp = sim.method == "solve_ivp"
    n_rec = sim.n_steps + 1 if ivp else sim.n_steps // (every or sim.record_every) + 1
    states = (2 * n if a is None else a.x0.size) * (2 if ivp else 1)
    return 8 * n_rec * (states + _l.N_AUX * n + 2)



def available_memory() -> int:
    """Bytes of memory available to a new allocation now (psutil: free plus reclaimable)."""
    import psutil

    return int(psutil.virtual_memory().available)



def check_memory(nbytes: int, what: str, fix) -> None:
    """Refuse (:class:`~neuroadapt.ScenarioError`) an allocation of ``nbytes`` larger than
    :data:`MEMORY_FRACTION` of :func:`available_memory` (one up to :data:`MEMORY_UNCHECKED`
    is not checked); ``what`` says what needs it and ``fix`` which fields to change (a
    string, or a function of the available bytes that returns it)."""
    if nbytes <= MEMORY_UNCHECKED:
        return
    avail = available_memory()
    if nbytes <= MEMORY_FRACTION * avail:
        return
    gib = 2.0 ** 30
    fix = fix(avail) if callable(fix) else fix
    raise ScenarioError(f"{what} needs {nbytes / gib:.3g} GiB, more than {MEMORY_FRACTION:.0%} of the memory "
                        f"available now ({avail / gib:.3g} GiB); {fix}")



def _check_recording(scenarios: list[tuple[Scenario, Assembled | None]], every: int | None = None) -> None:
    """:func:`check_memory` for the recordings of these runs, all held at once (a run not
    yet assembled by its lower bound, see :func:`recording_nbytes`); ``every``: recorded
    every ``every`` steps instead of ``simulation.record_every``."""
    nbytes = sum(recording_nbytes(s, a, every) for s, a in scenarios)
    if nbytes <= MEMORY_UNCHECKED:  # not checked (check_memory): no message to write
        return
    s = scenarios[0][0]
    sim = s.simulation
    every = every or sim.record_every
    if sim.method == "solve_ivp":  # its solution on every step dt, whatever it records
        what = (f"the solution of {'this run' if len(scenarios) == 1 else f'these {len(scenarios)} runs'} "
                f"({sim.n_steps + 1:,} samples: simulation.horizon = {sim.horizon:g} s / simulation.dt = "
                f"{sim.dt:g} s; solve_ivp evaluates the metrics on every step)")
        check_memory(nbytes, what, "shorten simulation.horizon, or take a larger simulation.dt")
        return
    n_rec = sim.n_steps // every + 1
    what = (f"the recording of {'this run' if len(scenarios) == 1 else f'these {len(scenarios)} runs'} "
            f"({n_rec:,} samples: simulation.horizon = {sim.horizon:g} s / simulation.dt = {sim.dt:g} s"
            f"{f' / {every} steps per sample' if every > 1 else ''})")

    def fix(avail: int) -> str:
        fits = max(2, math.ceil(every * nbytes / (MEMORY_FRACTION * avail)))
        return (f"shorten simulation.horizon, record fewer samples with simulation.record_dt = k · simulation.dt "
                f"(k ≥ {fits} fits, record_dt ≥ {fits * sim.dt:g} s; metrics still use every step), or run it "
                "through simulate_batch or a sweep (metrics only, no time series)")

    check_memory(nbytes, what, fix)



def check_recordings(scenarios: list[Scenario]) -> None:
    """Refuse (:class:`~neuroadapt.ScenarioError`) runs whose recordings, all kept in
    memory together, would not fit (:func:`recording_nbytes`, :func:`check_memory`),
    before anything is simulated."""
    _check_recording([(s, None) for s in scenarios])  # at once, before any kernel is loaded
    _check_recording([(s, assemble(s)) for s in scenarios])



def saturation_limit(s: Scenario) -> np.ndarray | None:
    """u_max per joint if the actuator chain saturates, else None (``sat_fraction``)."""
    if "saturation" not in s.actuator.chain:
        return None
    from ..definitions.actuators import element_values

    # an unset limit is the chain model's effort limits, else actuators.U_MAX
    return element_values(s.actuator, "saturation", s.plant.n, s.plant.effort_limits)[0].copy()



def _sampled(a: Assembled) -> bool:
    """Whether the controller is sampled (its loop compiles the sampled-data path)."""
    return int(a.sp[_SAMPLE_STEPS]) > 0


def _facts(a: Assembled) -> tuple:
    """The scenario's facts its loop is specialised to (no delay predictor, no chain element,
    the reference and deadzone profile kinds: :func:`neuroadapt._kernels.special.variant`,
    taken when it was packed): what other values need is not compiled."""
    return a.facts


def _rk4(s: Scenario, a: Assembled, every: int | None = None):
    """The compiled RK4 run of ``s``: (t, recorded states, recorded signals, metrics, state
    at T, recorded compensator estimates), recorded every ``every`` steps (default
    ``simulation.record_every``)."""
    sim = s.simulation
    every = every or sim.record_every
    if a.call is not None:  # a law written in Python: its own sample loop around the compiled steps
        from . import python_loop

        return python_loop.run(s, a, _diverged, saturation_limit(s) is not None, every)
    N = sim.n_steps
    n_rec = N // every + 1
    rec_x = np.empty((n_rec, a.x0.size))
    rec_aux = np.empty((_l.N_AUX, n_rec, a.n))  # signal-major: each signal contiguous
    rec_hs = np.empty((n_rec, recorded_size(s.actuator, a.n)))
    acc = np.zeros((_l.N_ACC, a.n))
    status, k, x = loop_for(a.ckind, a.plant, _sampled(a), _facts(a)).integrate(
        a.plant, a.pp, a.ap, a.rp, a.ckind, a.cp, a.x0, sim.dt, N, every, sim.divergence_bound,
        rec_x, rec_aux, acc, a.sp, a.hs.copy(), rec_hs)
    if status != _l.OK:
        raise _diverged(a, k * sim.dt, x, sim.divergence_bound)
    t = np.arange(n_rec) * (sim.dt * every)
    return t, rec_x, rec_aux, _metrics.from_accumulators(acc, N + 1, s.controller.estimates is not None,
                                                         saturation_limit(s) is not None), x, rec_hs



def _switch_kernels(a: Assembled):
    """The event-located RK4 (:mod:`neuroadapt._kernels.switch`) specialised to the law and the plant
    of ``a`` (generated beside the loop by :mod:`neuroadapt._kernels.special`)."""
    import sys

    from .._kernels import special
    from ..definitions.laws._law import FIRST_EXTENSION_CODE

    if a.call is not None or a.ckind >= FIRST_EXTENSION_CODE:
        raise ScenarioError("simulation.method = 'switch' serves the laws compiled in the package only, not a law "
                            "written in Python or registered from outside; use simulation.method = 'rk4'")
    loop = special.loop_for(a.ckind, a.plant, False, _facts(a))
    return sys.modules[loop.__name__.rpartition(".")[0] + ".switch"]


def _switch(s: Scenario, a: Assembled):
    """``simulation.method = "switch"``: RK4 on the grid t_k = k dt with the inverse deadzone's switch
    located and slid on (:mod:`neuroadapt._kernels.switch`); records and metrics as :func:`_rk4`."""
    kernels = _switch_kernels(a)
    sim = s.simulation
    N = sim.n_steps
    n_rec = N // sim.record_every + 1
    rec_x = np.empty((n_rec, a.x0.size))
    rec_aux = np.empty((_l.N_AUX, n_rec, a.n))
    acc = np.zeros((_l.N_ACC, a.n))
    counts = np.zeros(kernels.N_COUNTS, dtype=np.int64)
    status, k, x = kernels.integrate(a.plant, a.pp, a.ap, a.rp, a.ckind, a.cp, a.x0, sim.dt, N, sim.record_every,
                                     sim.divergence_bound, rec_x, rec_aux, acc, counts)
    if status != _l.OK:
        raise _diverged(a, k * sim.dt, x, sim.divergence_bound)
    t = np.arange(n_rec) * (sim.dt * sim.record_every)
    m = _metrics.from_accumulators(acc, N + 1, s.controller.estimates is not None, False)
    # the integrator's counts go to the result's info (simulate pops them)
    m[_INFO] = {"switch_events": int(counts[kernels.C_EVENTS]),
                "switch_sliding_evaluations": int(counts[kernels.C_SLIDE_EVALS]),
                "switch_evaluations": int(counts[kernels.C_EVALS]),
                "switch_unresolved_steps": int(counts[kernels.C_UNRESOLVED])}
    return t, rec_x, rec_aux, m, x, np.empty((n_rec, 0))


#: The key under which a run function passes entries of the result's ``info`` with its metrics.
_INFO = "_info"


#: solve_ivp may evaluate the right-hand side this many times per fine step dt (at least
#: 1000 steps' worth); beyond, the adaptive check is 25 times the work of RK4 and stops.
SOLVE_IVP_EVALUATIONS_PER_STEP = 100



class _OverBudget(Exception):
    """Raised inside solve_ivp's right-hand side when the evaluation budget is spent."""



def _solve_ivp(s: Scenario, a: Assembled):
    from scipy.integrate import solve_ivp

    sim = s.simulation
    N = sim.n_steps
    every = sim.record_every
    t_all = np.arange(N + 1) * sim.dt  # the metrics' grid, every step as for rk4
    warm = np.zeros(_l.warm_size(a.ckind, a.cp, a.n))
    bound = sim.divergence_bound
    rhs_only = loop_for(a.ckind, a.plant, False, _facts(a)).rhs_only  # a continuous right-hand side

    reached = [0.0, a.x0, 0]  # the solver's latest time and state, evaluations so far
    budget = SOLVE_IVP_EVALUATIONS_PER_STEP * max(N, 1000)

    def f(t, x):
        reached[:] = t, x, reached[2] + 1
        if reached[2] > budget:
            raise _OverBudget
        dx, _ = rhs_only(t, x, a.plant, a.pp, a.ap, a.rp, a.ckind, a.cp, warm)
        return dx

    def blowup(t, x):
        return bound - np.max(np.abs(x)) if np.all(np.isfinite(x)) else -1.0

    blowup.terminal = True
    try:
        sol = solve_ivp(f, (0.0, t_all[-1]), a.x0, method=sim.ivp_method, t_eval=t_all, rtol=sim.rtol,
                        atol=sim.atol, max_step=sim.max_step or np.inf, events=blowup)
    except ValueError as err:  # e.g. Radau / BDF: a Jacobian with inf or NaN entries
        raise SolverFailed(sim.ivp_method, reached[0], _diverged(a, *reached[:2], bound).state, str(err)) from None
    except _OverBudget:
        raise SolverFailed(sim.ivp_method, reached[0], _diverged(a, *reached[:2], bound).state,
                           f"more than {budget} right-hand-side evaluations ({SOLVE_IVP_EVALUATIONS_PER_STEP} per "
                           "step simulation.dt; the fixed-step RK4 needs 4)") from None
    t_done = np.asarray(sol.t, dtype=float)  # a list when no t_eval point was reached
    y_done = np.asarray(sol.y, dtype=float).reshape(a.x0.size, -1)
    finite = bool(np.all(np.isfinite(y_done)))
    if sol.status == 1 or not sol.success or t_done.size != t_all.size or not finite:
        t_bad = float(t_done[-1]) if t_done.size else 0.0
        x_bad = y_done[:, -1] if t_done.size else a.x0
        if sol.status == 1 and sol.y_events and len(sol.y_events[0]):
            t_bad, x_bad = float(sol.t_events[0][0]), sol.y_events[0][0]
        elif finite and sol.status == -1:
            raise SolverFailed(sim.ivp_method, reached[0], _diverged(a, *reached[:2], bound).state, sol.message)
        raise _diverged(a, t_bad, x_bad, bound)
    X = y_done.T
    aux = np.empty((_l.N_AUX, t_all.size, a.n))
    for i, (ti, xi) in enumerate(zip(t_all, X)):
        aux[:, i] = rhs_only(ti, xi, a.plant, a.pp, a.ap, a.rp, a.ckind, a.cp, warm)[1][:_l.N_AUX]
    has_est = s.controller.estimates is not None
    m = _metrics.from_signals(t_all, aux[_l.E], aux[_l.R], aux[_l.TAU], aux[_l.U],
                              aux[_l.F_HAT] if has_est else None, aux[_l.F_TRUE] if has_est else None,
                              aux[_l.TAU_IN], saturation_limit(s))
    m["nfev"] = int(sol.nfev)
    t_rec = np.arange(N // every + 1) * (sim.dt * every)  # the times of rk4's recording
    # no compensator estimates: they need rk4
    return t_rec, X[::every].copy(), np.ascontiguousarray(aux[:, ::every]), m, X[-1].copy(), np.empty((t_rec.size, 0))



def simulate(scenario: Scenario) -> Result:
    """Simulate one scenario (``neuroadapt run``).

    The first call in a fresh environment compiles the numba kernels (about 50 s per
    kernel on two cores); they are cached on disk, so later calls and later processes
    start at once.

    Parameters
    ----------
    scenario : Scenario
        From :func:`neuroadapt.preset`, :meth:`Scenario.from_toml` or
        :meth:`Scenario.with_overrides`.

    Returns
    -------
    Result
        Arrays with the recorded times as first axis (every ``simulation.record_dt``,
        by default every 1 ms for runs longer than 1 s, see
        :func:`neuroadapt.simulation.scenario.sections.default_record_every`), n the number
        of joints; the metrics use every step whatever is recorded:

        * ``t`` (N_rec,) [s]; ``q``, ``qd`` (N_rec, n) joint angles [rad] and velocities [rad/s];
        * ``q_des``, ``qd_des``, ``qdd_des`` the desired path and its derivatives;
        * ``e`` = q − q_d [rad] (q as measured), ``r`` = ė + α e [rad/s] (the filtered error);
        * ``tau`` the controller torque, ``u`` the command after the inverse deadzone (or
          after the deadzone compensator of the chain, which replaces it),
          ``tau_in`` the torque reaching the joint after the deadzone [N m];
        * ``f_hat``, ``f_true`` the estimate of the unknown dynamics and its true value
          [N m] (zero for controllers without one);
        * ``d_plus``, ``d_minus`` the deadzone widths d⁺(t), d⁻(t) [N m];
        * ``states`` the controller states by name (``W_hat``, ``V_hat``, ``Phi_hat``,
          ``theta_hat``, ``theta_error``, …), time first, and the actuator compensators'
          estimates (``d_plus_hat``, ``d_minus_hat``, ``nn_dz_W_hat``, ``nn_dz_Wi_hat``, ``b_hat``:
          :func:`neuroadapt.definitions.actuators.recorded`);
        * ``metrics`` (below), ``info`` (wall time, steps, state size), ``scenario``.

        ``metrics`` keys (totals over joints; ``KEY_joint`` is the per-joint list, same
        unit; units also in :data:`neuroadapt.simulation.metrics.UNITS`):

        ============== ========= ====================================================
        key            unit      meaning
        ============== ========= ====================================================
        ise            rad² s    ∫ ‖e‖² dt (trapezoidal rule)
        iae            rad s     ∫ Σ|e_j| dt
        itae           rad s²    ∫ t Σ|e_j| dt
        raw_ise        rad²      Σ_k ‖e_k‖², the thesis's sample sum (no dt)
        raw_iae        rad       Σ_k Σ|e_j,k|
        raw_itae       rad s     Σ_k t_k Σ|e_j,k|
        rms_e          rad       √(Σ_k ‖e_k‖² / (N+1)), (4.29)
        rms_r          rad/s     the same for r
        max_e          rad       max_k |e_j,k|, largest joint
        rms_tau        N m       RMS of the controller torque τ
        max_tau        N m       max_k |τ_j,k|
        rms_tau_in     N m       RMS of the torque τ_in that reaches the joints
        sat_fraction   fraction  of the steps with |u| above the limit (a saturation in the chain)
        int_tau2       N² m² s   ∫ ‖τ‖² dt
        tv_u           N m       Σ_k |u_k − u_{k−1}|, chattering of the command
        rms_est_error  N m       RMS of f̂ − f (controllers with an estimate)
        n_samples      –         N+1, the steps the metrics use (every step)
        dt             s         the step chosen for ``simulation.tolerance``
        error_estimate rad       its estimated trajectory error (the same runs only)
        error_order    –         RK4's observed order p (the same runs only)
        ============== ========= ====================================================

        The last three appear for a run with ``simulation.tolerance`` only
        (:mod:`neuroadapt.simulation.accuracy`); its ``scenario`` is the run at that step.

        ``theta_error_final`` (adaptive, composite: ‖θ̂ − θ‖ at T, mixed units) and, for
        ``state_feedback``, ``gain_K`` and ``closed_loop_poles`` appear where they apply.

    Raises
    ------
    SimulationDiverged
        If a state becomes non-finite or exceeds ``simulation.divergence_bound``; the
        error carries the time and the state.
    ScenarioError
        If the recording would take more than half of the memory available
        (:func:`recording_nbytes`, :data:`MEMORY_FRACTION`), before it is allocated.
    """
    if scenario.simulation.tolerance is not None:  # the pilot at the step chosen is the run
        pilots = Pilots(record=True)
        choice = accuracy.choose_step(scenario, pilots)
        s, a, run = pilots.at(choice.dt)
        if run is None:  # that pilot recorded the comparison grid only: the run at its step
            _check_recording([(s, None)])
            a = assemble(s)
            _check_recording([(s, a)])
            run = _run(s, a)
        return _result(s, a, run, choice, scenario.simulation.tolerance)
    _check_recording([(scenario, None)])  # at once, before any kernel is loaded
    a = assemble(scenario)
    _check_recording([(scenario, a)])
    return _result(scenario, a, _run(scenario, a))



def _run(s: Scenario, a: Assembled, every: int | None = None) -> tuple:
    """The run of ``s`` (:func:`_rk4`, :func:`_switch` or :func:`_solve_ivp`), its wall time and the steps
    between its recorded samples."""
    start = time.perf_counter()
    method = s.simulation.method
    if method == "rk4":
        out = _rk4(s, a, every)
    elif method == "switch":  # never a tolerance's pilot: the two are refused together
        out = _switch(s, a)
    else:
        out = _solve_ivp(s, a)
    return (*out, time.perf_counter() - start, every or s.simulation.record_every)



def _run_metrics(s: Scenario, a: Assembled, m: dict, x_end: np.ndarray) -> dict:
    """The metrics ``m`` of a run with ``theta_error_final`` (‖θ̂ − θ‖ at T, whatever is
    recorded: the last recorded sample may be before T) and the law's facts added."""
    true = _true_parameters(s, a.n)
    if true is not None:
        m["theta_error_final"] = float(_theta_error(s, a, x_end[None, :])[-1])
    m.update(a.info)
    return m



def _result(s: Scenario, a: Assembled, run: tuple, choice: accuracy.StepChoice | None = None,
            tolerance: float | None = None) -> Result:
    """The :class:`Result` of :func:`_run`'s ``run`` of ``s``; a run recorded more often
    than ``simulation.record_every`` (a tolerance's pilot) gives the samples of the run at
    that interval (the same steps, hence the same bits)."""
    t, X, aux, m, x_end, H, wall, every = run
    sim = s.simulation
    if every != sim.record_every:
        r = sim.record_every // every
        X, H, aux = X[::r].copy(), H[::r].copy(), np.ascontiguousarray(aux[:, ::r])
        t = np.arange(X.shape[0]) * (sim.dt * sim.record_every)
    extra = m.pop(_INFO, {})  # the switch integrator's counts, for info
    n = a.n
    states = _state_dict(a, X)
    states.update(actuator_estimates(s, H))
    err = _theta_error(s, a, X)
    if err is not None:
        states["theta_error"] = err
    m = _run_metrics(s, a, m, x_end)
    m.update(accuracy.metrics(choice))
    info = {"wall_time_s": wall, "method": sim.method, "n_steps": sim.n_steps, "n_states": int(a.x0.size), **a.info, **extra}
    if choice is not None:
        info.update(tolerance=tolerance, pilot_steps=choice.pilot_steps)
    return Result(scenario=s, t=t, q=X[:, :n], qd=X[:, n:2 * n],
                  q_des=aux[_l.Q_DES], qd_des=aux[_l.QD_DES], qdd_des=aux[_l.QDD_DES],
                  e=aux[_l.E], r=aux[_l.R], tau=aux[_l.TAU], u=aux[_l.U],
                  tau_in=aux[_l.TAU_IN], f_hat=aux[_l.F_HAT], f_true=aux[_l.F_TRUE],
                  d_plus=aux[_l.D_PLUS], d_minus=aux[_l.D_MINUS],
                  states=states, metrics=m, info=info)



#: A pilot records what the run would (to be delivered as the run) unless that takes more
#: than this many times the run's own samples (:class:`Pilots`).
PILOT_RECORDING = 3



class Pilots:
    """The pilot runs of a tolerance: the ``run`` of :func:`~neuroadapt.simulation.accuracy.choose_step`,
    which keeps the last two (the step chosen is one of them) to deliver as the run.

    ``pilots(s, k)`` runs ``s`` (the scenario at a pilot step) and returns q every ``k``
    steps (the comparison grid).  ``record``: the run is recorded as ``s`` records it
    (``simulation.record_every`` m), so a pilot records every g = gcd(m, k) steps, which
    holds both (:func:`simulate` delivers the m-th samples); where that is more than
    :data:`PILOT_RECORDING` times the run's own samples (m / g > 3, e.g. 1 ms at steps of
    7.8e-5 s: m = 13, k = 128) the pilot records the comparison grid only and the run is
    simulated at that step if it is chosen.  Without ``record``, every k steps (a batch
    delivers the metrics only).  Every pilot runs and is checked as :func:`simulate` runs
    ``s``: the same compiled call on the same arrays, hence the same bits.
    """

    def __init__(self, record: bool):
        self.record = record
        self.kept: dict[float, tuple[Scenario, Assembled, tuple]] = {}

    def __call__(self, s: Scenario, k: int) -> np.ndarray:
        m = s.simulation.record_every
        every = math.gcd(m, k) if self.record else k
        deliver = m // every <= PILOT_RECORDING or not self.record
        every = every if deliver else k
        _check_recording([(s, None)], every)
        a = assemble(s)
        _check_recording([(s, a)], every)
        run = _run(s, a, every)
        self.kept[s.simulation.dt] = (s, a, run if deliver else None)
        if len(self.kept) > 2:
            del self.kept[next(iter(self.kept))]
        return run[1][::k // every, :a.n]

    def at(self, dt: float) -> tuple[Scenario, Assembled, tuple | None]:
        """The kept pilot at step ``dt``: its scenario, packing and :func:`_run` output (None
        if it recorded the comparison grid only)."""
        return self.kept[dt]



@dataclass(frozen=True)
class BatchItem:
    """Outcome of one scenario of a batch: metrics, or the divergence time and message."""

    status: str  # "ok" or "diverged"
    metrics: dict
    t_diverged: float | None = None
    message: str | None = None



def _pad_rows(arrays: list[np.ndarray]) -> np.ndarray:
    """Stack 1-D arrays of possibly different lengths as zero-padded rows (C order)."""
    first = arrays[0]
    if all(a is first for a in arrays):  # one packing shared by every scenario
        return np.repeat(first[None, :], len(arrays), axis=0)
    width = max(a.size for a in arrays)
    if all(a.size == width for a in arrays):
        return np.stack(arrays)
    out = np.zeros((len(arrays), width))
    for i, a in enumerate(arrays):
        out[i, :a.size] = a
    return out



def _theta_errors(group: list[tuple[Scenario, Assembled]], X_end: np.ndarray) -> list[float | None]:
    """``theta_error_final`` of each run from its final state (``X_end[b]``), as
    :func:`_theta_error` computes it, or None for a law without a parameter vector; the
    true parameters are taken once for consecutive runs of the same controller and plant
    (the plant known by its shared packed array, :func:`assemble`), and the norms of such
    a run of rows in one compiled call (row by row, the same operations)."""
    out: list[float | None] = [None] * len(group)
    b = 0
    while b < len(group):
        s, a = group[b]
        true = _true_parameters(s, a.n)
        e = b + 1
        # the plant's packed array is shared by the runs of one plant (assemble)
        while e < len(group) and group[e][1].pp is a.pp and _same(group[e][0].controller, s.controller):
            e += 1
        if true is not None:
            name, theta = true
            err = np.empty(e - b)
            _l.estimate_error(np.ascontiguousarray(X_end[b:e]), a.states[name][0],
                              np.ascontiguousarray(theta, dtype=float), err)
            out[b:e] = err.tolist()
        b = e
    return out



def _run_group(group: list[tuple[Scenario, Assembled]], clock: dict[str, float]) -> list[BatchItem]:
    """One compiled, parallel call for scenarios of one structure.

    The threads take the scenarios one at a time (numba's ``parallel_chunksize`` 1: a
    thread that finishes early takes the next, rather than each thread a fixed half),
    the longest runs first (most steps), so scenarios of different steps or horizons, and
    a machine whose cores other processes share, keep every thread busy to the end.
    ``clock``: the seconds spent packing the arrays, in the compiled call and building
    the items are added to its ``pack_s``, ``kernel_s`` and ``results_s``.
    """
    order = sorted(range(len(group)), key=lambda b: -group[b][0].simulation.n_steps)  # stable
    items = _run_ordered([group[b] for b in order], clock)
    out: list[BatchItem] = [None] * len(group)  # type: ignore[list-item]
    for b, item in zip(order, items):
        out[b] = item
    return out


def _run_ordered(group: list[tuple[Scenario, Assembled]], clock: dict[str, float]) -> list[BatchItem]:
    """:func:`_run_group` in this order; the metrics of all runs at once
    (:func:`~neuroadapt.simulation.metrics.from_accumulators_batch`)."""
    import numba

    t0 = time.perf_counter()
    a0 = group[0][1]
    B = len(group)
    widths = sum(max(getattr(a, k).size for _, a in group) for k in ("pp", "ap", "rp", "cp", "sp", "hs"))
    check_memory(8 * B * (widths + 2 * a0.x0.size + _l.N_ACC * a0.n),
                 f"a batch of {B} scenarios ({a0.x0.size} states, packed parameters of up to {widths} numbers each)",
                 "run fewer scenarios at a time (a smaller sweep chunk_size)")
    sims = [s.simulation for s, _ in group]
    X0 = np.stack([a.x0 for _, a in group])
    dt = np.array([sim.dt for sim in sims])
    n_steps = np.array([sim.n_steps for sim in sims], dtype=np.int64)
    bound = np.array([sim.divergence_bound for sim in sims])
    status = np.zeros(B, dtype=np.int64)
    k_end = np.zeros(B, dtype=np.int64)
    X_end = np.zeros_like(X0)
    ACC = np.zeros((B, _l.N_ACC, a0.n))
    args = (a0.plant, _pad_rows([a.pp for _, a in group]), _pad_rows([a.ap for _, a in group]),
            _pad_rows([a.rp for _, a in group]), a0.ckind, _pad_rows([a.cp for _, a in group]),
            X0, dt, n_steps, bound, status, k_end, X_end, ACC,
            _pad_rows([a.sp for _, a in group]), _pad_rows([a.hs for _, a in group]))
    kernel = loop_for(a0.ckind, a0.plant, any(_sampled(a) for _, a in group),
                      common(_facts(a) for _, a in group)).integrate_batch
    t1 = time.perf_counter()
    with numba.parallel_chunksize(1):
        kernel(*args)
    t2 = time.perf_counter()
    ms = _metrics.from_accumulators_batch(ACC, n_steps + 1, [s.controller.estimates is not None for s, _ in group],
                                          ["saturation" in s.actuator.chain for s, _ in group])
    theta = _theta_errors(group, X_end)
    out = []
    for b, (s, a) in enumerate(group):
        if status[b] != _l.OK:
            err = _diverged(a, int(k_end[b]) * s.simulation.dt, X_end[b], s.simulation.divergence_bound)
            out.append(BatchItem("diverged", {}, err.t, str(err)))
            continue
        m = ms[b]
        if theta[b] is not None:
            m["theta_error_final"] = theta[b]
        m.update(a.info)
        out.append(BatchItem("ok", m))
    clock["pack_s"] += t1 - t0
    clock["kernel_s"] += t2 - t1
    clock["results_s"] += time.perf_counter() - t2
    return out



def _same_grid(s: Scenario, t: Scenario) -> bool:
    """The same horizon, step and controller period (with the plant, what the packed
    actuator and hardware depend on besides their sections)."""
    return (s.simulation.horizon == t.simulation.horizon and s.simulation.dt == t.simulation.dt
            and s.controller.period == t.controller.period)


#: The parts of a batch's wall time :func:`simulate_batch` reports in ``timings``.
BATCH_TIMINGS = ("step_s", "alone_s", "pack_s", "kernel_s", "results_s")


def simulate_batch(scenarios: list[Scenario], timings: dict | None = None) -> list[BatchItem]:
    """Run many scenarios and return their metrics (no time series).

    Scenarios of one structure (plant kind, controller kind, state size) run together
    in one compiled call that spreads them over all cores (numba ``prange``, see
    :func:`neuroadapt._kernels.loop.integrate_batch`); mixed lists are grouped, and
    the items come back in input order.  ``solve_ivp`` scenarios and laws written in Python (``controller.kind = "python"``)
    run one by one.

    The Python work per scenario is its packing (:func:`assemble`, which reuses the
    arrays of the sections a scenario shares with the one before it) and its dict of
    metrics (computed for a whole group at once,
    :func:`~neuroadapt.simulation.metrics.from_accumulators_batch`).

    A diverging scenario is reported in its own item; the others are unaffected.
    A batch records no time series, so its memory does not grow with the horizon; a
    group whose packed arrays would not fit in memory (:func:`check_memory`) is refused
    with a :class:`~neuroadapt.ScenarioError` before they are allocated, and so is a
    ``solve_ivp`` scenario whose recording would not fit (:func:`simulate`).
    Each item is bit-identical to :func:`simulate` of that scenario alone: every
    scenario runs through the same compiled :func:`~neuroadapt._kernels.loop.integrate`.

    ``timings``: a dict that receives where the wall time went, in seconds
    (:data:`BATCH_TIMINGS`): ``step_s`` the scenarios with ``simulation.tolerance`` (their
    pilot runs, :mod:`neuroadapt.simulation.accuracy`; the pilot at the step chosen is the
    item, not run again), ``alone_s`` the scenarios
    run one by one, ``pack_s`` packing the scenarios and the batch's arrays,
    ``kernel_s`` the compiled calls, ``results_s`` building the items.
    """
    clock = dict.fromkeys(BATCH_TIMINGS, 0.0)
    out: list[BatchItem | None] = [None] * len(scenarios)
    groups: dict[tuple, list[int]] = {}
    packed: dict[int, tuple[Scenario, Assembled]] = {}
    prev = None  # the previous scenario and its packing (assemble reuses what they share)
    for i, s in enumerate(scenarios):
        t1 = time.perf_counter()
        if s.simulation.tolerance is not None:  # the pilot at the step chosen is the run's item
            out[i] = _tolerance_item(s)
            clock["step_s"] += time.perf_counter() - t1
            continue
        if s.simulation.method != "rk4":
            out[i] = _alone(s)
            clock["alone_s"] += time.perf_counter() - t1
            continue
        a = assemble(s, prev)
        prev = (s, a)
        if a.call is not None:  # a law written in Python runs alone (neuroadapt.simulation.python_loop)
            out[i] = _alone(s)
            clock["alone_s"] += time.perf_counter() - t1
            continue
        packed[i] = (s, a)
        groups.setdefault((a.plant, a.ckind, a.x0.size, a.n), []).append(i)
        clock["pack_s"] += time.perf_counter() - t1
    for idx in groups.values():
        for i, item in zip(idx, _run_group([packed[i] for i in idx], clock)):
            out[i] = item
    if timings is not None:
        timings.update(clock)
    return out


def _tolerance_item(s: Scenario) -> BatchItem:
    """The batch item of a scenario with ``simulation.tolerance``: the metrics of its pilot
    at the step chosen (:class:`Pilots`, recording only the comparison grid), as
    :func:`simulate` reports them."""
    pilots = Pilots(record=False)
    try:
        choice = accuracy.choose_step(s, pilots)
    except SimulationDiverged as err:
        return BatchItem("diverged", {}, err.t, str(err))
    p, a, run = pilots.at(choice.dt)
    m = _run_metrics(p, a, run[3], run[4])
    m.update(accuracy.metrics(choice))
    return BatchItem("ok", m)


def _alone(s: Scenario) -> BatchItem:
    """A batch item from :func:`simulate` of ``s`` alone."""
    try:
        return BatchItem("ok", simulate(s).metrics)
    except SimulationDiverged as err:
        return BatchItem("diverged", {}, err.t, str(err))
