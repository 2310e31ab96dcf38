"""No import circle between the modules of src/ (issue 28), counting imports inside functions too.

A module's imports are read from its source (ast), so this runs nothing of the project. An import of
a package counts as an import of its ``__init__``; ``from package import name`` counts as an import of
``package.name`` when that is a module (of ``package`` otherwise).
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"


def modules() -> dict[str, Path]:
    """Dotted name -> file of every module under src/<package>/<package>/."""
    found: dict[str, Path] = {}
    for path in SRC.glob("*/*/**/*.py"):
        parts = path.relative_to(SRC).parts[1:]
        parts = parts[:-1] if parts[-1] == "__init__.py" else (*parts[:-1], parts[-1][:-3])
        found[".".join(parts)] = path
    return found


def _nodes(tree: ast.AST, at_import: bool) -> list[ast.AST]:
    """Every node of ``tree``; with ``at_import`` only those that run when the module is imported
    (not inside a function, not under ``if TYPE_CHECKING:``)."""
    if not at_import:
        return list(ast.walk(tree))
    out: list[ast.AST] = []
    todo = [tree]
    while todo:
        node = todo.pop()
        out.append(node)
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                continue
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            todo.append(child)
    return out


def imports(name: str, path: Path, known: dict[str, Path], at_import: bool = False) -> set[str]:
    """The project modules that module ``name`` imports in its source (``at_import``: when imported)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in _nodes(ast.parse(path.read_text(), str(path)), at_import):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            submodules = [f"{base}.{alias.name}" for alias in node.names]
            targets = [name for name in submodules if name in known]
            if len(targets) < len(submodules):  # a name defined in the module itself
                targets.append(base)
        else:
            continue
        out.update(target for target in targets if target in known and target != name)
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in sorted(graph[node]):
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_import_circle_at_import_time() -> None:
    known = modules()
    assert "eh_bringup.bench.delay" in known
    graph = {name: imports(name, path, known, at_import=True) for name, path in known.items()}
    assert "eh_bringup.closed_loop" in graph["eh_bringup.bench.robustness"]
    assert cycles(graph) == []


def test_no_import_circle_counting_imports_inside_functions() -> None:
    known = modules()
    graph = {name: imports(name, path, known) for name, path in known.items()}
    assert "eh_bag.report" in graph["eh_bag.season"]  # an import inside a function counts
    assert cycles(graph) == []
