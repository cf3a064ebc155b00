"""Every ``from soft_... import name`` in benchmarks/*.py names something that exists.

Benchmarks import most of the code they time inside functions (after the JIT warm-up, or only
for one case), so importing the benchmark module would not notice a name that moved:
``bench_graph.bench_core`` imported ``TrapezoidStepper`` from ``soft_model.ros.plant_node`` long
after it had moved to ``soft_model.core.integrate``. This test reads every import statement of
every benchmark (top level and inside functions) and checks, without running the target module
(some need rclpy or a display), that the target module's source defines or imports each name at
its top level, or that the name is a submodule.
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = sorted((ROOT / "benchmarks").glob("*.py"))


def _top_level_names(path: Path) -> set[str]:
    """Names bound at the top level of a module (defs, classes, assignments, imports), or in an
    ``if``/``try`` block there."""
    tree = ast.parse(path.read_text(), str(path))
    names: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.add(node.name)
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                names.update((a.asname or a.name).split(".")[0] for a in node.names)
            elif isinstance(node, (ast.Assign, ast.AnnAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for t in targets:
                    names.update(n.id for n in ast.walk(t) if isinstance(n, ast.Name))
            elif isinstance(node, (ast.If, ast.Try)):
                visit(node.body)
                visit(getattr(node, "orelse", []))
                for h in getattr(node, "handlers", []):
                    visit(h.body)

    visit(tree.body)
    return names


def _imports(path: Path) -> list[tuple[int, str, str]]:
    """(line, module, name) of every ``from soft_*... import name`` anywhere in the file."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("soft_"):
            out.extend((node.lineno, node.module, a.name) for a in node.names)
    return out


@pytest.mark.parametrize("bench", BENCHMARKS, ids=lambda p: p.name)
def test_benchmark_imports_resolve(bench: Path) -> None:
    missing = []
    for line, module, name in _imports(bench):
        spec = importlib.util.find_spec(module)
        if spec is None or spec.origin is None:
            missing.append(f"{bench.name}:{line}: no module {module}")
            continue
        if spec.submodule_search_locations and importlib.util.find_spec(f"{module}.{name}") is not None:
            continue
        if name not in _top_level_names(Path(spec.origin)):
            missing.append(f"{bench.name}:{line}: {module} has no {name}")
    assert not missing, "; ".join(missing)
