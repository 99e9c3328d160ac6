"""The kernels compiled without reference counting (``_nrt=False``) neither leak nor free
too early: over whole runs of every law, the sampled-data and hardware paths, a batch and
the solve_ivp path, numba's runtime frees exactly what it allocated.

A fresh process with ``NUMBA_NRT_STATS=1`` (runtime counters only: the cached kernels are
the same) counts allocations and frees of the compiled code over a second pass of the
same runs (the first makes numba's one-time allocations).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"

SCRIPT = r"""
import gc, json, sys
from numba.core.runtime import rtsys
import neuroadapt as na
from neuroadapt.simulation.scenario.schema import Scenario

def short(s, **extra):
    return s.with_overrides({"simulation.horizon": 0.02, **extra})

base = na.preset("thesis-2link", overrides={"simulation.horizon": 0.02})
runs = []
for kind, variant in [("pid", None), ("state_feedback", None), ("adaptive", None), ("composite", None),
                      ("slnn", "thesis"), ("slnn", "corrected"), ("mlnn", "thesis"), ("mlnn", "corrected")]:
    plant = "one_link" if kind == "state_feedback" else "two_link"
    name = "thesis-1link" if plant == "one_link" else "thesis-2link"
    runs.append(na.preset(name, controller=kind, variant=variant, overrides={"simulation.horizon": 0.02}))
runs.append(short(Scenario.from_toml(sys.argv[1])))  # sampled controller, sensors, actuator chain
runs.append(short(base, **{"simulation.method": "solve_ivp"}))


def all_runs():
    for s in runs:
        na.simulate(s)
    na.simulate_batch(runs[:3] + runs[-3:-1])
    gc.collect()


all_runs()  # the first pass loads the kernels and makes numba's one-time allocations
s0 = rtsys.get_allocation_stats()
all_runs()
s1 = rtsys.get_allocation_stats()
print(json.dumps({"alloc": s1.alloc - s0.alloc, "free": s1.free - s0.free,
                  "mi_alloc": s1.mi_alloc - s0.mi_alloc, "mi_free": s1.mi_free - s0.mi_free}))
"""


def test_no_leak_and_no_early_free():
    env = dict(os.environ, NUMBA_NRT_STATS="1")
    p = subprocess.run([sys.executable, "-c", SCRIPT, str(EXAMPLES / "hardware-like.toml")], env=env,
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    st = json.loads(p.stdout.strip().splitlines()[-1])
    assert st["alloc"] > 20  # the runs did allocate (their work arrays): the count is live
    assert st["alloc"] == st["free"]
    assert st["mi_alloc"] == st["mi_free"]
