"""Layering rules of docs/ARCHITECTURE.md, checked on every module of every package.

1. Every module of ``<pkg>/core``, ``<pkg>/tools`` and ``soft_model/sysid`` (and
   ``soft_model.conversions``) imports in a
   fresh interpreter with rclpy and the message packages blocked. Nothing is skipped: a module that
   imports rclpy at top level (itself or through another module) fails.
2. Static: no ``core`` module imports ros/tools/conversions/rclpy/messages, does file I/O (open(),
   yaml, numpy/json file functions, Path.read_text, ...) or reads the clock (time.time, datetime.now,
   time.monotonic, ...). Measuring compute time (time.perf_counter, time.process_time) for reports
   is allowed. A justified exception is written on the offending line as ``# layering: allow <reason>``.
3. Static: ``core`` never imports ``sysid``; ``sysid`` (identification and diagnosis) imports
   ``core`` but never ros, tools or rclpy/messages.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest


def _load_conftest():  # type: ignore[no-untyped-def]
    """tests/ros_block.py as a module, by path (``import conftest`` may find another package's)."""
    spec = importlib.util.spec_from_file_location(
        "_soft_tests_conftest", Path(__file__).with_name("ros_block.py")
    )
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_cf = _load_conftest()
PACKAGES, ROOT = _cf.PACKAGES, _cf.ROOT
is_blocked, ros_blocked, ros_blocker_bootstrap = _cf.is_blocked, _cf.ros_blocked, _cf.ros_blocker_bootstrap


def _modules(pkg: str, sub: str) -> Iterator[tuple[str, Path]]:
    """(dotted module name, file) of every module below ``src/<pkg>/<pkg>/<sub>``."""
    base = ROOT / "src" / pkg
    for path in sorted((base / pkg / sub).rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        rel = path.relative_to(base).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield ".".join(parts), path


CORE = [m for pkg in PACKAGES for m in _modules(pkg, "core")]
TOOLS = [m for pkg in PACKAGES for m in _modules(pkg, "tools")]
SYSID = list(_modules("soft_model", "sysid"))
BAGS = list(_modules("soft_model", "bags"))  # every tool's bag I/O: no rclpy either
FEM = list(_modules("soft_model", "fem"))  # gmsh / scikit-fem layer between core and tools
IMPORTABLE = [name for name, _ in CORE + TOOLS + SYSID + BAGS + FEM] + ["soft_model.conversions"]


# --------------------------------------------------------------------------------------------------
# 0. the blocker itself
# --------------------------------------------------------------------------------------------------
def test_blocker_blocks_ros(no_rclpy: None) -> None:
    with pytest.raises(ModuleNotFoundError, match="blocked"):
        import rclpy  # noqa: F401
    with pytest.raises(ModuleNotFoundError, match="blocked"):
        import sensor_msgs.msg  # noqa: F401
    import numpy  # noqa: F401  (everything else imports)


def test_blocker_restores_ros() -> None:
    import rclpy

    with ros_blocked():
        assert "rclpy" not in sys.modules
    assert sys.modules["rclpy"] is rclpy
    assert is_blocked("std_msgs.msg") and is_blocked("rclpy.node") and not is_blocked("numpy")


# --------------------------------------------------------------------------------------------------
# 1. imports with ROS blocked, in a fresh interpreter
# --------------------------------------------------------------------------------------------------
_CHILD = """
import importlib, json, sys, traceback
results = {}
for name in MODULES:
    try:
        importlib.import_module(name)
        results[name] = None
    except BaseException as exc:  # report everything, including SystemExit at import
        frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename.startswith(SRC)]
        where = f" (from {frames[-1].filename[len(SRC) + 1:]}:{frames[-1].lineno})" if frames else ""
        results[name] = f"{type(exc).__name__}: {exc}{where}"
print("@@RESULTS@@" + json.dumps(results))
"""


@pytest.fixture(scope="module")
def import_results() -> dict[str, str | None]:
    """Import every module once in a child interpreter with ROS blocked; name -> error or None."""
    code = ros_blocker_bootstrap() + f"MODULES = {IMPORTABLE!r}\nSRC = {str(ROOT / 'src')!r}\n" + _CHILD
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT / "src" / p) for p in PACKAGES] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    env.setdefault("MPLBACKEND", "Agg")
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env, cwd=ROOT
    )
    marker = [line for line in res.stdout.splitlines() if line.startswith("@@RESULTS@@")]
    assert marker, f"child interpreter failed (status {res.returncode}):\n{res.stdout}\n{res.stderr}"
    return json.loads(marker[-1][len("@@RESULTS@@") :])


@pytest.mark.parametrize("module", IMPORTABLE)
def test_imports_without_ros(module: str, import_results: dict[str, str | None]) -> None:
    error = import_results[module]
    assert error is None, f"{module} does not import with rclpy blocked: {error}"


def test_every_package_has_core_and_tools() -> None:
    for pkg in PACKAGES:
        for sub in ("core", "tools", "ros"):
            assert (ROOT / "src" / pkg / pkg / sub / "__init__.py").is_file(), f"{pkg}/{sub} missing"


# --------------------------------------------------------------------------------------------------
# 2. static rules for core
# --------------------------------------------------------------------------------------------------
FORBIDDEN_MODULES = ("yaml", "rosbags", "pickle", "shelve", "sqlite3", "h5py")
FILE_IO_ATTRS = {"read_text", "write_text", "read_bytes", "write_bytes", "tofile", "imread", "imwrite"}
FILE_IO_MODULE_FUNCS = {
    ("np", "load"),
    ("np", "save"),
    ("np", "savez"),
    ("np", "savez_compressed"),
    ("np", "loadtxt"),
    ("np", "savetxt"),
    ("np", "genfromtxt"),
    ("np", "fromfile"),
    ("numpy", "load"),
    ("numpy", "save"),
    ("numpy", "loadtxt"),
    ("numpy", "savetxt"),
    ("json", "load"),
    ("json", "dump"),
    ("io", "open"),
    ("os", "open"),
    ("os", "fdopen"),
    ("sio", "loadmat"),
    ("sio", "savemat"),
}
CLOCK_FUNCS = {
    ("time", "time"),
    ("time", "time_ns"),
    ("time", "monotonic"),
    ("time", "monotonic_ns"),
    ("datetime", "now"),
    ("datetime", "utcnow"),
    ("datetime", "today"),
    ("date", "today"),
}
CLOCK_NAMES = {f for m, f in CLOCK_FUNCS if m == "time"}


def _forbidden_import(name: str) -> str | None:
    """Why ``name`` (absolute module name) must not be imported by core, or None."""
    top = name.partition(".")[0]
    parts = name.split(".")
    if is_blocked(name):
        return "ROS package"
    if top in FORBIDDEN_MODULES:
        return "file I/O / bag library"
    if top in PACKAGES and len(parts) > 1 and parts[1] in ("ros", "tools", "conversions", "sysid", "fem"):
        return f"core must not import {parts[1]}"
    return None


def _sysid_forbidden_import(name: str) -> str | None:
    """Why ``name`` must not be imported by a sysid module, or None."""
    parts = name.split(".")
    if is_blocked(name):
        return "ROS package"
    if parts[0] in PACKAGES and len(parts) > 1 and parts[1] in ("ros", "tools"):
        return f"sysid must not import {parts[1]}"
    return None


def _imported(module: str, path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import of a module (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    pkg_of_module = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg_of_module.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out += [(node.lineno, target)] + [(node.lineno, f"{target}.{a.name}") for a in node.names]
    return out


@pytest.mark.parametrize(("module", "path"), SYSID, ids=[m for m, _ in SYSID])
def test_sysid_module_rules(module: str, path: Path) -> None:
    problems = [
        f"{path.relative_to(ROOT)}:{line}: imports {name} ({why})"
        for line, name in _imported(module, path)
        if (why := _sysid_forbidden_import(name))
    ]
    assert not problems, "sysid layering rules broken:\n" + "\n".join(problems)


def test_sysid_checker_catches_violations(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text(
        "import rclpy\nfrom ..tools import bagio\n"
        "from soft_model.ros import params\nfrom ..core import model\n"
    )
    found = [n for _, n in _imported("soft_model.sysid.bad", bad) if _sysid_forbidden_import(n)]
    assert "rclpy" in found and "soft_model.tools" in found and "soft_model.ros" in found
    assert not any(n.startswith("soft_model.core") for n in found)
    assert SYSID, "no sysid modules found"


def _violations(module: str, path: Path) -> list[str]:
    """Every broken rule of one core module, as 'file:line: what'."""
    source = path.read_text(encoding="utf-8")
    lines = source.splitlines()
    tree = ast.parse(source, filename=str(path))
    pkg_of_module = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out: list[str] = []

    def flag(node: ast.AST, what: str) -> None:
        line = lines[node.lineno - 1] if 0 < node.lineno <= len(lines) else ""
        if "# layering: allow" not in line:
            shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
            out.append(f"{shown}:{node.lineno}: {what}")

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                why = _forbidden_import(alias.name)
                if why:
                    flag(node, f"imports {alias.name} ({why})")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg_of_module.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            candidates = [target] + [f"{target}.{a.name}" for a in node.names]
            for cand in candidates:
                why = _forbidden_import(cand)
                if why:
                    flag(node, f"imports {cand} ({why})")
                    break
            if target in ("time", "datetime"):
                for alias in node.names:
                    if alias.name in CLOCK_NAMES:
                        flag(node, f"imports the clock function {target}.{alias.name}")
        elif isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name) and func.id == "open":
                flag(node, "calls open() (file I/O)")
            elif isinstance(func, ast.Attribute):
                owner = func.value
                owner_name = (
                    owner.id
                    if isinstance(owner, ast.Name)
                    else owner.attr
                    if isinstance(owner, ast.Attribute)
                    else None
                )
                if (owner_name, func.attr) in FILE_IO_MODULE_FUNCS:
                    flag(node, f"calls {owner_name}.{func.attr}() (file I/O)")
                elif (owner_name, func.attr) in CLOCK_FUNCS:
                    flag(node, f"calls {owner_name}.{func.attr}() (reads the clock)")
                elif func.attr in FILE_IO_ATTRS:
                    flag(node, f"calls .{func.attr}() (file I/O)")
    return out


@pytest.mark.parametrize(("module", "path"), CORE, ids=[m for m, _ in CORE])
def test_core_module_rules(module: str, path: Path) -> None:
    problems = _violations(module, path)
    assert not problems, "core layering rules broken:\n" + "\n".join(problems)


def test_static_checker_catches_violations(tmp_path: Path) -> None:
    """The checker itself: each rule fires on a small bad module and stays quiet on a good one."""
    bad = tmp_path / "bad.py"
    bad.write_text(
        "import rclpy\n"
        "import yaml\n"
        "from std_msgs.msg import String\n"
        "from soft_model import conversions\n"
        "from ..tools import bagio\n"
        "from ..sysid import fit\n"
        "from soft_model.ros.params import x\n"
        "from time import monotonic\n"
        "import time, datetime\n"
        "import numpy as np\n"
        "def f(p):\n"
        "    open(p)\n"
        "    p.read_text()\n"
        "    np.load(p)\n"
        "    time.time()\n"
        "    datetime.datetime.now()\n"
        "    time.time_ns()  # layering: allow for the test\n"
        "    time.perf_counter()\n"
    )
    problems = _violations("soft_model.core.bad", bad)
    text = "\n".join(problems)
    for what in (
        "imports rclpy",
        "imports yaml",
        "imports std_msgs.msg",
        "imports soft_model.conversions",
        "imports soft_model.tools",
        "imports soft_model.sysid",
        "imports soft_model.ros.params",
        "clock function time.monotonic",
        "open()",
        ".read_text()",
        "np.load()",
        "time.time()",
        "datetime.now()",
    ):
        assert what in text, f"checker missed: {what}\n{text}"
    assert "time_ns" not in text and "perf_counter" not in text
    good = tmp_path / "good.py"
    good.write_text(
        "import math\nimport numpy as np\nfrom .description import X\ndef f(q):\n    return np.sin(q)\n"
    )
    assert _violations("soft_model.core.good", good) == []


# --------------------------------------------------------------------------------------------------
# 3. the fem layer (gmsh, scikit-fem): core never imports it (rule 2 above), it never imports ros
# --------------------------------------------------------------------------------------------------
def _imports_of(path: Path, module: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in a module."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    pkg = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = node.module or ""
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            out += [(node.lineno, target)] + [(node.lineno, f"{target}.{a.name}") for a in node.names]
    return out


@pytest.mark.parametrize(("module", "path"), FEM, ids=[m for m, _ in FEM])
def test_fem_never_imports_ros(module: str, path: Path) -> None:
    bad = [
        f"{path.name}:{line}: {name}"
        for line, name in _imports_of(path, module)
        if is_blocked(name) or name.split(".")[:2] in (["soft_model", "ros"], ["soft_model", "tools"])
    ]
    assert not bad, "fem imports ros/tools/ROS packages:\n" + "\n".join(bad)


def test_core_never_imports_fem() -> None:
    bad = [
        f"{path.name}:{line}: {name}"
        for module, path in CORE
        for line, name in _imports_of(path, module)
        if name.split(".")[:2] == ["soft_model", "fem"] or name.partition(".")[0] in ("gmsh", "skfem")
    ]
    assert not bad, "core imports the fem layer or its libraries:\n" + "\n".join(bad)
