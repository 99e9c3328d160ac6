"""The cost of a controller written in Python (``controller.kind = "python"``), per call.

``python -m neuroadapt.studies.bench.python_law [--reps 5] [--horizon 2]`` times, interleaved
(A B C A B C …, medians of ``reps`` ≥ 5 after one warm-up), on the thesis two-link arm
and the Panda-class arm (``panda-track``), at ``controller.period`` = 1e-3 s (10 fine
steps dt = 1e-4 per call) and = dt (a call every step):

* ``compiled`` — the built-in sampled ``pid`` at that period (the compiled loop);
* ``python-zero`` — a Python law returning a constant torque: the cost of the sample
  loop itself (sensor read, copies of the five vectors, the check of τ, one call of the
  compiled steps per sample; :mod:`neuroadapt.simulation.python_loop`);
* ``python-pid`` — the same PID written in numpy (integral as the state), which gives
  the built-in's run to 1e-12 (tests/test_python_law.py).

The cost per call beyond the compiled loop is (T(python) − T(compiled)) / calls, in µs,
with T the CPU time of the process over the :func:`neuroadapt.simulate` call
(``time.process_time``; on a shared machine wall time mostly measures the other
processes) and, in ``wall``, the same from :func:`neuroadapt.simulate`'s own
``info["wall_time_s"]`` (the time loop alone).  The scenario's assembly is the same in
every variant and cancels in the difference.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

CASES = {"thesis-2link": {"controller": "pid"}, "panda-track": {}}
PERIODS = (1e-3, 1e-4)


def _zero(n):
    tau = np.zeros(n)

    def zero(t, q, qd, q_d, qd_d, qdd_d, state):
        return tau
    return zero


def _pid(s):
    c = s.controller
    kp, ki, kd, Ts = np.array(c.kp), np.array(c.ki), np.array(c.kd), c.period

    def pid(t, q, qd, q_d, qd_d, qdd_d, integral):
        e = q - q_d
        return -(kp * e + ki * integral + kd * (qd - qd_d)), integral + Ts * e
    return pid


def measure(reps: int = 5, horizon: float = 2.0) -> list[dict]:
    """One row per (preset, period): calls, median wall times [s] and µs per call."""
    from ...simulation.scenario.presets import preset
    from ...simulation.simulate import simulate

    rows = []
    for name, extra in CASES.items():
        for period in PERIODS:
            s = preset(name, **extra, overrides={"simulation.horizon": horizon, "controller.period": period})
            py = {"python-zero": _zero(s.plant.n), "python-pid": _pid(s)}
            runs = {"compiled": s}
            runs.update({k: s.with_overrides({"controller.kind": "python", "controller.callable": f,
                                              "controller.state0": [0.0] * s.plant.n}) for k, f in py.items()})
            cpu: dict[str, list[float]] = {k: [] for k in runs}
            wall: dict[str, list[float]] = {k: [] for k in runs}
            for rep in range(reps + 1):
                for k, sc in runs.items():
                    t0 = time.process_time()
                    res = simulate(sc)
                    if rep:  # the first round warms up (loads the kernels)
                        cpu[k].append(time.process_time() - t0)
                        wall[k].append(res.info["wall_time_s"])
            calls = s.simulation.n_steps // round(period / s.simulation.dt) + 1
            mc = {k: statistics.median(v) for k, v in cpu.items()}
            mw = {k: statistics.median(v) for k, v in wall.items()}
            rows.append({"preset": name, "n": s.plant.n, "period": period, "calls": calls,
                         "steps": s.simulation.n_steps, "cpu_s": mc, "wall_s": mw,
                         "us_per_call": {k: (mc[k] - mc["compiled"]) / calls * 1e6 for k in py},
                         "us_per_call_wall": {k: (mw[k] - mw["compiled"]) / calls * 1e6 for k in py}})
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m neuroadapt.studies.bench.python_law", description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=5, help="timed repetitions (default 5, at least 5)")
    p.add_argument("--horizon", type=float, default=2.0, help="simulated time per run [s] (default 2)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    a = p.parse_args(argv)
    if a.reps < 5:
        p.error("--reps must be at least 5 (medians of at least five)")
    rows = measure(a.reps, a.horizon)
    if a.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("CPU time [s] (medians), µs per call beyond the compiled loop (wall time in brackets)")
    print(f"{'preset':14s} {'period':>7s} {'calls':>6s} {'compiled':>9s} {'py-zero':>9s} {'py-pid':>9s}"
          f" {'µs/call zero':>16s} {'µs/call pid':>16s}")
    for r in rows:
        w, c, cw = r["cpu_s"], r["us_per_call"], r["us_per_call_wall"]
        print(f"{r['preset']:14s} {r['period']:7.0e} {r['calls']:6d} {w['compiled']:8.3f}s {w['python-zero']:8.3f}s "
              f"{w['python-pid']:8.3f}s {c['python-zero']:7.1f} [{cw['python-zero']:6.1f}] "
              f"{c['python-pid']:7.1f} [{cw['python-pid']:6.1f}]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
