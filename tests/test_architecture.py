"""The package's architecture, read from its source: layers, no circles, no private reach.

The import graph is built from the abstract syntax trees of every module of
``crane_lti`` (top-level and function-local imports alike), so the test needs no import
of the package and fails on a new edge that breaks a rule.
"""

from __future__ import annotations

import ast
import importlib
from collections import defaultdict
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "crane_lti"

#: The layers, bottom first, written once: a module may import from its own layer and
#: from the layers below it, never from above. A name is a top-level module or a folder.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "checks", "cache", "params", "uncertainty", "outputs"),
    ("models",),
    ("plotting",),
    ("analysis",),
    ("controllers",),
    ("simulation",),
    ("validation",),
    ("cases",),
    ("report",),
    ("cli", "__init__"),
)

#: Third-party modules a function may import where it needs them, with the reason.
DEFERRED_IMPORTS: dict[str, str] = {
    "cvxpy": "about 1 s to import; only the LMI designs need it",
    "osqp": "only MPC needs it",
    "distributed": "optional extra [cluster] (dask.distributed)",
    "matplotlib.animation": "only animations need it",
    "PIL": "only GIF animations need it (Pillow)",
    "pyarrow": "optional extra [parquet]: only an operability study's runs.parquet needs it",
}

MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 800


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES: dict[str, Path] = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
TREES: dict[str, ast.Module] = {m: ast.parse(p.read_text()) for m, p in MODULES.items()}


def _absolute(module: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    is_package = MODULES[module].name == "__init__.py"
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: str):
    """``(target module, imported name or None, node, is_local)`` of every import."""
    tree = TREES[module]
    top_level = set()
    for node in tree.body:
        for sub in ast.walk(node):
            top_level.add(id(sub))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            top_level -= {id(s) for s in ast.walk(node)}
    for node in ast.walk(tree):
        local = id(node) not in top_level
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None, node, local
        elif isinstance(node, ast.ImportFrom):
            target = _absolute(module, node)
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in MODULES:
                    yield sub, None, node, local
                else:
                    yield target, alias.name, node, local


def _graph() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = defaultdict(set)
    for module in MODULES:
        for target, _, _, _ in _imports(module):
            if target in MODULES and target != module:
                edges[module].add(target)
    return edges


def _layer(module: str) -> int:
    parts = module.split(".")
    key = parts[1] if len(parts) > 1 else "__init__"
    for i, names in enumerate(LAYERS):
        if key in names:
            return i
    raise AssertionError(f"{module}: its folder or file {key!r} is in no layer of LAYERS")


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in MODULES:
        if v not in index:
            visit(v)
    return found


def test_every_module_is_in_a_layer():
    assert len(MODULES) > 50
    for module in MODULES:
        _layer(module)


def test_no_import_circles():
    assert _cycles(_graph()) == []


def test_the_cycle_finder_finds_a_planted_circle():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    global MODULES
    saved = MODULES
    MODULES = dict.fromkeys(("a", "b", "c", "d"), Path("x.py"))
    try:
        assert _cycles(edges) == [["a", "b", "c"]]
    finally:
        MODULES = saved


def test_each_module_imports_only_from_its_layer_or_below():
    bad = [f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
           for m, targets in _graph().items() for t in targets if _layer(t) > _layer(m)]
    assert bad == []


def test_no_private_name_is_imported_across_modules():
    bad = []
    for module in MODULES:
        for target, name, node, _ in _imports(module):
            if (name and name.startswith("_") and not name.startswith("__")
                    and target.startswith("crane_lti")):
                bad.append(f"{module}:{node.lineno} imports {name} from {target}")
    assert bad == []


def test_names_used_across_subpackages_are_public():
    """A name imported from another subpackage is in its module's ``__all__``."""
    bad = []
    for module in MODULES:
        home = module.split(".")[:2]
        for target, name, node, _ in _imports(module):
            if not name or name == "*" or not target.startswith("crane_lti.") \
                    or target not in MODULES:
                continue
            if target.split(".")[:2] == home or MODULES[target].name == "__init__.py":
                continue
            if name not in importlib.import_module(target).__all__:
                bad.append(f"{module}:{node.lineno} imports {name} from {target}")
    assert bad == []


def test_function_local_imports_only_for_deferred_dependencies():
    bad = []
    for module in MODULES:
        for target, _, node, local in _imports(module):
            root = target.split(".")[0]
            if local and target not in DEFERRED_IMPORTS and root not in DEFERRED_IMPORTS:
                bad.append(f"{module}:{node.lineno} imports {target} inside a function")
    assert bad == []


def test_every_module_declares_all_and_the_face_is_built_from_them():
    import crane_lti

    missing = [m for m, tree in TREES.items()
               if not any(getattr(t, "id", None) == "__all__"
                          for n in tree.body if isinstance(n, ast.Assign | ast.AnnAssign)
                          for t in (n.targets if isinstance(n, ast.Assign) else [n.target]))]
    assert missing == []
    assert len(crane_lti.__all__) == len(set(crane_lti.__all__))
    for name in crane_lti.__all__:
        obj = getattr(crane_lti, name)
        home = getattr(obj, "__module__", None)
        if home and home.startswith("crane_lti.") and not home.startswith("crane_lti.report"):
            # a class or function on the face is in its defining module's __all__
            mod = importlib.import_module(home)
            if hasattr(mod, "__all__") and name == getattr(obj, "__name__", name):
                assert name in mod.__all__, (name, home)


def test_import_crane_lti_does_not_import_the_report():
    import subprocess
    import sys

    code = ("import sys, crane_lti; "
            "print(sorted(m for m in sys.modules if m.startswith(('crane_lti.report', "
            "'crane_lti.cases.compensation', 'crane_lti.cli'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def _function_lengths():
    for module, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                body = node.body
                first = body[0]
                if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                        and isinstance(first.value.value, str) and len(body) > 1):
                    first = body[1]  # the docstring does not count
                yield module, node, node.end_lineno - first.lineno + 1


#: Functions allowed over MAX_FUNCTION_LINES, with the reason.
LONG_FUNCTIONS: dict[str, str] = {
    "crane_lti.simulation.loop.run": (
        "the numba integrator loop template: one compiled function (step control, dense "
        "output, envelope guard in one loop without Python); numba compiles it as one unit"),
}


def test_no_function_body_is_longer_than_a_screen():
    long = [f"{m}.{node.name} ({n} lines)" for m, node, n in _function_lengths()
            if n > MAX_FUNCTION_LINES and f"{m}.{node.name}" not in LONG_FUNCTIONS]
    assert long == []


def test_no_module_is_longer_than_800_lines():
    long = [f"{m} ({len(p.read_text().splitlines())} lines)" for m, p in MODULES.items()
            if len(p.read_text().splitlines()) > MAX_MODULE_LINES]
    assert long == []


@pytest.mark.parametrize("module", ["crane_lti.models", "crane_lti.analysis",
                                    "crane_lti.controllers", "crane_lti.simulation",
                                    "crane_lti.validation", "crane_lti.cases"])
def test_each_subpackage_face_is_its_modules_all(module):
    pkg = importlib.import_module(module)
    stars = [n.module for n in TREES[module].body
             if isinstance(n, ast.ImportFrom) and any(a.name == "*" for a in n.names)]
    assert stars, f"{module} builds no face from its modules"
    expected = [name for m in stars for name in importlib.import_module(m).__all__]
    assert sorted(pkg.__all__) == sorted(expected)
    assert len(set(pkg.__all__)) == len(pkg.__all__)
    for name in pkg.__all__:
        assert hasattr(pkg, name), f"{module}.__all__ names {name}, which it lacks"


def test_the_documented_layers_are_the_tested_ones():
    """docs/architecture.md's layer table is LAYERS, row for row."""
    text = (PACKAGE.parent / "docs" / "architecture.md").read_text()
    rows = [line for line in text.splitlines()
            if line.startswith("| ") and line.split("|")[1].strip().isdigit()]
    documented = [tuple(name.strip(" `") for name in row.split("|")[2].split(","))
                  for row in rows]
    assert documented == [tuple(names) for names in LAYERS]
