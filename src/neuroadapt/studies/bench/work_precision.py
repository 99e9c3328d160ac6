r"""Work-precision bench: the time each implementation needs to reach a given accuracy.

``neuroadapt bench --work-precision --out DIR`` runs, for each case, every implementation
over its own settings (a step, or a tolerance), and measures

* the **error** of each run against a reference,

  .. math:: \varepsilon = \max_{t_k = 0, 0.01, \dots, T}\; \max_j |q_j(t_k) - q_{\mathrm{ref},j}(t_k)|
            \quad [\mathrm{rad}],

  where ``q_ref`` is neuroadapt's RK4 at dt = 0.01 s / 1280 = 7.8125e-6 s.  It is checked
  against a second, independent integrator: scipy's DOP853 (``simulation.method =
  "solve_ivp"``, rtol 1e-8, atol 1e-10, the scenario defaults, no step limit) on the
  compiled right-hand side.  Their distance, the *agreement*, must stay below
  :data:`AGREEMENT` (1e-7 rad, ten times below the tightest target 1e-6), else the
  bench exits 1; errors below about three times the agreement are not resolved (they
  are marked as at the reference floor).  Where DOP853 cannot finish (it gives up on a
  loop that chatters on the deadzone's switch, taking ever smaller steps, or runs past
  its cap), the check is RK4 at twice the reference step: for a method that converges
  at order p ≥ 1 the reference's own error is then at most that distance, 1/(2^p − 1)
  times it; the table names the check used.  A target error is resolved only where the
  agreement is at most a tenth of it; the table says "not resolved" for the others.
  The bench exits 1 when the two independent integrators (RK4 and DOP853) disagree by
  more than :data:`AGREEMENT`; the self-convergence check only limits the targets that
  are resolved.
* the **time**: the median of ``reps`` (5) runs, the implementations taking turns
  (every setting of every implementation once, then again, …) after one warm-up run of
  each implementation (uncapped for neuroadapt's own: it compiles its kernels on a cold
  cache), both as wall time and as CPU time of the process
  (``time.process_time``; every implementation runs on one thread).  In full mode the
  tables and the figure use the CPU time: on a shared machine it leaves out the time
  other processes hold the core, which wall time does not (the wall times are in the
  tables and files too).  Short mode uses the wall time: its runs last milliseconds, and
  the process CPU clock of some virtual machines ticks only every 4 ms.  A run shorter than
  :data:`SHORT_RUN` (50 ms) is timed as the mean of enough back-to-back runs to fill it.  A run that passes the cap (:data:`CAP` seconds of CPU time per run) is stopped
  and the setting recorded as "did not finish in N s", as are the tighter settings of
  the same implementation (they cost at least as much); a setting whose run diverges or
  whose solver gives up is recorded as such (a diverged step, unlike a failed one, does not
  mark the finer settings: stability is lost at a coarse step, not at a fine one).

Implementations (a case without a numpy baseline has the first two only):

* ``neuroadapt RK4`` — :func:`neuroadapt.simulate`, compiled fixed-step RK4, over
  dt = 0.01 s / m (recording every m-th step, on the 0.01 s grid);
* ``neuroadapt switch`` — ``simulation.method = "switch"``: the same RK4 with the inverse
  deadzone's switch at τ = 0 located and slid on (:mod:`neuroadapt._kernels.switch`), over
  the same dt = 0.01 s / m (a case it does not serve has no such row);
* ``neuroadapt solve_ivp RK45`` / ``DOP853`` — ``simulation.method = "solve_ivp"``:
  scipy's adaptive solvers on the compiled right-hand side, over rtol (atol = rtol/100);
* ``scipy RK45`` / ``DOP853`` / ``LSODA`` — ``scipy.integrate.solve_ivp`` on the plain
  numpy right-hand side of :mod:`neuroadapt.studies.bench.baselines` (an independent
  transcription of the thesis blocks), over rtol (atol = rtol/100);
* ``python-control`` — the same right-hand side as a ``control.nlsys`` through
  ``control.input_output_response`` (RK45), over rtol.

The table gives, for each implementation and each target error (1e-3, 1e-4, 1e-6 rad),
the cheapest median time among its settings that reach it, and its ratio to
neuroadapt's cheapest (over all of neuroadapt's integrators).  It also gives RK4's
observed order p, the slope of log ε against log dt over the settings above the
reference floor: on the thesis arm p ≈ 1, not 4, because the inverse deadzone jumps at
τ = 0 (the right-hand side is discontinuous and the loop slides along the switch).

Cases: the thesis two-link arm with MLNN (both variants), the classical adaptive law
and PID; the Panda-class arm (preset ``panda-track``) with PID, and with the adaptive
law and the MLNN when the preset validates for them (skipped with the reason otherwise).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import baselines as _b

#: Cases: name → (preset, controller kind, variant, numpy baseline or None).
CASES: dict[str, tuple[str, str, str | None, str | None]] = {
    "mlnn-thesis": ("thesis-2link", "mlnn", "thesis", "mlnn-thesis"),
    "mlnn-corrected": ("thesis-2link", "mlnn", "corrected", "mlnn-corrected"),
    "adaptive": ("thesis-2link", "adaptive", None, "adaptive"),
    "pid": ("thesis-2link", "pid", None, "pid"),
    "panda-pid": ("panda-track", "pid", None, None),
    "panda-adaptive": ("panda-track", "adaptive", None, None),
    "panda-mlnn": ("panda-track", "mlnn", "thesis", None),
}
#: Target errors of the table [rad].
TARGETS = (1e-3, 1e-4, 1e-6)
#: Largest allowed distance between the two references [rad].
AGREEMENT = 1e-7
#: Output grid of the error [s].
GRID = 0.01
#: RK4 step of the reference: GRID / REF_M.
REF_M = 1280
#: Cap on one run [s] (full mode).
CAP = 20.0
#: A run shorter than this [s] is timed as the mean of as many back-to-back runs as fill
#: it (the process CPU clock of some virtual machines ticks every 4 ms).
SHORT_RUN = 0.05
#: The second reference.
CHECK = "solve_ivp DOP853 rtol 1e-8 atol 1e-10"

FULL = {"horizon": 10.0, "reps": 5, "cap": CAP, "rk4_m": (1, 2, 5, 10, 20, 40, 80, 160, 320),
        "switch_m": (1, 2, 4, 8, 16, 32, 64),
        "rtols": (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7), "ref_m": REF_M, "check_cap": 300.0, "clock": "cpu"}
SHORT = {"horizon": 0.2, "reps": 2, "cap": 10.0, "rk4_m": (2, 4, 8, 16), "switch_m": (2, 4, 8, 16),
         "rtols": (1e-3, 1e-5, 1e-7), "ref_m": 256, "check_cap": 10.0, "clock": "wall"}

#: The implementations, in the order of the table and the figure.
NA_RK4 = "neuroadapt RK4"
NA_SWITCH = "neuroadapt switch"
NA_IVP = ("RK45", "DOP853")
SCIPY = ("RK45", "DOP853", "LSODA")
CONTROL = "python-control"


class Disagreement(RuntimeError):
    """The two references differ by more than :data:`AGREEMENT`."""


class _Cap(BaseException):
    """Raised by the alarm when a run passes the cap (a BaseException, so that no
    ``except Exception`` inside scipy or python-control swallows it)."""


@contextlib.contextmanager
def _capped(seconds: float):
    """Stop the block with :class:`_Cap` after ``seconds`` of CPU time of this process
    (the ``ITIMER_PROF`` timer, SIGPROF: on a shared machine the time other processes hold
    the core does not count against a run; where it is unavailable, or off the main
    thread, the run completes and is judged by its time afterwards)."""
    import threading

    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def _raise(signum, frame):
        raise _Cap

    old = signal.signal(signal.SIGPROF, _raise)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    except SystemError as err:  # the timer fired while a compiled function was returning
        cause = err
        while cause is not None and not isinstance(cause, _Cap):  # possibly through several
            cause = cause.__cause__ or cause.__context__
        if cause is None:
            raise
        raise _Cap from None
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, old)


@dataclass
class _Setting:
    impl: str
    name: str  # "dt" or "rtol"
    value: float
    run: Callable[[], np.ndarray]  # → q on the 0.01 s grid, (n_grid, n)
    status: str = "ok"  # ok, dnf, diverged, failed
    note: str = ""
    times: list = field(default_factory=list)  # wall [s]
    cpu: list = field(default_factory=list)  # CPU time of the process [s]
    error: float = math.nan


def scenario(case: str, horizon: float):
    """The case's scenario over ``horizon`` (raises ScenarioError / ValueError if the preset
    does not validate for the law)."""
    from ...simulation.scenario.presets import preset

    name, kind, variant, _ = CASES[case]
    return preset(name, controller=kind, variant=variant, overrides={"simulation.horizon": horizon})


def _rk4(s, m: int):
    from ...simulation.simulate import simulate

    s = s.with_overrides({"simulation.dt": GRID / m, "simulation.stride": m})
    return lambda: simulate(s).q


def _switch(s, m: int):
    """``simulation.method = "switch"`` at dt = GRID / m; raises ScenarioError for a
    scenario the method does not serve."""
    from ...simulation.simulate import simulate

    s = s.with_overrides({"simulation.method": "switch", "simulation.dt": GRID / m, "simulation.stride": m})
    return lambda: simulate(s).q


def _na_ivp(s, method: str, rtol: float, atol: float | None = None, m: int = 10):
    """``simulation.method = "solve_ivp"``; dt = GRID / m sets its evaluation budget
    (:data:`neuroadapt.simulation.simulate.SOLVE_IVP_EVALUATIONS_PER_STEP` per step dt), not its steps."""
    from ...simulation.simulate import simulate

    s = s.with_overrides({"simulation.method": "solve_ivp", "simulation.ivp_method": method,
                          "simulation.rtol": rtol, "simulation.atol": rtol / 100 if atol is None else atol,
                          "simulation.dt": GRID / m, "simulation.stride": m,
                          "simulation.max_step": s.simulation.horizon})
    return lambda: simulate(s).q


def _scipy(rhs, x0, grid, n, method: str, rtol: float):
    from scipy.integrate import solve_ivp

    def run():
        sol = solve_ivp(rhs, (grid[0], grid[-1]), x0, method=method, t_eval=grid, rtol=rtol, atol=rtol / 100)
        if not sol.success or sol.y.shape[1] != grid.size:
            raise RuntimeError(sol.message)
        return sol.y[:n].T

    return run


def _control(rhs, x0, grid, n, rtol: float):
    import control as ct

    sys_ = ct.nlsys(lambda t, x, u, params: rhs(t, x), None, states=x0.size, inputs=0, outputs=x0.size,
                    name="closed_loop")

    def run():
        resp = ct.input_output_response(sys_, grid, 0, x0, solve_ivp_method="RK45",
                                        solve_ivp_kwargs={"rtol": rtol, "atol": rtol / 100})
        return np.asarray(resp.states)[:n].T

    return run


def _settings(case: str, s, cfg: dict, have_control: bool) -> list[_Setting]:
    from ...simulation.simulate import assemble

    n = s.plant.n
    grid = np.arange(round(s.simulation.horizon / GRID) + 1) * GRID
    from ...errors import ScenarioError

    out = [_Setting(NA_RK4, "dt", GRID / m, _rk4(s, m)) for m in cfg["rk4_m"]]
    try:
        out += [_Setting(NA_SWITCH, "dt", GRID / m, _switch(s, m)) for m in cfg["switch_m"]]
    except ScenarioError:  # a scenario the switch integrator does not serve
        pass
    for method in NA_IVP:
        out += [_Setting(f"neuroadapt solve_ivp {method}", "rtol", r, _na_ivp(s, method, r)) for r in cfg["rtols"]]
    base = CASES[case][3]
    if base is not None:
        rhs, x0 = _b.make_rhs(base), assemble(s).x0
        for method in SCIPY:
            out += [_Setting(f"scipy {method}", "rtol", r, _scipy(rhs, x0, grid, n, method, r))
                    for r in cfg["rtols"]]
        if have_control:
            out += [_Setting(CONTROL, "rtol", r, _control(rhs, x0, grid, n, r)) for r in cfg["rtols"]]
    return out


def _timed(st: _Setting, cap: float) -> np.ndarray | None:
    """One run of a setting under the cap; updates its status; returns q or None."""
    from ...errors import SimulationDiverged, SolverFailed

    t0, c0 = time.perf_counter(), time.process_time()
    repeats = 1
    try:
        with _capped(cap):
            q = st.run()
            wall = time.perf_counter() - t0
            if wall < SHORT_RUN:  # the process CPU clock may tick every 4 ms: time several runs
                repeats = 1 + math.ceil(SHORT_RUN / max(wall, 1e-6))
                for _ in range(repeats - 1):
                    st.run()
    except _Cap:
        st.status, st.note = "dnf", f"did not finish in {cap:g} s"
        return None
    except SolverFailed as err:  # first: a SolverFailed is a SimulationDiverged
        st.status, st.note = "failed", str(err).splitlines()[0][:300]
        return None
    except SimulationDiverged as err:  # a step too large for stability: a finer one may not be
        st.status, st.note = "diverged", str(err).splitlines()[0][:300]
        return None
    except RuntimeError as err:
        st.status, st.note = "failed", str(err).splitlines()[0][:300]
        return None
    wall, cpu = (time.perf_counter() - t0) / repeats, (time.process_time() - c0) / repeats
    if cpu > cap:  # where the timer could not stop it
        st.status, st.note = "dnf", f"did not finish in {cap:g} s"
        return None
    st.times.append(wall)
    st.cpu.append(cpu)
    return q


def _observed_order(settings: list[_Setting], floor: float, impl: str = NA_RK4) -> float | None:
    pts = [(math.log(st.value), math.log(st.error)) for st in settings
           if st.impl == impl and st.status == "ok" and st.error > 10 * floor]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def _bench_case(case: str, cfg: dict, have_control: bool, log) -> dict:
    from ...errors import SolverFailed

    s = scenario(case, cfg["horizon"])
    cap = cfg["cap"]
    log(f"  {case}: reference (RK4 dt = {GRID / cfg['ref_m']:.4g} s) and check (solve_ivp DOP853 rtol 1e-8)")
    t0 = time.perf_counter()
    q_ref = _rk4(s, cfg["ref_m"])()
    ref_s = time.perf_counter() - t0
    q_chk, check, t0 = None, CHECK, time.perf_counter()
    try:
        with _capped(cfg["check_cap"]):
            q_chk = _na_ivp(s, "DOP853", 1e-8, 1e-10, m=100)()
    except (_Cap, SolverFailed) as err:
        why = f"did not finish in {cfg['check_cap']:g} s" if isinstance(err, _Cap) else str(err).split(":")[0]
        check = f"RK4 at dt = {2 * GRID / cfg['ref_m']:.4g} s (self-convergence; {CHECK}: {why})"
        q_chk = _rk4(s, cfg["ref_m"] // 2)()
    chk_s = time.perf_counter() - t0
    agreement = float(np.max(np.abs(q_ref - q_chk)))
    log(f"  {case}: references agree to {agreement:.2e} rad ({ref_s:.3g} s; check {check}, {chk_s:.3g} s)")
    settings = _settings(case, s, cfg, have_control)
    impls = list(dict.fromkeys(st.impl for st in settings))
    for impl in impls:  # warm-up (compilation, imports) at the loosest setting, not timed
        first = next(st for st in settings if st.impl == impl)
        if impl.startswith("neuroadapt"):  # its kernels compile here on a cold cache: not capped
            with contextlib.suppress(Exception):
                first.run()
            continue
        with contextlib.suppress(Exception, _Cap), _capped(cap):
            first.run()
    for rep in range(cfg["reps"]):
        for impl in impls:  # the implementations take turns
            mine = [st for st in settings if st.impl == impl]
            for i, st in enumerate(mine):
                if st.status != "ok":
                    continue
                q = _timed(st, cap)
                if q is not None and rep == 0:
                    st.error = float(np.max(np.abs(q - q_ref)))
                if st.status in ("dnf", "failed"):  # tighter settings cost at least as much
                    for later in mine[i + 1:]:
                        if later.status == "ok":
                            later.status = st.status
                            later.note = (f"{st.note.split(' (')[0] if st.status == 'dnf' else 'failed'} "
                                          f"(not run: the looser {st.name} {st.value:.3g} did not finish)")
        log(f"  {case}: repetition {rep + 1}/{cfg['reps']} done")
    floor = 3 * agreement
    rows = []
    for st in settings:
        done = st.status == "ok" and st.times
        rows.append({"impl": st.impl, "setting": st.name, "value": st.value, "status": st.status,
                     "note": st.note, "median_s": statistics.median(st.times) if done else None,
                     "cpu_median_s": statistics.median(st.cpu) if done else None,
                     "runs_s": list(st.times), "cpu_runs_s": list(st.cpu),
                     "error_rad": st.error if st.status == "ok" else None,
                     "at_reference_floor": bool(st.status == "ok" and st.error <= floor)})
    return {"scenario": s.name, "horizon_s": cfg["horizon"], "reference": {
                "rk4_dt": GRID / cfg["ref_m"], "rk4_s": ref_s, "check": check,
                "check_s": chk_s, "agreement_rad": agreement},
            "observed_order_rk4": _observed_order(settings, agreement),
            "observed_order_switch": _observed_order(settings, agreement, NA_SWITCH), "impls": impls, "rows": rows,
            "resolved": {f"{t:g}": agreement <= t / 10 for t in TARGETS}, "cheapest": cheapest(rows, impls, _KEY[cfg["clock"]]),
            "cheapest_wall": cheapest(rows, impls, "median_s"), "cheapest_cpu": cheapest(rows, impls, "cpu_median_s")}


_KEY = {"cpu": "cpu_median_s", "wall": "median_s"}


def cheapest(rows: list[dict], impls: list[str], key: str = "cpu_median_s") -> dict:
    """For each target error: each implementation's cheapest median time (``key``: CPU
    ``cpu_median_s`` or wall ``median_s``) reaching it (None if no finished setting
    does), and its ratio to neuroadapt's cheapest."""
    out = {}
    for target in TARGETS:
        best = {}
        for impl in impls:
            ok = [r for r in rows if r["impl"] == impl and r["status"] == "ok" and r[key] is not None
                  and r["error_rad"] <= target]
            best[impl] = min(ok, key=lambda r: r[key]) if ok else None
        na = [b[key] for i, b in best.items() if i.startswith("neuroadapt") and b is not None]
        ref = min(na) if na else None
        out[f"{target:g}"] = {
            impl: None if b is None else {"median_s": b[key], "wall_s": b["median_s"],
                                          "setting": f"{b['setting']} {b['value']:.3g}", "error_rad": b["error_rad"],
                                          "ratio": b[key] / ref if ref else None}
            for impl, b in best.items()}
    return out


def run(short: bool = False, reps: int | None = None, cap: float | None = None,
        cases: tuple[str, ...] | None = None, log=None) -> dict:
    """Run the work-precision bench; the results as a dictionary (``results.json``).

    Raises
    ------
    Disagreement
        If the two references of a case differ by more than :data:`AGREEMENT`.
    """
    import importlib.util

    from ...errors import ScenarioError
    from ._machine import machine as _machine

    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    cfg = dict(SHORT if short else FULL)
    if reps is not None:
        cfg["reps"] = reps
    if cap is not None:
        cfg["cap"] = cap
    have_control = importlib.util.find_spec("control") is not None
    res = {"mode": "short" if short else "full", "settings": {k: list(v) if isinstance(v, tuple) else v
                                                              for k, v in cfg.items()},
           "machine": _machine(), "targets_rad": list(TARGETS), "agreement_limit_rad": AGREEMENT,
           "cases": {}, "skipped": {}}
    started = time.time()
    for case in cases or tuple(CASES):
        try:
            scenario(case, cfg["horizon"])
        except (ScenarioError, ValueError) as err:
            res["skipped"][case] = " ".join(str(err).split())[:300]
            log(f"  {case}: skipped ({res['skipped'][case]})")
            continue
        res["cases"][case] = r = _bench_case(case, cfg, have_control, log)
        if r["reference"]["check"] == CHECK and r["reference"]["agreement_rad"] > AGREEMENT:
            raise Disagreement(f"{case}: the references (RK4 dt {r['reference']['rk4_dt']:.3g} s, {r['reference']['check']}) "
                               f"differ by {r['reference']['agreement_rad']:.2e} rad > {AGREEMENT:g}")
    res["machine"]["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    res["wall_s"] = time.time() - started
    return res


_CLOCK = {"cpu": "CPU time of the process", "wall": "wall time"}


def _load(avg) -> str:
    return "n/a" if not avg else " / ".join(f"{x:.1f}" for x in avg)


def _fmt_s(x: float) -> str:
    return f"{x:.3g} s"


def markdown(res: dict) -> str:
    """The cheapest-time tables (one per case) and the reference agreements, as Markdown."""
    m = res["machine"]
    lines = [f"Work-precision bench ({res['mode']} mode, {res['settings']['horizon']:g} s horizons, median of "
             f"{res['settings']['reps']}, cap {res['settings']['cap']:g} s CPU per run; {m['cpu']}, {m['cores']} cores, "
             f"load average {_load(m.get('load_average_start'))} → {_load(m.get('load_average_end'))})", "",
             f"Each cell: the cheapest median {_CLOCK[res['settings']['clock']]} reaching the error (× neuroadapt's "
             "cheapest; the setting; the median wall time of that setting).", ""]
    for case, c in res["cases"].items():
        ref = c["reference"]
        p, ps = c["observed_order_rk4"], c.get("observed_order_switch")
        lines += [f"### {case} ({c['scenario']})", "",
                  f"Reference: RK4 dt = {ref['rk4_dt']:.4g} s; check {ref['check']}: agreement "
                  f"{ref['agreement_rad']:.2e} rad. RK4 observed order p = "
                  + (f"{p:.2f}" if p is not None else "n/a")
                  + (f"; switch observed order p = {ps:.2f}" if ps is not None else "") + ".", "",
                  "| implementation | " + " | ".join(f"ε ≤ {t:g} rad" for t in TARGETS) + " |",
                  "|---|" + "---|" * len(TARGETS)]
        for impl in c["impls"]:
            cells = []
            for t in TARGETS:
                b = c["cheapest"][f"{t:g}"][impl]
                if not c["resolved"][f"{t:g}"]:
                    cells.append("not resolved")
                elif b is None:
                    dnf = [r for r in c["rows"] if r["impl"] == impl and r["status"] == "dnf"]
                    cells.append(f"not reached ({dnf[0]['note'].split(' (')[0]} at {dnf[0]['setting']} "
                                 f"{dnf[0]['value']:.3g})" if dnf else "not reached")
                else:
                    ratio = f"{b['ratio']:.3g}×, " if b["ratio"] is not None else ""
                    cells.append(f"{_fmt_s(b['median_s'])} ({ratio}{b['setting']}; wall {_fmt_s(b['wall_s'])})")
            lines.append(f"| {impl} | " + " | ".join(cells) + " |")
        lines.append("")
    for case, why in res["skipped"].items():
        lines.append(f"- {case}: skipped: {why}")
    return "\n".join(lines).rstrip() + "\n"


def _csv_rows(res: dict) -> list[dict]:
    out = []
    for case, c in res["cases"].items():
        for r in c["rows"]:
            out.append({"case": case, "implementation": r["impl"], "setting": r["setting"], "value": r["value"],
                        "status": r["status"], "cpu_median_s": r["cpu_median_s"], "wall_median_s": r["median_s"],
                        "error_rad": r["error_rad"],
                        "at_reference_floor": r["at_reference_floor"], "note": r["note"],
                        "runs_s": " ".join(f"{x:.6g}" for x in r["runs_s"])})
    return out


def _cheapest_rows(res: dict) -> list[dict]:
    out = []
    for case, c in res["cases"].items():
        for impl in c["impls"]:
            row = {"case": case, "implementation": impl, "observed_order_rk4": c["observed_order_rk4"]}
            for t in TARGETS:
                b = c["cheapest"][f"{t:g}"][impl] if c["resolved"][f"{t:g}"] else None
                row[f"cpu_s_at_{t:g}"] = None if b is None else b["median_s"]
                row[f"wall_s_at_{t:g}"] = None if b is None else b["wall_s"]
                row[f"setting_at_{t:g}"] = None if b is None else b["setting"]
                row[f"ratio_at_{t:g}"] = None if b is None else b["ratio"]
            out.append(row)
    return out


def figure(res: dict):
    """The work-precision figure: per case, log error against log median time, one curve
    per implementation (the report palette); settings that did not finish are listed
    at the cap."""
    from matplotlib.figure import Figure

    from ...definitions.controllers import KINDS

    palette = [law.colour for law in KINDS.values()]  # the report palette: the laws' own colours
    impls = list(dict.fromkeys(i for c in res["cases"].values() for i in c["impls"]))
    colour = {impl: palette[k % len(palette)] for k, impl in enumerate(impls)}
    marker = {impl: "osD^v<>ph*"[k % 10] for k, impl in enumerate(impls)}
    cases = list(res["cases"])
    ncol = 2 if len(cases) > 1 else 1
    nrow = max(1, math.ceil(len(cases) / ncol))
    fig = Figure(figsize=(6.2 * ncol, 4.4 * nrow), layout="constrained")
    cap = res["settings"]["cap"]
    for k, case in enumerate(cases):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        c = res["cases"][case]
        for impl in c["impls"]:
            rows = [r for r in c["rows"] if r["impl"] == impl]
            ok = [r for r in rows if r["status"] == "ok" and r["error_rad"] and r["error_rad"] > 0]
            if ok:
                ax.loglog([r[_KEY[res["settings"]["clock"]]] for r in ok], [r["error_rad"] for r in ok], marker=marker[impl],
                          color=colour[impl], linestyle="--" if "solve_ivp" in impl else "-", label=impl,
                          markersize=4)
        for t in TARGETS:
            ax.axhline(t, color="#7f7f7f", linewidth=0.6, linestyle=":")
        ax.axvline(cap, color="#7f7f7f", linewidth=0.6, linestyle="-.")
        ax.axhspan(1e-16, 3 * c["reference"]["agreement_rad"], color="#7f7f7f", alpha=0.12, linewidth=0)
        ax.set_title(f"{case} ({c['scenario']}, {c['horizon_s']:g} s)", fontsize=10)
        ax.set_xlabel(f"{res['settings']['clock'].replace('cpu', 'CPU')} time, median [s]")
        ax.set_ylabel("max |q − q_ref| [rad]")
        lo = min((r["error_rad"] for r in c["rows"] if r["error_rad"]), default=1e-8)
        ax.set_ylim(max(lo / 3, 1e-10), None)
        ax.grid(True, which="major", linewidth=0.3)
        if k == 0 and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"Work-precision: error against time\n(targets dotted; cap {cap:g} s CPU per run dash-dotted; "
                 "shaded: below the references' agreement)", fontsize=9)
    return fig


def write(res: dict, folder: Path) -> list[str]:
    """Write results.json, settings.csv (every setting), cheapest.csv, cheapest.md and
    work_precision.png into ``folder``; returns the file names."""
    import csv

    folder = Path(folder)
    (folder / "results.json").write_text(json.dumps(res, indent=1) + "\n")
    for name, rows in (("settings.csv", _csv_rows(res)), ("cheapest.csv", _cheapest_rows(res))):
        with open(folder / name, "w", newline="") as f:
            if rows:
                w = csv.DictWriter(f, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)
    (folder / "cheapest.md").write_text(markdown(res))
    fig = figure(res)
    fig.savefig(folder / "work_precision.png", dpi=130)
    return ["results.json", "settings.csv", "cheapest.csv", "cheapest.md", "work_precision.png"]
