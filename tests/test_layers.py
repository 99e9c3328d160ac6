"""The package's layers: every import of ``neuroadapt`` runs downwards, and no module imports itself
back through others.

A static check (the source is parsed, nothing imported): every ``import`` / ``from … import``
of a ``neuroadapt`` module, at module level, inside functions and under ``if TYPE_CHECKING:``,
goes from a module to one of the same or a lower layer of :data:`LAYERS`; and the modules'
import graph (without the type-only imports, which never run, and without the documented
delegates of :data:`DELEGATES`) has no cycle.  Each import is a test case, named after it.

The layers, lowest first:

0. foundations: errors, configuration, extras, version, number formatting, bounded file reading, and the compiled
   kernels (below every layer);
1. definitions: plant models, actuators, sensors, references, control laws;
2. simulation: the scenario, the closed loop, its results and their files, metrics;
3. studies: comparison, effort matching, sampling, reproduction, sweeps, tuning, benchmarks,
   and the output folders they write;
4. faces: plots, animation, reports, the command line, the generated docs, and the public API
   (``neuroadapt/__init__.py``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "neuroadapt"

FOUNDATIONS, DEFINITIONS, SIMULATION, STUDIES, FACES = range(5)
NAMES = ("foundations", "definitions", "simulation", "studies", "faces")

# --- layer map (rewritten by the relayout script when the modules move into folders) ---
#: Module (or package: it covers its submodules) → layer; the longest matching name decides.
LAYERS: dict[str, int] = {
    "neuroadapt": FACES, "neuroadapt.__main__": FACES,
    "neuroadapt.errors": FOUNDATIONS, "neuroadapt._config": FOUNDATIONS, "neuroadapt._extras": FOUNDATIONS,
    "neuroadapt._version": FOUNDATIONS, "neuroadapt._format": FOUNDATIONS, "neuroadapt._files": FOUNDATIONS,
    "neuroadapt._kernels": FOUNDATIONS,
    "neuroadapt.definitions": DEFINITIONS,
    "neuroadapt.simulation": SIMULATION,
    "neuroadapt.studies": STUDIES,
    "neuroadapt.faces": FACES,
}

#: The documented delegates upwards: (module, function, imported module).  A result object's
#: ``plot()`` draws it (a face), and a study module called as a function
#: (``neuroadapt.sweep(...)``) runs the public API function that also writes the report.
DELEGATES: set[tuple[str, str, str]] = {
    ("neuroadapt.simulation.results", "Result.plot", "neuroadapt.faces.plots"),
    ("neuroadapt.studies.sweep", "_call", "neuroadapt.faces.api"),
    ("neuroadapt.studies.tune", "_call", "neuroadapt.faces.api"),
}
# --- end of layer map ---


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def layer(module: str) -> int | None:
    name = module
    while name:
        if name in LAYERS:
            return LAYERS[name]
        name = name.rpartition(".")[0]
    return None


def _owner(target: str) -> str:
    """The module an imported dotted name lives in (``neuroadapt.simulation.scenario.Scenario`` → ``neuroadapt.simulation.scenario``)."""
    while target not in MODULES and "." in target:
        target = target.rpartition(".")[0]
    return target


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imports(module: str, path: Path) -> list[tuple[str, int, str, bool]]:
    """Every import of ``neuroadapt`` in one module: (imported module, line, enclosing function, type-only)."""
    is_pkg = path.name == "__init__.py"
    found: list[tuple[str, int, str, bool]] = []

    def targets(node) -> list[str]:
        if isinstance(node, ast.Import):
            return [a.name for a in node.names if a.name.split(".")[0] == "neuroadapt"]
        if node.level:
            pkg = module.split(".") if is_pkg else module.split(".")[:-1]
            pkg = pkg[: len(pkg) - node.level + 1]
            base = ".".join(pkg + ([node.module] if node.module else []))
        else:
            base = node.module or ""
            if base.split(".")[0] != "neuroadapt":
                return []
        return [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]

    def walk(node, scope: list[str], type_only: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                for t in targets(child):
                    found.append((_owner(t), child.lineno, ".".join(scope), type_only))
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                walk(child, [*scope, child.name], type_only)
            elif isinstance(child, ast.If) and _is_type_checking(child.test):
                for sub in child.body:
                    walk(ast.Module(body=[sub], type_ignores=[]), scope, True)
                for sub in child.orelse:
                    walk(ast.Module(body=[sub], type_ignores=[]), scope, type_only)
            else:
                walk(child, scope, type_only)

    walk(ast.parse(path.read_text(encoding="utf-8"), str(path)), [], False)
    return [f for f in found if f[0] != module]


EDGES = [(m, *imp) for m, p in MODULES.items() for imp in imports(m, p)]


def _id(edge) -> str:
    m, target, line, scope, type_only = edge
    return f"{m}:{line}{'(' + scope + ')' if scope else ''}->{target}{'[type]' if type_only else ''}"


def test_every_module_has_a_layer():
    missing = [m for m in MODULES if layer(m) is None]
    assert not missing, f"modules without a layer in tests/test_layers.py LAYERS: {missing}"


@pytest.mark.parametrize("edge", EDGES, ids=_id)
def test_import_runs_downwards(edge):
    module, target, line, scope, _ = edge
    a, b = layer(module), layer(target)
    if a is None or b is None or (module, scope, target) in DELEGATES:
        return  # unmapped modules fail test_every_module_has_a_layer
    assert b <= a, (f"{MODULES[module].relative_to(SRC)}:{line}{' in ' + scope if scope else ''}: "
                    f"{module} ({NAMES[a]}) imports {target} ({NAMES[b]}), a higher layer")


def test_delegates_exist():
    """The documented delegates are where they are said to be (a stale entry would excuse nothing)."""
    present = {(m, scope, t) for m, t, _, scope, _ in EDGES}
    assert DELEGATES <= present, DELEGATES - present


def _graph() -> dict[str, set[str]]:
    g: dict[str, set[str]] = {m: set() for m in MODULES}
    for m, t, _, scope, type_only in EDGES:
        if not type_only and (m, scope, t) not in DELEGATES and t in g:
            g[m].add(t)
    return g


def _cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_import_cycle(module):
    g = _graph()
    for comp in _cycles(g):
        if module in comp:
            inner = sorted(f"{m} -> {t}" for m in comp for t in g[m] if t in comp)
            pytest.fail(f"{module} is in an import cycle: {', '.join(inner)}")


def test_the_check_finds_an_upward_import_and_a_cycle():
    """The checker itself: a kernel importing a face is upward, and a two-module loop is a cycle."""
    assert layer("neuroadapt._kernels.loop") < layer("neuroadapt.faces.cli._common")
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
