"""A run compiles only what its scenario needs (``neuroadapt._kernels.special``).

One fresh process with an empty cache folder runs ``neuroadapt run`` on the cheapest
pair (PID on the one-link motor, continuous): the package functions it compiles
(counted by numba's compile events) belong to that law and plant only — no other law's
kernel, no chain dynamics, no sampled-data path — the command says it is compiling, and
the cache (generated loop included) lands in the ``NUMBA_CACHE_DIR`` the user set, which
stays as set.  A second process is served from that cache: nothing compiled, silent,
the same metrics.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import neuroadapt

SRC = str(Path(neuroadapt.__file__).resolve().parents[1])

PROBE = r"""
import atexit, json, os, sys
from pathlib import Path
import numba
from neuroadapt import _kernels
out = sys.argv[1]
atexit.register(lambda: Path(out).write_text(json.dumps(
    {"compiled": _kernels.compiled, "cache": _kernels.CACHE, "numba_config": numba.config.CACHE_DIR,
     "env": os.environ.get("NUMBA_CACHE_DIR")})))
sys.argv = ["neuroadapt", "run", "thesis-1link", "--controller", "pid", "--set", "simulation.horizon=0.002", "--json"]
from neuroadapt.faces.cli import main
main()
"""

NOTICE = "compiling kernels (once per installed version"


def _run(tmp: Path, nb: Path, name: str) -> tuple[dict, dict, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_") and k != "NEUROADAPT_CACHE_DIR"}
    env.update(PYTHONPATH=SRC, PYTHONDONTWRITEBYTECODE="1", NUMBA_CACHE_DIR=str(nb))
    p = subprocess.run([sys.executable, "-c", PROBE, str(tmp / name)], env=env, capture_output=True, text=True,
                       timeout=900, check=False)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads((tmp / name).read_text()), json.loads(p.stdout), p.stderr


def test_cold_run_compiles_only_its_law_and_plant(tmp_path):
    import neuroadapt as na
    from neuroadapt._kernels import special
    from neuroadapt._kernels.laws import pid
    from neuroadapt._kernels.plants import ONE_LINK
    from neuroadapt.simulation.simulate import assemble

    a = assemble(na.preset("thesis-1link", controller="pid"))
    tag = special._tag(pid.CODE, ONE_LINK, False, special.variant(a.ap, a.rp))

    nb = tmp_path / "numba-cache"
    nb.mkdir(mode=0o700)
    cold, metrics, err = _run(tmp_path, nb, "cold.json")
    assert cold["env"] == str(nb) and cold["numba_config"] == str(nb)  # left as the user set it
    assert Path(cold["cache"]).parent == nb  # the kernels (generated loop included) live there
    assert err.count(NOTICE) == 1 and cold["cache"] in err
    compiled = cold["compiled"]
    assert compiled, "a cold cache compiles"
    own = f"neuroadapt._kernels._special_{tag}."
    for name in compiled:
        module = name.rpartition(".")[0]
        assert module.startswith("neuroadapt._kernels."), name
        if module.startswith("neuroadapt._kernels._special_"):
            assert module.startswith(own), f"{name}: another law, plant or controller's loop"
        assert ".laws." not in module or module.endswith(".laws.pid"), f"{name}: another law's kernel"
        assert not module.endswith((".chain", ".sampled", ".sensors", ".spectral", ".symeig", ".predictor")), name
        # no actuator chain in this scenario: no chain element, no compensator
        assert not name.endswith((".chain_element", ".nn_dz", ".adaptive_dz_inverse", ".backlash", ".saturation")), name
    # the loop's entry and its steps, once each (no second compile for a literal argument type)
    assert compiled.count(own + "loop.integrate") == 1 and compiled.count(own + "loop.steps") == 1
    # the generic loop compiles ~170 functions (every law and plant); this pair needs a small part
    # (the law, the plant and the loop; the actuator chain's elements and the delay predictor
    # only for an actuator that has them)
    assert len(compiled) <= 25, compiled
    generated = Path(cold["cache"]) / "special" / tag
    assert (generated / "loop.py").is_file() and any((generated / "__pycache__").glob("*.nbi"))

    warm, again, err = _run(tmp_path, nb, "warm.json")
    assert warm["compiled"] == [] and NOTICE not in err  # served from the cache, silent
    assert again == metrics


def test_generated_source_keeps_only_its_branches():
    """The copy of the law dispatch compares constants, so numba prunes every other law;
    a function without a kind parameter is the shipped one, imported."""
    from neuroadapt._kernels import special
    from neuroadapt._kernels.laws import mlnn
    from neuroadapt._kernels.plants import CHAIN, TWO_LINK

    tree = ast.parse(special.source("controllers", mlnn.CODE, TWO_LINK, False))
    law = next(f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == "law")
    tests = [n.test for n in ast.walk(law) if isinstance(n, ast.If)]
    assert tests and all(isinstance(t, ast.Compare) and isinstance(t.left, ast.Constant)
                         and all(isinstance(c, ast.Constant) for c in t.comparators) for t in tests)
    taken = [t for t in tests if t.left.value == t.comparators[0].value]
    assert len(taken) == 1 and taken[0].left.value == mlnn.CODE
    plants = special.source("plants", mlnn.CODE, CHAIN, True)
    assert f"if {CHAIN} == {CHAIN}:" in plants and "def accel_into(kind" in plants
    loop = special.source("loop", mlnn.CODE, TWO_LINK, False)
    assert "from neuroadapt._kernels.loop import accumulate" in loop  # no kind parameter: shipped
    assert "m = 0\n" in loop and "m = sampled.period_steps(sp)" in special.source("loop", mlnn.CODE, TWO_LINK, True)


def test_a_loop_folds_the_facts_of_its_scenario():
    """A scenario's facts (:data:`special.FACTS`) are constants of its loop: without the delay
    predictor ``predictor.find`` is −1, without a chain element the chain's length is 0 (numba
    prunes what the other values need); a scenario with them gets a loop that keeps them, and
    a batch the loop of the facts all its scenarios share."""
    import neuroadapt as na
    from neuroadapt._kernels import special
    from neuroadapt._kernels.actuators import DZ_SINUSOIDAL
    from neuroadapt._kernels.laws import mlnn
    from neuroadapt._kernels.plants import TWO_LINK
    from neuroadapt.simulation.simulate import assemble

    s = na.preset("thesis-2link")
    facts = special.variant(assemble(s).ap, assemble(s).rp)
    assert facts == (("predictor", -1), ("chain", 0), ("reference", False), ("deadzone", DZ_SINUSOIDAL))
    without = special.source("loop", mlnn.CODE, TWO_LINK, False, facts)
    assert "pi = -1\n" in without and "predictor.find(" not in without
    assert "pi = predictor.find(ap)" in special.source("loop", mlnn.CODE, TWO_LINK, False)
    act = special.source("actuators", mlnn.CODE, TWO_LINK, False, facts)
    assert "n_el = 0\n" in act and f"kind = {DZ_SINUSOIDAL}\n" in act
    assert "actuators" in special.copied(False, facts) and "actuators" not in special.copied(False)
    # the functions the loop reaches through a copied one are copied too; the rest are the shipped ones
    loop = special.source("loop", mlnn.CODE, TWO_LINK, False, facts)
    assert "def time_signals(" in loop and "from neuroadapt._kernels.loop import copy_time_signals" in loop
    assert "from neuroadapt._kernels.actuators import chain_element" in act

    delayed = s.with_overrides({"simulation.dt": 1e-3, "actuator.deadzone.kind": "none", "actuator.inverse.enabled": False,
                                "actuator.chain": ["delay"], "actuator.delay.delay": 0.01,
                                "actuator.predictor.enabled": True})
    d = assemble(delayed)
    other = special.variant(d.ap, d.rp)
    assert ("predictor", -1) not in other and ("chain", 0) not in other and ("deadzone", 0) in other
    assert special._tag(mlnn.CODE, TWO_LINK, False, facts) != special._tag(mlnn.CODE, TWO_LINK, False, other)
    assert special.common([facts, other]) == (("reference", False),)
    assert special.common([facts, facts]) == facts
