"""The closed loop for control laws registered from outside the package.

(It lives outside :mod:`neuroadapt._kernels` so that its source is not part of the
kernel cache's hash: the shipped kernels do not even recompile for it.)

The shipped loop (:mod:`.loop`, :mod:`.sampled`) dispatches on the law's code in
:func:`.controllers.law`, a plain jitted function served from numba's on-disk cache.  A
law whose kernel is not in this package (an *extension law*, ``CODE >= FIRST``) cannot
join that dispatch without changing the cached sources, and passing its kernel as an
argument would make every loop uncacheable (numba does not cache a function that takes
another jitted function).  So, once per process, per set of extension laws and per
plant kind and controller (continuous or sampled), this module builds a copy of the
loop kernels whose dispatch also reaches them:

- it starts from the loop specialised to the plant (:mod:`neuroadapt._kernels.special`)
  for the law's code, whose own dispatch then reaches no shipped law (it falls through
  to the open-loop source) and whose plant branches reach only that plant;
- ``law``: ``if ckind == CODE: r = ė + α e; return kernel(...)`` for every extension law,
  else that dispatch (inlined, as in the shipped loop);
- the source of that loop's :mod:`.sampled` and :mod:`.loop` executed into fresh module
  objects with ``cache=False``, their ``controllers`` (and the loop's ``sampled``)
  pointing at the new dispatch.  Only the functions that reach the dispatch are new
  (``sample``, ``advance``; ``rhs``, ``steps``, ``integrate``, ``rhs_only``,
  ``integrate_batch``); every other name is that loop's cached kernel.

Nothing of this runs for the shipped laws: :func:`loop_for` returns the loop specialised
to the law and plant (:mod:`neuroadapt._kernels.special`) for a code below ``FIRST``.
The new kernels compile on first use, uncached (see docs/performance.md for the cost).

An extension kernel has the calling convention of :func:`.controllers.law` without
``ckind``::

    @njit(_nrt=False)
    def law(plant_kind, pp, cp, t, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record) -> bool

with r already in ``sig[R]``; it writes τ to ``sig[TAU]`` (and f̂, f_rigid if it has an
estimate, returning True), its state derivatives to ``dxv[dxo:]``, and reads its
parameters from ``cp`` by the slots of its ``PARAMS`` (:mod:`.layout`).
"""

from __future__ import annotations

import types
from pathlib import Path

from ..._kernels import special
from ..._kernels.signals import E_DOT, E, R
from ._law import FIRST_EXTENSION_CODE

#: The first code of an extension law; the codes below are the shipped laws'.
FIRST = FIRST_EXTENSION_CODE

_KERNELS: dict[int, object] = {}  # code -> the law's jitted kernel
_BUILT: dict[frozenset, types.ModuleType] = {}

#: The functions of sampled.py and loop.py that reach the law dispatch (built anew); every
#: other function of those modules is the shipped one.
_FRESH = {"sampled": ("sample", "advance"),
          "loop": ("rhs", "steps", "integrate", "rhs_only", "integrate_batch")}


def add(code: int, kernel) -> None:
    """Make ``kernel`` the law of ``code`` (≥ :data:`FIRST`) in the extension loop."""
    if code < FIRST:
        raise ValueError(f"an extension law's CODE must be >= {FIRST} (the codes below are the shipped laws'), "
                         f"got {code}")
    if not hasattr(kernel, "py_func"):
        raise TypeError(f"the kernel of law code {code} must be a numba @njit function, got {kernel!r}")
    _KERNELS[code] = kernel


def remove(code: int) -> None:
    """Forget the extension law ``code`` (its loops stay built for a later same set)."""
    _KERNELS.pop(code, None)


def _dispatch(kernels: dict[int, object], shipped_law):
    """The ``law`` dispatch over ``kernels`` (code -> kernel), else ``shipped_law``."""
    from numba import njit

    lines = ["def law(ckind, plant_kind, pp, cp, t, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record):"]
    env = {"shipped_law": shipped_law, "R": R, "E": E, "E_DOT": E_DOT}
    for code, k in sorted(kernels.items()):
        env[f"law_{code}"] = k
        lines += [f"    if ckind == {code}:",
                  "        alpha = cp[0]",
                  "        for j in range(sig.shape[1]):",
                  "            sig[R, j] = sig[E_DOT, j] + alpha * sig[E, j]",
                  f"        return law_{code}(plant_kind, pp, cp, t, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record)"]
    lines.append("    return shipped_law(ckind, plant_kind, pp, cp, t, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record)")
    exec(compile("\n".join(lines), "<neuroadapt extension dispatch>", "exec"), env)
    return njit(_nrt=False, inline="always")(env["law"])


def _fresh(name: str, base: types.ModuleType, **deps: types.ModuleType) -> types.ModuleType:
    """The kernels of ``base`` (a module of a specialised loop, :mod:`.special`) anew,
    uncached, with the module globals ``deps`` replaced; only the functions of
    :data:`_FRESH` are new."""
    source = Path(base.__file__).read_text().replace("cache=True", "cache=False")
    mod = types.ModuleType(f"{base.__package__}._extension_{name}")
    mod.__package__ = base.__package__  # its relative imports are that loop's kernel modules
    exec(compile(source, f"<neuroadapt extension {name}.py>", "exec"), mod.__dict__)
    for attr, value in vars(base).items():
        if hasattr(value, "py_func") and attr not in _FRESH[name]:
            setattr(mod, attr, value)
    for attr, value in deps.items():
        setattr(mod, attr, value)
    return mod


def loop_for(code: int, plant: int, sampled: bool = True, facts: tuple = special.GENERAL) -> types.ModuleType:
    """The loop kernels (``integrate``, ``integrate_batch``, ``rhs_only``, ``steps``, the
    constants of :mod:`.loop`) that run the law ``code`` on the plant kind ``plant``: for
    a shipped law the loop specialised to that law, plant, (``sampled``) controller and
    the scenario's folded ``facts`` (:func:`.special.variant`: no delay predictor, no chain
    element, …; :func:`.special.loop_for`, which compiles nothing else)."""
    if code < FIRST:
        return special.loop_for(code, plant, sampled, facts)
    if code not in _KERNELS:
        raise KeyError(f"no extension law of code {code} is registered")
    key = (frozenset(_KERNELS.items()), int(plant), bool(sampled), tuple(facts))
    if key not in _BUILT:
        # the loop specialised to this plant, for a code no shipped law has: its dispatch
        # and its plant branches reach no other law or plant (nothing else compiles)
        base = special.loop_for(code, plant, sampled, facts)
        ctl = types.ModuleType(f"{base.__package__}._extension_controllers")
        ctl.__dict__.update({k: v for k, v in vars(base.controllers).items() if not k.startswith("__")})
        ctl.law = _dispatch(dict(_KERNELS), base.controllers.law)
        smp = _fresh("sampled", base.sampled, controllers=ctl)
        _BUILT[key] = _fresh("loop", base, controllers=ctl, sampled=smp)
    return _BUILT[key]


__all__ = ["FIRST", "add", "loop_for"]
