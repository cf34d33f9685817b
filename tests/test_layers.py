"""The package's layers, read from its imports (ast): nothing imports from a higher layer, at
module level or inside a function, and no modules import each other in a loop."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "fwcli"
LAYERS = (
    ("fwcli", "errors", "config", "provenance", "processes", "mdp", "models"),
    ("flight", "world"),
    ("perception",),
    ("simulation",),
    ("methods",),
    ("env",),
    ("evaluate", "cluster"),
    ("deploy",),
    ("learning",),
    ("report",),
    ("cli", "__main__"),
)
"""Low to high: a module may import its own layer and those below. ``fwcli`` is the package's
own ``__init__`` (it registers the env and stays light). The report reads files only, so it sits
above what makes them."""
OPTIONAL_EXTRA = {
    ("fwcli.evaluate.runner", "fwcli.deploy.runtime"),  # evaluate --runtime onnx|onnx-int8
}
"""The optional-extra entry points (the deploy extra's onnxruntime), imported where asked for."""


def _part(module: str) -> str:
    return module.split(".")[1] if "." in module else "fwcli"


def _layer(module: str) -> int:
    return next(i for i, names in enumerate(LAYERS) if _part(module) in names)


def _imports(package: Path = PACKAGE) -> dict[str, set[str]]:
    """{module: the fwcli modules it imports, anywhere in it}."""
    graph: dict[str, set[str]] = {}
    for path in package.rglob("*.py"):
        parts = path.relative_to(package.parent).with_suffix("").parts
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found = graph.setdefault(module, set())
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([node.module] if isinstance(node, ast.ImportFrom) and node.module and node.level == 0
                     else [a.name for a in node.names] if isinstance(node, ast.Import) else [])
            found.update(n for n in names if n == "fwcli" or n.startswith("fwcli."))
    return graph


def upward(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    return sorted((m, t) for m, targets in graph.items() for t in targets
                  if _layer(t) > _layer(m) and (m, t) not in OPTIONAL_EXTRA)


def loops(graph: dict[str, set[str]]) -> list[list[str]]:
    """Import cycles among modules (each once), by depth-first search."""
    known = {m for m in graph}
    resolve = {t: (t if t in known else t.rsplit(".", 1)[0]) for ts in graph.values() for t in ts}
    found, state = [], {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            t = resolve.get(t, t)
            if t == m or t == "fwcli":
                continue
            if state.get(t) == 1:
                found.append(stack[stack.index(t):] + [t])
            elif t in graph and t not in state:
                visit(t, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    return found


def test_no_module_imports_from_a_higher_layer_or_in_a_loop():
    graph = _imports()
    placed = {name for names in LAYERS for name in names}
    assert sorted({_part(m) for m in graph} - placed) == []  # a new package must be given its layer
    assert upward(graph) == []
    assert loops(graph) == []


def test_the_check_fails_on_a_planted_upward_import_and_loop(tmp_path):
    pkg = tmp_path / "fwcli"
    (pkg / "world").mkdir(parents=True)
    (pkg / "evaluate").mkdir()
    (pkg / "world" / "scene.py").write_text("def f():\n    from fwcli.evaluate.runner import g\n")
    (pkg / "evaluate" / "runner.py").write_text("import fwcli.evaluate.metrics\n")
    (pkg / "evaluate" / "metrics.py").write_text("from fwcli.evaluate.runner import g\n")
    graph = _imports(pkg)
    assert upward(graph) == [("fwcli.world.scene", "fwcli.evaluate.runner")]
    assert loops(graph) == [["fwcli.evaluate.metrics", "fwcli.evaluate.runner", "fwcli.evaluate.metrics"]]
