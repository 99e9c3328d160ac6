"""The closed loop specialised to one control law and one plant kind, so that a run
compiles only what its scenario needs.

The shipped loop (:mod:`.loop`) takes the law's code ``ckind`` and the plant kind as
run-time integers: compiling it compiles every law of :func:`.controllers.law` and every
plant (the chain's dynamics included) — about a minute on two cores for one run of
any law.  This module builds, for one pair (law code, plant kind), a copy of the
kernel modules in which those two numbers are constants, so that numba's dead-branch
pruning removes every branch of another law or plant before it is typed: what is not
reached is never compiled.

The copies are generated from the shipped sources (so every edit of a kernel flows
through), by a transformation of their syntax tree that changes no arithmetic:

- a module is copied if one of its ``@njit`` functions has a kind parameter
  (``ckind``, ``plant_kind``; ``kind`` in :mod:`.plants`);
- in such a function every read of a kind parameter becomes the constant, and an
  integer module constant compared in a condition (``plants.CHAIN``, ``MLNN``) becomes
  its value — numba prunes a branch whose condition compares two constants; the leading
  comparisons of constants in ``and`` / ``or`` are decided (``time_only = False``), since
  numba prunes a branch on a constant but not on a flag computed from one;
- a function that is not copied (below) is imported from the shipped module, so it is
  compiled (and cached) once for every specialisation;
- a *fact* of the scenario (:data:`FACTS`: the delay predictor's place in the actuator
  chain, the chain's length, the reference's kind, the deadzone profile's kind) is read by
  a kernel function of one packed array; in a loop for a scenario whose fact has one of
  the values that are folded (no predictor, no chain element, either reference kind, any
  profile kind), every call of that function becomes its value, so the branches of the
  other values are not compiled (the chain's elements and the predictor's kernels, the
  other reference and profile kinds);
- a function is copied if it has a kind parameter, reads a folded fact, or calls a
  function that is copied (so the copy of :func:`.loop.time_signals` calls the copies of
  the reference and width functions); a module without a copied function (:mod:`.chain`,
  …) is the shipped module itself.

The copies are written as real source files into the kernel cache folder
(:data:`neuroadapt._kernels.CACHE`, named after the hash of every kernel source, this
file's included), ``special/law<code>_plant<kind>_<continuous|sampled>_<facts>/``, and imported
as an ordinary package, so numba caches their compiled code on disk like the shipped
kernels' (beside them, in ``__pycache__``; a jitted function passed as an argument would
defeat that cache, and nothing is passed).  A file is written only when it is missing or
differs, so its timestamp — part of numba's cache key — stays put; once a folder is
complete (:data:`DONE`), later processes import it without generating anything.

The result of a run is bit for bit the shipped loop's: the same source, the
same operations, fewer branches.
"""

from __future__ import annotations

import ast
import functools
import importlib
import os
import sys
import tempfile
import types
from pathlib import Path

from . import _HERE, CACHE

#: The function giving a controller's sample period in steps (0: continuous), :mod:`.sampled`.
PERIOD_STEPS = "period_steps"
#: The facts of a scenario that a loop can be specialised to: name -> (module, function of
#: one packed array, that array (``"ap"`` the actuator, ``"rp"`` the reference), the values
#: that are folded).  A loop for a scenario whose fact has one of those values reads it as a
#: constant; any other value (a chain of some length, the predictor at some index) keeps
#: the call.
FACTS = {
    "predictor": ("predictor", "find", "ap", (-1,)),  # its index in the chain, -1: none
    "chain": ("actuators", "chain_length", "ap", (0,)),  # the number of chain elements
    "reference": ("references", "is_ppoly", "rp", (False, True)),  # piecewise polynomial, else sums of sines
    "deadzone": ("actuators", "profile_kind", "ap", (0, 1, 2, 3)),  # DZ_NONE … DZ_RANDOM
}
#: The loop for any scenario (no fact folded).
GENERAL: tuple = ()
#: The kind parameters: name -> "law" or "plant"; :mod:`.plants` calls its plant kind ``kind``.
KIND_PARAMS = {"ckind": "law", "plant_kind": "plant"}
_MODULE_KIND_PARAMS = {"plants": {"kind": "plant"}}

#: The file that marks a folder of copies complete (generation is skipped from then on:
#: the folder is named after the hash of every kernel source, this generator's included).
DONE = "generated.txt"

_SHIPPED = __name__.rpartition(".")[0]  # neuroadapt._kernels
_BUILT: dict[tuple[int, int, bool, tuple], types.ModuleType] = {}


def _modules() -> list[str]:
    """The kernel modules (dotted, relative to this package), parents before children."""
    out = []
    for path in sorted(_HERE.rglob("*.py")):
        rel = path.relative_to(_HERE).with_suffix("")
        if rel.name == "__init__":
            if rel.parent != Path("."):
                out.append(".".join(rel.parent.parts))
            continue
        if rel.as_posix() != "special":
            out.append(".".join(rel.parts))
    return sorted(out, key=lambda m: (m.count("."), m))


def _kind_params(module: str) -> dict[str, str]:
    return {**KIND_PARAMS, **_MODULE_KIND_PARAMS.get(module, {})}


def _is_kernel(fn: ast.FunctionDef) -> bool:
    """A top-level function decorated with numba's ``njit``."""
    for d in fn.decorator_list:
        target = d.func if isinstance(d, ast.Call) else d
        if isinstance(target, ast.Name) and target.id == "njit":
            return True
    return False


def _kinds_of(fn: ast.FunctionDef, params: dict[str, str]) -> dict[str, str]:
    names = [a.arg for a in fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs]
    return {p: params[p] for p in names if p in params}


def _parse(module: str) -> ast.Module:
    path = _HERE / Path(*module.split("."))
    return ast.parse((path / "__init__.py" if path.is_dir() else path.with_suffix(".py")).read_text())


def _fact_functions(facts: tuple) -> dict[int, object]:
    """id(shipped function) -> the constant its calls become in a loop of folded ``facts``."""
    out = {}
    for name, value in facts:
        module, fn, _, _ = FACTS[name]
        out[id(getattr(importlib.import_module(f"{_SHIPPED}.{module}"), fn))] = value
    return out


@functools.lru_cache(maxsize=None)
def _plan(sampled: bool, facts: tuple) -> dict[str, set[str]]:
    """The functions copied in a loop of (``sampled``, folded ``facts``): module -> names.

    A kernel function is copied if it has a kind parameter, if a call in it becomes a
    constant (a folded fact; ``period_steps`` in a continuous loop), or if it calls a
    copied function (to a fixed point, across modules)."""
    folding = _fact_functions(facts)
    period = id(getattr(importlib.import_module(f"{_SHIPPED}.sampled"), PERIOD_STEPS))
    folded = set(folding) | ({period} if not sampled else set())
    calls: dict[tuple[str, str], set[int]] = {}
    defined: dict[int, tuple[str, str]] = {}
    out: dict[str, set[str]] = {}
    with_kind: set[int] = set()
    for m in _modules():
        shipped = importlib.import_module(f"{_SHIPPED}.{m}")
        params = _kind_params(m)
        for node in _parse(m).body:
            if not (isinstance(node, ast.FunctionDef) and _is_kernel(node)):
                continue
            defined[id(getattr(shipped, node.name))] = (m, node.name)
            finder = _Specialise({}, shipped, _locals(node), False)
            calls[(m, node.name)] = {id(c) for c in map(finder._callee, (n.func for n in ast.walk(node)
                                                                         if isinstance(n, ast.Call))) if c is not None}
            if _kinds_of(node, params):
                with_kind.add(id(getattr(shipped, node.name)))
            if _kinds_of(node, params) or calls[(m, node.name)] & folded:
                out.setdefault(m, set()).add(node.name)
    grown = True
    while grown:
        grown = False
        copies = {id_ for id_, (m, name) in defined.items() if name in out.get(m, ())}
        for (m, name), callees in calls.items():
            if name not in out.get(m, ()) and callees & copies:
                out.setdefault(m, set()).add(name)
                grown = True
    for id_, (m, name) in defined.items():
        # a copy without a kind parameter would pass a kind of its own choosing to a copy
        # that reads the loop's: not specialisable
        if name in out.get(m, ()) and id_ not in with_kind and calls[(m, name)] & with_kind:
            raise RuntimeError(f"{m}.{name} calls a function with a kind parameter without having one: "
                               "it cannot be specialised")
    return out


def copied(sampled: bool = True, facts: tuple = GENERAL) -> list[str]:
    """The kernel modules that have a copied function in a loop of (``sampled``, folded
    ``facts``) (:func:`_plan`), parents before children."""
    plan = _plan(bool(sampled), tuple(facts))
    return [m for m in _modules() if m in plan]


class _Specialise(ast.NodeTransformer):
    """In a comparison: a kind parameter -> its constant, an integer module constant
    (``plants.CHAIN``, ``MLNN``) -> its value, so that both sides of a kind test are
    constants (the parameters stay variables elsewhere: the calls keep their types).
    In a continuous loop, a call of ``period_steps`` (the controller's sample period
    in steps, 0 for a continuous controller) -> 0; a call of a fact's function
    (:data:`FACTS`) folded in this loop -> the fact's value (``facts``: id of the
    shipped function -> value)."""

    def __init__(self, kinds: dict[str, int], shipped: types.ModuleType, local: set[str], continuous: bool,
                 facts: dict[int, object] | None = None):
        self.kinds = kinds
        self.shipped = shipped
        self.local = local
        self.continuous = continuous
        self.facts = facts or {}

    def visit_Call(self, node):
        self.generic_visit(node)
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)
        if self.continuous and name == PERIOD_STEPS:
            return ast.copy_location(ast.Constant(0), node)
        callee = self._callee(f)
        if callee is not None and id(callee) in self.facts:
            return ast.copy_location(ast.Constant(self.facts[id(callee)]), node)
        return node

    def _callee(self, f):
        """The shipped object a call's function (``name`` or ``module.name``) stands for, or None."""
        if isinstance(f, ast.Name) and f.id not in self.local:
            return getattr(self.shipped, f.id, None)
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id not in self.local:
            module = getattr(self.shipped, f.value.id, None)
            return getattr(module, f.attr, None) if isinstance(module, types.ModuleType) else None
        return None

    def _constant(self, node):
        """The integer a kind parameter or a module constant (``NAME``, ``module.NAME``)
        stands for, or None."""
        value = None
        if isinstance(node, ast.Name) and node.id in self.kinds:
            return self.kinds[node.id]
        if isinstance(node, ast.Name) and node.id not in self.local:
            value = getattr(self.shipped, node.id, None)
        elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
              and node.value.id not in self.local
              and isinstance(getattr(self.shipped, node.value.id, None), types.ModuleType)):
            value = getattr(getattr(self.shipped, node.value.id), node.attr, None)
        return value if type(value) is int else None

    def visit_Compare(self, node):
        self.generic_visit(node)
        operands = [node.left, *node.comparators]
        folded = []
        for o in operands:
            v = self._constant(o)
            folded.append(o if v is None else ast.copy_location(ast.Constant(v), o))
        node.left, node.comparators = folded[0], folded[1:]
        return node

    def visit_BoolOp(self, node):
        """``a and b`` / ``a or b`` whose leading operands compare two constants (a kind
        test, after :meth:`visit_Compare`): those are decided here as Python would
        (``True and rest`` is ``rest``, ``False and rest`` is False; the same for ``or``),
        so a flag such as ``time_only = ckind == OPEN_LOOP and …`` becomes the constant
        that numba prunes on (it prunes a branch on a constant, not on a flag computed
        from one)."""
        self.generic_visit(node)
        decides = isinstance(node.op, ast.Or)  # the operand value that decides the whole
        values = list(node.values)
        while values and _decided(values[0]) is not None:
            if _decided(values.pop(0)) == decides:
                return ast.copy_location(ast.Constant(decides), node)
        if not values:
            return ast.copy_location(ast.Constant(not decides), node)
        if len(values) == 1:
            return values[0]
        node.values = values
        return node


def _decided(node) -> bool | None:
    """The value of a comparison of two constants (``5 == 9``), else None."""
    if not (isinstance(node, ast.Compare) and len(node.ops) == 1 and isinstance(node.left, ast.Constant)
            and isinstance(node.comparators[0], ast.Constant)):
        return None
    a, b = node.left.value, node.comparators[0].value
    ops = {ast.Eq: a == b, ast.NotEq: a != b, ast.Lt: a < b, ast.LtE: a <= b, ast.Gt: a > b, ast.GtE: a >= b}
    return ops.get(type(node.ops[0]))


def _locals(fn: ast.FunctionDef) -> set[str]:
    names = {a.arg for a in fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs}
    for node in ast.walk(fn):
        if isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            names.add(node.id)
    return names


def variant(ap, rp) -> tuple:
    """The facts of the packed scenario (actuator ``ap``, reference ``rp``) that a loop can
    be specialised to: ``((name, value), …)`` in :data:`FACTS` order, the facts whose value
    is one of those folded (each fact's shipped function, run as Python: nothing is
    compiled).  The loop of these facts serves this scenario (and those with the same
    facts); :data:`GENERAL` serves any."""
    arrays = {"ap": ap, "rp": rp}
    out = []
    for name, (module, fn, arg, values) in FACTS.items():
        value = getattr(importlib.import_module(f"{_SHIPPED}.{module}"), fn).py_func(arrays[arg])
        value = type(values[0])(value)
        if value in values:
            out.append((name, value))
    return tuple(out)


def common(variants) -> tuple:
    """The facts of a loop that serves every scenario of ``variants`` (each a :func:`variant`):
    those they all share."""
    variants = list(variants)
    return tuple(f for f in variants[0] if all(f in v for v in variants[1:])) if variants else GENERAL


def source(module: str, law: int, plant: int, sampled: bool, facts: tuple = GENERAL) -> str:
    """The source of ``module``'s copy for (law code, plant kind, sampled controller, the
    scenario's folded facts :func:`variant`)."""
    values = {"law": law, "plant": plant}
    params = _kind_params(module)
    shipped = importlib.import_module(f"{_SHIPPED}.{module}")
    keep = _plan(bool(sampled), tuple(facts)).get(module, set())
    folding = _fact_functions(facts)
    tree = _parse(module)
    body = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and _is_kernel(node):
            if node.name not in keep:  # the shipped function itself (compiled once for all loops)
                body.append(ast.ImportFrom(module=shipped.__name__, names=[ast.alias(node.name)], level=0))
                continue
            kinds = _kinds_of(node, params)
            local = _locals(node)
            assigned = {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
            if assigned & kinds.keys():
                raise RuntimeError(f"{module}.{node.name} assigns its kind parameter {sorted(assigned & kinds.keys())}: "
                                   "it cannot be specialised")
            node = _Specialise({p: values[k] for p, k in kinds.items()}, shipped, local - kinds.keys(),
                               not sampled, folding).visit(node)
        body.append(node)
    tree.body = body
    ast.fix_missing_locations(tree)
    facts_text = ", ".join(f"{k} = {v!r}" for k, v in facts) or "no fact folded"
    head = (f"# Generated by {_SHIPPED}.special from {module.replace('.', '/')}.py for law code {law} on plant "
            f"kind {plant}, {'sampled' if sampled else 'continuous'} controller, {facts_text}; "
            "regenerated, never edited.\n")
    return head + ast.unparse(tree) + "\n"


def _write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` unless it holds it already (atomically; mode 0600)."""
    data = text.encode()
    try:
        if path.read_bytes() == data:
            return
    except OSError:
        pass
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


#: A folded fact's part of a loop's folder name (a deadzone profile kind k: ``dz<k>``).
_LABELS = {("predictor", -1): "nopredictor", ("chain", 0): "nochain", ("reference", False): "sines",
           ("reference", True): "ppoly"}


def _tag(law: int, plant: int, sampled: bool, facts: tuple = GENERAL) -> str:
    folded = "".join(f"_{_LABELS.get(f, f'dz{f[1]}')}" for f in facts)
    return f"law{law}_plant{plant}_{'sampled' if sampled else 'continuous'}{folded}".replace("-", "m")


def folder(law: int, plant: int, sampled: bool, facts: tuple = GENERAL) -> Path:
    """Where the copies for (law code, plant kind, sampled controller, folded facts) are written."""
    return Path(CACHE) / "special" / _tag(law, plant, sampled, facts)


def loop_for(law: int, plant: int, sampled: bool = True, facts: tuple = GENERAL) -> types.ModuleType:
    """The :mod:`.loop` that runs the law ``law`` (its code) on the plant kind ``plant``:
    ``integrate``, ``integrate_batch``, ``rhs_only``, ``steps`` and the constants,
    compiling only that law and that plant.  ``sampled=False``: for continuous
    controllers only (the sampled-data path is not compiled; a sampled controller's
    ``sp`` must not be passed to it).  ``facts``: the scenario's folded facts
    (:func:`variant`; :func:`common` for a batch), e.g. no delay predictor, no chain
    element: what the other values need is not compiled, and a scenario with other facts
    must not be passed to it.  :data:`GENERAL` serves every scenario."""
    key = (int(law), int(plant), bool(sampled), tuple(facts))
    if key in _BUILT:
        return _BUILT[key]
    root = folder(*key)
    pkg_name = f"{_SHIPPED}._special_{_tag(*key)}"
    done = root / DONE  # written last: the copies are complete (its text: the copied modules)
    try:
        todo = done.read_text().split()
    except OSError:
        todo = copied(key[2], key[3])
        for m in todo:
            _write(root / Path(*m.split(".")).with_suffix(".py"), source(m, *key))
        _write(done, "\n".join(todo) + "\n")
    packages = {m.rpartition(".")[0] for m in _modules() if "." in m}
    for p in sorted(packages):
        (root / Path(*p.split("."))).mkdir(mode=0o700, parents=True, exist_ok=True)
    pkg = types.ModuleType(pkg_name)
    pkg.__path__ = [str(root)]
    pkg.__package__ = pkg_name
    sys.modules[pkg_name] = pkg
    for p in sorted(packages):  # sub-packages (laws): empty package objects over their folder
        sub = types.ModuleType(f"{pkg_name}.{p}")
        sub.__path__ = [str(root / Path(*p.split(".")))]
        sub.__package__ = sub.__name__
        sys.modules[sub.__name__] = sub
        _attach(pkg_name, p, sub)
    for m in _modules():  # the modules that are not copied: the shipped ones
        if m not in todo and m not in packages:
            shipped = importlib.import_module(f"{_SHIPPED}.{m}")
            sys.modules[f"{pkg_name}.{m}"] = shipped
            _attach(pkg_name, m, shipped)
    for m in todo:
        _attach(pkg_name, m, importlib.import_module(f"{pkg_name}.{m}"))
    _BUILT[key] = sys.modules[f"{pkg_name}.loop"]
    return _BUILT[key]


def _attach(pkg_name: str, module: str, obj: types.ModuleType) -> None:
    parent, _, name = module.rpartition(".")
    setattr(sys.modules[f"{pkg_name}.{parent}" if parent else pkg_name], name, obj)


__all__ = ["FACTS", "GENERAL", "KIND_PARAMS", "PERIOD_STEPS", "common", "copied", "folder", "loop_for", "source",
           "variant"]
