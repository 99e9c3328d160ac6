"""The on-disk kernel cache: valid across processes, never stale.

A copy of the package runs in fresh processes with a private ``NEUROADAPT_CACHE_DIR``.
Signals, no timing: numba's dispatcher statistics (``stats.cache_hits`` /
``stats.cache_misses`` of the closed loop ``integrate``) and the results.

* second process: served from the cache (hits, no misses), same result;
* a changed gain (override, or a changed *default* in the configuration code): still
  served from the cache — gains are runtime arrays, not compile-time constants — and
  the result is the new gain's;
* a changed kernel source, even in a file that ``loop.py`` only imports
  (``references.py``): a new cache folder, everything recompiled, the new code's result.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import neuroadapt

SCRIPT = r"""
import json, sys
import neuroadapt as na
from neuroadapt.definitions import controllers as ctl
from neuroadapt.simulation import scenario as sc
from neuroadapt.simulation.simulate import assemble
from neuroadapt._kernels import cache_dir, special
from neuroadapt._kernels.laws import pid
from neuroadapt._kernels.plants import TWO_LINK
args = json.loads(sys.argv[1])
if args.get("kp_default"):  # the gain default changed in the configuration code
    ctl.PID.model_fields["kp"].default = args["kp_default"]
    ctl.PID.model_rebuild(force=True)
    sc.Scenario.model_rebuild(force=True)
over = {"simulation.horizon": 0.01, **args.get("overrides", {})}
s = na.preset("thesis-2link", controller="pid", overrides=over)
m = na.simulate(s).metrics
a = assemble(s)
st = special.loop_for(pid.CODE, TWO_LINK, False, special.variant(a.ap, a.rp)).integrate.stats  # the loop that ran
print(json.dumps({"hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values()),
                  "ise": m["ise"], "kp": s.controller.kp, "dir": str(cache_dir()), "file": na.__file__}))
"""

SMALL = r"""
import json, sys
import numpy as np
from neuroadapt._kernels import cache_dir, references
rp = np.array([1.0, 2.5, 1.2, 1.0, 0.0, 2.5, 1.2, 1.0, 0.0])
q, v, a = np.zeros(2), np.zeros(2), np.zeros(2)
references.evaluate(rp, 0.0, 2, q, v, a)
st = references.evaluate.stats
print(json.dumps({"hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values()),
                  "q": q.tolist(), "dir": str(cache_dir()), "file": references.__file__}))
"""


def _env(pkg_root: Path | None, cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(NEUROADAPT_CACHE_DIR=str(cache), PYTHONDONTWRITEBYTECODE="1")
    if pkg_root is not None:
        env["PYTHONPATH"] = str(pkg_root)
    return env


def _run(script: str, env: dict, args: dict | None = None) -> dict:
    p = subprocess.run([sys.executable, "-c", script, json.dumps(args or {})], env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def _replace(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert text.count(old) == 1, f"{old!r} not found once in {path.name}"
    path.write_text(text.replace(old, new))


def test_new_process_served_from_cache_and_gains_are_runtime(tmp_path):
    """A new process loads the closed loop from disk; new gains, new defaults: no recompile."""
    import neuroadapt as na
    from neuroadapt._kernels import cache_dir

    # make sure this process has compiled (or loaded) and saved the kernels, then give
    # the children a private copy of that cache: same sources, same folder name
    na.simulate(na.preset("thesis-2link", controller="pid", overrides={"simulation.horizon": 0.01}))
    shutil.copytree(cache_dir(), tmp_path / "cache" / cache_dir().name)
    env = _env(None, tmp_path / "cache")

    warm = _run(SCRIPT, env)
    assert warm["dir"] == str(tmp_path / "cache" / cache_dir().name)
    assert warm["hits"] >= 1 and warm["misses"] == 0

    gain = _run(SCRIPT, env, {"overrides": {"controller.kp": [30.0, 20.0]}})
    assert gain["hits"] >= 1 and gain["misses"] == 0
    assert gain["ise"] != warm["ise"]

    default = _run(SCRIPT, env, {"kp_default": [30.0, 20.0]})
    assert default["kp"] == [30.0, 20.0]
    assert default["hits"] >= 1 and default["misses"] == 0
    assert default["ise"] == gain["ise"]  # the new default's result, not the cached old one


def test_kernel_source_change_invalidates_cache(tmp_path):
    """Any kernel file's change (also one the function does not live in) recompiles."""
    src = Path(neuroadapt.__file__).resolve().parent
    root = tmp_path / "pkg"
    shutil.copytree(src, root / "neuroadapt", ignore=shutil.ignore_patterns("__pycache__"))
    env = _env(root, tmp_path / "cache")
    kernels = root / "neuroadapt" / "_kernels"

    cold = _run(SMALL, env)
    assert Path(cold["file"]).resolve().is_relative_to(root)  # the copy, not the installed package
    assert cold["misses"] >= 1 and cold["hits"] == 0
    warm = _run(SMALL, env)
    assert warm["hits"] >= 1 and warm["misses"] == 0 and warm["dir"] == cold["dir"]

    # numba alone keys a cached function on its own file; a change in plants.py must
    # still recompile references.evaluate (the cache folder is named by all sources)
    with open(kernels / "plants.py", "a") as f:
        f.write("\n# a change elsewhere\n")
    other = _run(SMALL, env)
    assert other["dir"] != warm["dir"]
    assert other["misses"] >= 1 and other["hits"] == 0
    assert other["q"] == warm["q"]

    # a change of behaviour is picked up, never served stale
    _replace(kernels / "references.py", "        a -= amp * w * w * s\n    return p, v, a\n",
             "        a -= amp * w * w * s\n    return p + 0.01, v, a\n")  # the sums of sines' joint()
    changed = _run(SMALL, env)
    assert changed["misses"] >= 1 and changed["hits"] == 0
    assert changed["q"] == [q + 0.01 for q in warm["q"]]
    again = _run(SMALL, env)
    assert again["hits"] >= 1 and again["misses"] == 0 and again["q"] == changed["q"]
