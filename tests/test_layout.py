"""The package's shape: layers that import only downward, no import circle, short modules."""

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
LAYERS = ("usm_gym", "baselines", "agents")
"""Lowest first: a layer imports only itself and the layers before it."""
MAX_LINES = 500


def _modules() -> dict[str, Path]:
    modules = {}
    for layer in LAYERS:
        for path in (REPO / layer).rglob("*.py"):
            parts = path.relative_to(REPO).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            modules[name] = path
    return modules


def _imports(path: Path, modules: dict[str, Path], runtime: bool = True) -> set[str]:
    """The package modules ``path`` imports; with ``runtime`` only those it imports when it
    runs (not under ``if TYPE_CHECKING``)."""
    tree = ast.parse(path.read_text())
    skipped = {id(node) for branch in ast.walk(tree) if runtime and isinstance(branch, ast.If)
               and ast.unparse(branch.test) == "TYPE_CHECKING"
               for node in ast.walk(branch)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        else:
            continue
        found.update(name for name in names if name in modules)
    return found


def test_a_layer_imports_only_the_layers_below_it():
    modules = _modules()
    for name, path in modules.items():
        rank = LAYERS.index(name.split(".")[0])
        for imported in _imports(path, modules, runtime=False):
            assert LAYERS.index(imported.split(".")[0]) <= rank, f"{name} imports {imported}"


def test_no_two_modules_import_each_other_even_through_others():
    modules = _modules()
    graph = {name: _imports(path, modules) - {name} for name, path in modules.items()}
    # a package's __init__ re-exports its modules; the circle through it is not a circle
    graph = {name: {m for m in targets if not name.startswith(f"{m}.")}
             for name, targets in graph.items()}
    state: dict[str, int] = {}

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for target in sorted(graph[node]):  # depth first: a grey target closes a circle
            if state.get(target) == 1:
                pytest.fail("import circle: " + " -> ".join([*trail, node, target]))
            if target not in state:
                visit(target, [*trail, node])
        state[node] = 2

    assert "baselines.compiled_controller" in graph["baselines.controller"]  # edges are seen
    for name in sorted(graph):
        if name not in state:
            visit(name, [])


def test_no_module_of_the_package_is_longer_than_500_lines():
    long = {name: n for name, path in _modules().items()
            if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not long
