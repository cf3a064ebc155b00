"""Import cycles between the modules of the four packages, read from the source (no import runs).

Every import statement counts: top level, inside functions and under ``if TYPE_CHECKING``
(a cycle hidden in a function is still two modules that need each other). A cycle is a strongly
connected component of more than one module; each is printed with one import of each edge.

Usage::

    python benchmarks/import_cycles.py [--package soft_model ...]   # exit 1 if there is a cycle
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("soft_model", "soft_control", "soft_perception", "soft_drivers")


def modules(packages: tuple[str, ...]) -> dict[str, Path]:
    """Dotted module name -> source file of every module of ``packages`` (under src/<pkg>/<pkg>/)."""
    out = {}
    for pkg in packages:
        base = ROOT / "src" / pkg
        for f in sorted((base / pkg).rglob("*.py")):
            parts = list(f.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def _resolve(mod: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def edges(mods: dict[str, Path]) -> dict[str, dict[str, int]]:
    """module -> {imported module of the packages: line of one such import}."""
    g: dict[str, dict[str, int]] = {m: {} for m in mods}
    for m, f in mods.items():
        is_pkg = f.name == "__init__.py"
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                src = _resolve(m, is_pkg, node)
                targets = [f"{src}.{a.name}" for a in node.names] + [src]
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != m and not m.startswith(t + "."):  # a package's own parents are not edges
                    g[m].setdefault(t, node.lineno)
                    break
    return g


def cycles(g: dict[str, dict[str, int]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    sys.setrecursionlimit(10000)

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g[v]:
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

    for v in g:
        if v not in index:
            visit(v)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--package", action="append", choices=PACKAGES, help="default: all four")
    a = ap.parse_args(argv)
    mods = modules(tuple(a.package or PACKAGES))
    g = edges(mods)
    found = cycles(g)
    for comp in found:
        print("cycle: " + ", ".join(comp))
        for m in comp:
            for t, line in g[m].items():
                if t in comp:
                    print(f"    {m} -> {t}  ({mods[m].relative_to(ROOT)}:{line})")
    print(f"{len(found)} import cycle(s) among {len(mods)} modules")
    return 1 if found else 0


if __name__ == "__main__":
    raise SystemExit(main())
