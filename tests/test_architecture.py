"""The import structure of the package: no cycles among its modules, and the layers import downwards.

The graph is read from the source with `ast` (nothing is imported), with every
``import rubdyn...`` and ``from rubdyn... import ...`` of a module, at module
level and inside functions alike: a function-level import that closes a cycle
still ties the two modules together.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import rubdyn

PACKAGE_DIR = Path(rubdyn.__file__).resolve().parent

#: what each layer may not import (the layer's own modules always may)
LAYERS = ("config", "model", "timeint", "hb", "analysis", "post", "io", "plots", "validation", "cli")
FORBIDDEN = {
    "config": {"model", "timeint", "hb", "analysis", "post", "io", "plots", "validation", "cli"},
    "model": set(LAYERS) - {"config", "model"},
    "timeint": set(LAYERS) - {"model", "config", "timeint"},
    "post": {"analysis", "validation", "cli"},
    # harmonic balance and continuation never drive a time integration (nor its argument builders)
    "hb": {"analysis", "plots", "validation", "cli"},
    # the paper's validation judges the analyses' results: it runs no solver directly and knows no command
    "validation": {"timeint", "hb", "cli"},
}
#: the only modules outside cli/ that may import it: ``python -m rubdyn`` runs the CLI
CLI_ENTRY_POINTS = {"rubdyn.__main__"}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE_DIR.rglob("*.py"))}


def imported_modules(name: str) -> set[str]:
    """The rubdyn modules ``name`` imports anywhere in its source (``from X import y`` is X.y if that is a module)."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                found.add(f"{source}.{alias.name}" if f"{source}.{alias.name}" in MODULES else source)
    return {m for m in found if m in MODULES and m != name}


GRAPH = {name: imported_modules(name) for name in MODULES}
EDGES = {(a, b) for a, targets in GRAPH.items() for b in targets}


def cycles(edges: set[tuple[str, str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    graph: dict[str, list[str]] = {}
    for a, b in sorted(edges):
        graph.setdefault(a, []).append(b)
        graph.setdefault(b, [])
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def layer(name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else None


def test_the_graph_sees_module_and_function_level_imports():
    """The parser finds what the source says: a top-level and a function-level import of known modules."""
    assert "rubdyn.config.schema" in GRAPH["rubdyn.model.system"]  # module level
    assert "rubdyn.analysis.simulate" in GRAPH["rubdyn.cli.simulate"]  # inside a command
    assert "rubdyn.errors" in GRAPH["rubdyn.config.schema"]


def test_cycle_finder_on_a_known_graph():
    edges = {("a", "b"), ("b", "c"), ("c", "a"), ("c", "d"), ("d", "e"), ("e", "d"), ("f", "a")}
    assert cycles(edges) == [["a", "b", "c"], ["d", "e"]]
    assert cycles({("a", "b"), ("b", "c")}) == []


def test_no_import_cycle():
    found = cycles(EDGES)
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


@pytest.mark.parametrize("source_layer", sorted(FORBIDDEN))
def test_layer_imports_only_below_it(source_layer):
    bad = sorted(
        f"{a} imports {b}"
        for a, b in EDGES
        if layer(a) == source_layer and layer(b) in FORBIDDEN[source_layer] and layer(b) != source_layer
    )
    assert not bad, "; ".join(bad)


def test_only_the_cli_imports_the_cli():
    bad = sorted(
        f"{a} imports {b}" for a, b in EDGES if layer(b) == "cli" and layer(a) != "cli" and a not in CLI_ENTRY_POINTS
    )
    assert not bad, "; ".join(bad)


#: the longest module the package keeps: a longer one holds more than one job
MAX_MODULE_LINES = 800
#: the modules that may branch on a study task's name: the registry that maps names to task kinds
TASK_REGISTRY = {"rubdyn.analysis.study.tasks"}


def _trees() -> dict[str, ast.Module]:
    return {name: ast.parse(path.read_text(encoding="utf-8"), filename=str(path)) for name, path in MODULES.items()}


TREES = _trees()


def test_no_module_over_the_line_limit():
    long = {name: len(path.read_text(encoding="utf-8").splitlines()) for name, path in MODULES.items()}
    bad = sorted(f"{name}: {n} lines" for name, n in long.items() if n > MAX_MODULE_LINES)
    assert not bad, f"modules over {MAX_MODULE_LINES} lines: " + "; ".join(bad)


def _parameter_indices(tree: ast.Module) -> set[str]:
    """The ``P_*`` layout constants a module subscripts an array with (``par[P_H]``, ``row[P_RX]``)."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript):
            for sub in ast.walk(node.slice):
                if isinstance(sub, ast.Name) and sub.id.startswith("P_"):
                    found.add(sub.id)
    return found


def test_parameter_vector_read_only_inside_the_model():
    """The compiled parameter layout is the model's: other layers call the model's functions instead."""
    bad = sorted(
        f"{name} reads {sorted(found)}"
        for name, tree in TREES.items()
        if layer(name) != "model" and (found := _parameter_indices(tree))
    )
    assert not bad, "; ".join(bad)


def _mentions_task(node: ast.AST) -> bool:
    """``task``, ``spec.task``, ``ds.attrs.get("task")``, ``self.task_kind``: an expression about a study task."""
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name) and "task" in sub.id:
            return True
        if isinstance(sub, ast.Attribute) and "task" in sub.attr:
            return True
        if isinstance(sub, ast.Constant) and sub.value == "task":
            return True
    return False


def _is_text(node: ast.AST) -> bool:
    """A string constant, or a tuple, list or set of them."""
    if isinstance(node, ast.Tuple | ast.List | ast.Set):
        return bool(node.elts) and all(_is_text(e) for e in node.elts)
    return isinstance(node, ast.Constant) and isinstance(node.value, str)


def _task_switches(tree: ast.Module) -> int:
    """Comparisons of a study task with a constant (``spec.task == "event"``, ``attrs.get("task") != "sweep"``)."""
    count = 0
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            parts = [node.left, *node.comparators]
            constants = [p for p in parts if _is_text(p)]
            if constants and any(_mentions_task(p) for p in parts if p not in constants):
                count += 1
    return count


def test_no_task_switch_outside_the_task_registry():
    bad = sorted(
        f"{name}: {n}" for name, tree in TREES.items() if name not in TASK_REGISTRY and (n := _task_switches(tree))
    )
    assert not bad, "study-task switches outside the registry: " + "; ".join(bad)


def test_the_checks_see_what_they_look_for():
    """Each source check finds its pattern in a snippet, so an empty result means the package is clean."""
    assert _parameter_indices(ast.parse("x = par[P_H] + row[k, P_RX]")) == {"P_H", "P_RX"}
    assert _task_switches(ast.parse('if spec.task == "event":\n    pass')) == 1
    assert _task_switches(ast.parse('x = ds.attrs.get("task") in ("event", "sweep")')) == 1
    assert _task_switches(ast.parse('if direction == "up":\n    pass')) == 0
    assert _task_switches(ast.parse("if len(tasks) < 2:\n    pass")) == 0
