"""``soft-bringup GRAPH.yaml``: start the nodes of a graph as separate processes (no ros2 launch needed).

Graph file (YAML): either a list of nodes or a mapping with ``nodes:`` and optional common ``env:``::

    env: {RCUTILS_LOGGING_BUFFERED_STREAM: "1"}   # for every node (optional)
    nodes:
      - package: soft_model            # ROS package (used to find the executable)
        executable: plant              # console script / install/<pkg>/lib/<pkg>/<executable>
        name: plant                    # node name (-r __node:=name) and log prefix
        params_file: plant.yaml        # or params_files: [a.yaml, b.yaml]; relative to the graph file
        parameters: {use_sim_time: false}   # inline parameters (written to a temporary params file)
        args: []                       # extra command-line arguments before --ros-args
        ros_args: []                   # extra arguments after --ros-args (e.g. ["-r", "/a:=/b"])
        env: {}                        # extra environment
        respawn: false                 # restart this node when it exits (also --restart for all)
        respawn_delay: 1.0             # s
        required: false                # its exit stops the whole graph (ROS 2 launch's on_exit=Shutdown)

Executables are resolved in this order: the console script next to the Python interpreter (the
venv's ``bin``), ``<prefix>/lib/<pkg>/<executable>`` for every prefix in ``AMENT_PREFIX_PATH`` /
``COLCON_PREFIX_PATH`` and ``./install/<pkg>`` (colcon), a console script on ``PATH``, then the
``console_scripts`` entry point of ``src/<pkg>/setup.py`` (run from source with ``python -c``).

Every output line of a node is printed as ``[name] line`` (stderr lines go to stderr). SIGINT
(Ctrl-C) and SIGTERM are forwarded: each node gets SIGINT, then SIGTERM after ``--sigint-timeout``
(default 2.5 s), then SIGKILL after ``--sigterm-timeout`` more (default 1.5 s): everything is down
within 5 s. A node that exits while the graph runs is restarted after ``respawn_delay`` if it may
respawn; otherwise the rest of the graph keeps running (a crashed estimator must not take the
simulated hardware, the recorder or the controller's venting down with it), unless the node is
``required``: then every node is stopped. The exit status is 1 if any node died. Every start,
death, restart and stop is printed as one ``[soft-bringup]`` line and published on ``/diagnostics``
(``diagnostic_msgs/DiagnosticArray``, one status ``soft_bringup/<node>`` per node, also at 1 Hz;
``--no-diagnostics`` turns it off). ``--dry-run`` prints the commands.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml


class GraphError(ValueError):
    """A bad graph file or an executable / parameter file that cannot be found (one line)."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of a graph file (see module docstring for the keys).

    Attributes:
        name: node name and log prefix.
        package, executable: where to find the program.
        params_files: parameter files (absolute paths).
        parameters: inline parameters {name: value}.
        args: arguments before ``--ros-args``; ros_args: after it.
        env: extra environment variables.
        respawn: restart when it exits; respawn_delay: wait before restarting [s].
        required: its exit stops the whole graph.
    """

    name: str
    package: str
    executable: str
    params_files: tuple[Path, ...] = ()
    parameters: Mapping[str, Any] = field(default_factory=dict)
    args: tuple[str, ...] = ()
    ros_args: tuple[str, ...] = ()
    env: Mapping[str, str] = field(default_factory=dict)
    respawn: bool = False
    respawn_delay: float = 1.0
    required: bool = False


@dataclass(frozen=True)
class Graph:
    """A parsed graph file: its nodes and the environment common to all of them."""

    path: Path
    nodes: tuple[NodeSpec, ...]
    env: Mapping[str, str] = field(default_factory=dict)


_NODE_KEYS = {
    "package",
    "executable",
    "name",
    "params_file",
    "params_files",
    "parameters",
    "args",
    "ros_args",
    "env",
    "respawn",
    "respawn_delay",
    "required",
}


def _find_params_file(ref: str, base: Path, package: str) -> Path:
    """Resolve a params file: absolute, relative to the graph file, or in share/<package>/config."""
    p = Path(os.path.expandvars(os.path.expanduser(ref)))
    candidates = [p] if p.is_absolute() else [base / p, base / "config" / p, Path.cwd() / p]
    for prefix in _prefixes():
        candidates.append(prefix / "share" / package / "config" / p.name)
    for c in candidates:
        if c.is_file():
            return c.resolve()
    raise GraphError(f"params file {ref!r} of package {package}: not found (looked in {base})")


def load_graph(path: Path | str) -> Graph:
    """Parse and validate a graph file.

    Raises:
        GraphError: unreadable YAML, unknown keys, missing keys, duplicate names, missing params files.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise GraphError(f"{path}: cannot read graph: {exc}".replace("\n", " ")) from None
    common_env: dict[str, str] = {}
    if isinstance(data, Mapping):
        common_env = {str(k): str(v) for k, v in (data.get("env") or {}).items()}
        data = data.get("nodes")
    if not isinstance(data, list) or not data:
        raise GraphError(f"{path}: expected a list of nodes (or a mapping with 'nodes:')")
    nodes: list[NodeSpec] = []
    names: set[str] = set()
    for i, item in enumerate(data):
        where = f"{path}: nodes[{i}]"
        if not isinstance(item, Mapping):
            raise GraphError(f"{where}: expected a mapping, got {item!r}")
        unknown = set(item) - _NODE_KEYS
        if unknown:
            raise GraphError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(_NODE_KEYS)}")
        for key in ("package", "executable"):
            if not isinstance(item.get(key), str) or not item[key]:
                raise GraphError(f"{where}: '{key}' must be a non-empty string")
        name = str(item.get("name") or re.sub(r"\W", "_", item["executable"]))
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            raise GraphError(f"{where}: name {name!r} is not a valid ROS node name")
        if name in names:
            raise GraphError(f"{where}: duplicate node name {name!r}")
        names.add(name)
        refs = item.get("params_files") or []
        if isinstance(refs, str):
            refs = [refs]
        if item.get("params_file"):
            refs = [item["params_file"], *refs]
        files = tuple(_find_params_file(str(r), path.parent, item["package"]) for r in refs)
        if item.get("respawn") and item.get("required"):
            raise GraphError(
                f"{where}: 'respawn' and 'required' exclude each other (a required node's exit stops all)"
            )
        if float(item.get("respawn_delay", 1.0)) < 0:
            raise GraphError(f"{where}: 'respawn_delay' must be >= 0 s, got {item['respawn_delay']!r}")
        for key in ("args", "ros_args"):
            if not isinstance(item.get(key, []), list):
                raise GraphError(f"{where}: '{key}' must be a list of strings")
        nodes.append(
            NodeSpec(
                name=name,
                package=item["package"],
                executable=item["executable"],
                params_files=files,
                parameters=dict(item.get("parameters") or {}),
                args=tuple(str(a) for a in item.get("args", [])),
                ros_args=tuple(str(a) for a in item.get("ros_args", [])),
                env={str(k): str(v) for k, v in (item.get("env") or {}).items()},
                respawn=bool(item.get("respawn", False)),
                respawn_delay=float(item.get("respawn_delay", 1.0)),
                required=bool(item.get("required", False)),
            )
        )
    return Graph(path=path.resolve(), nodes=tuple(nodes), env=common_env)


def _prefixes() -> list[Path]:
    """Install prefixes to search: AMENT_PREFIX_PATH, COLCON_PREFIX_PATH (per package), ./install/*."""
    out: list[Path] = []
    for var in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH"):
        for part in os.environ.get(var, "").split(os.pathsep):
            if part:
                out.append(Path(part))
    install = Path.cwd() / "install"
    if install.is_dir():
        out.append(install)
        out.extend(p for p in sorted(install.iterdir()) if p.is_dir())
    return out


def _source_entry_point(package: str, executable: str, start: Path) -> tuple[str, Path] | None:
    """(``module:function``, package source dir) from ``src/<package>/setup.py`` above ``start``."""
    for base in [start, *start.parents, Path.cwd()]:
        setup = base / "src" / package / "setup.py"
        if setup.is_file():
            m = re.search(rf"['\"]\s*{re.escape(executable)}\s*=\s*([\w.]+:[\w]+)\s*['\"]", setup.read_text())
            if m:
                return m.group(1), setup.parent
    return None


def resolve_command(node: NodeSpec, graph_dir: Path) -> tuple[list[str], dict[str, str]]:
    """The argv that starts ``node``'s program and extra environment (e.g. PYTHONPATH for source runs).

    Raises:
        GraphError: the executable is nowhere to be found.
    """
    bindir = Path(sys.executable).parent
    candidates = [bindir / node.executable]
    candidates += [prefix / "lib" / node.package / node.executable for prefix in _prefixes()]
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return [str(c)], {}
    on_path = shutil.which(node.executable)
    if on_path:
        return [on_path], {}
    found = _source_entry_point(node.package, node.executable, graph_dir)
    if found:
        target, src_dir = found
        module, func = target.split(":")
        code = (
            f"import sys; from {module} import {func} as main; sys.argv[0] = {node.executable!r}; "
            "sys.exit(main())"
        )
        return [sys.executable, "-c", code], {
            "PYTHONPATH": os.pathsep.join([str(src_dir), *filter(None, [os.environ.get("PYTHONPATH")])])
        }
    raise GraphError(
        f"node {node.name}: executable {node.executable!r} of package {node.package} not found "
        f"(not in {bindir}, install/{node.package}/lib/{node.package}/, PATH or src/{node.package}/setup.py)"
    )


def _inline_params_file(node: NodeSpec, tmpdir: Path) -> Path:
    """Write ``node.parameters`` as ``name: {ros__parameters: ...}`` and return the path."""
    path = tmpdir / f"{node.name}.inline.yaml"
    path.write_text(yaml.safe_dump({node.name: {"ros__parameters": dict(node.parameters)}}, sort_keys=False))
    return path


def build_command(node: NodeSpec, graph_dir: Path, tmpdir: Path) -> tuple[list[str], dict[str, str]]:
    """Full argv (program, args, ``--ros-args`` with node name, params files, ros_args) and extra env."""
    argv, env = resolve_command(node, graph_dir)
    argv = [*argv, *node.args, "--ros-args", "-r", f"__node:={node.name}"]
    for f in node.params_files:
        argv += ["--params-file", str(f)]
    if node.parameters:
        argv += ["--params-file", str(_inline_params_file(node, tmpdir))]
    argv += list(node.ros_args)
    return argv, env


# ---------------------------------------------------------------------------------------------- runtime


try:
    _LIBC: Any = ctypes.CDLL("libc.so.6", use_errno=True)  # loaded once here, not in the forked child
except OSError:
    _LIBC = None


def _child_setup() -> None:
    """In the child before exec: default SIGINT/SIGTERM (a background shell job inherits SIGINT
    ignored, and the node could then not be stopped by Ctrl-C forwarding), and SIGTERM if
    soft-bringup dies (Linux PR_SET_PDEATHSIG), so no node outlives a killed bringup."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if _LIBC is not None:
        _LIBC.prctl(1, int(signal.SIGTERM))


class _Child:
    """One running node process with its log-forwarding threads."""

    def __init__(
        self,
        node: NodeSpec,
        argv: list[str],
        env: dict[str, str],
        out: IO[str],
        err: IO[str],
        lock: threading.Lock,
    ) -> None:
        self.node, self.argv, self.env = node, argv, env
        self.out, self.err, self.lock = out, err, lock
        self.proc: subprocess.Popen | None = None
        self.threads: list[threading.Thread] = []
        self.restarts = 0

    def start(self) -> None:
        """Start the process in its own process group (Ctrl-C reaches it only through us)."""
        self.proc = subprocess.Popen(
            self.argv,
            env=self.env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
            preexec_fn=_child_setup,
        )
        self.threads = [
            threading.Thread(target=self._pump, args=(self.proc.stdout, self.out), daemon=True),
            threading.Thread(target=self._pump, args=(self.proc.stderr, self.err), daemon=True),
        ]
        for t in self.threads:
            t.start()
        self.say(f"started (pid {self.proc.pid}): {shlex.join(self.argv)}")

    def _pump(self, stream: IO[bytes], sink: IO[str]) -> None:
        prefix = f"[{self.node.name}] "
        for raw in iter(stream.readline, b""):
            line = raw.decode(errors="replace").rstrip("\n")
            with self.lock:
                sink.write(prefix + line + "\n")
                sink.flush()
        stream.close()

    def say(self, text: str) -> None:
        """A bringup message about this node, on stderr."""
        with self.lock:
            self.err.write(f"[soft-bringup] {self.node.name}: {text}\n")
            self.err.flush()

    def poll(self) -> int | None:
        """Exit status, or None while running."""
        return None if self.proc is None else self.proc.poll()

    def signal(self, sig: int) -> None:
        """Send ``sig`` to the node's process group if it still runs."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def join_logs(self, timeout: float = 1.0) -> None:
        """Wait briefly for the log threads to drain."""
        for t in self.threads:
            t.join(timeout)


class GraphDiagnostics:
    """``/diagnostics`` of the bringup: one status ``soft_bringup/<node>`` per node (rclpy imported here).

    Levels: OK running, WARN exited and restarting, ERROR exited and not restarted (or required).
    ``publish`` is called on every event and at 1 Hz; without rclpy (or with ``enabled=False``)
    it does nothing and the ``[soft-bringup]`` lines remain the record.
    """

    def __init__(self, enabled: bool = True) -> None:
        self._node: Any = None
        self._pub: Any = None
        self._mod: Any = None
        self.states: dict[str, tuple[int, str]] = {}  # node -> (level, message)
        if not enabled:
            return
        try:
            import rclpy
            from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
            from rclpy.signals import SignalHandlerOptions

            rclpy.init(
                args=["--ros-args", "-r", "__node:=soft_bringup"],
                signal_handler_options=SignalHandlerOptions.NO,
            )
            self._node = rclpy.create_node("soft_bringup")
            self._pub = self._node.create_publisher(DiagnosticArray, "/diagnostics", 10)
            self._mod = (DiagnosticArray, DiagnosticStatus, KeyValue)
        except Exception as exc:  # noqa: BLE001 - no ROS here: the log lines are the record
            sys.stderr.write(f"[soft-bringup] /diagnostics off ({type(exc).__name__}: {exc})\n")
            self._node = None

    def set(self, name: str, level: int, message: str) -> None:
        """Record a node's state and publish at once."""
        self.states[name] = (level, message)
        self.publish()

    def publish(self) -> None:
        """Publish every node's last state (no-op without rclpy)."""
        if self._node is None:
            return
        array_cls, status_cls, kv_cls = self._mod
        msg = array_cls()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        for name, (level, text) in self.states.items():
            st = status_cls(
                level=bytes([level]), name=f"soft_bringup/{name}", message=text, hardware_id="soft_bringup"
            )
            st.values = [kv_cls(key="node", value=name)]
            msg.status.append(st)
        try:
            self._pub.publish(msg)
        except Exception:  # noqa: BLE001 - shutting down
            pass

    def close(self) -> None:
        """Destroy the node and shut rclpy down (idempotent)."""
        if self._node is not None:
            import rclpy

            self._node.destroy_node()
            rclpy.try_shutdown()
            self._node = None


OK, WARN, ERROR = 0, 1, 2


class Bringup:
    """Runs a graph: start, supervise (respawn or fail), stop within 5 s.

    Args:
        graph: the parsed graph.
        restart: respawn every node when it exits (in addition to per-node ``respawn``).
        diagnostics: publish the nodes' states on ``/diagnostics`` (see :class:`GraphDiagnostics`).
        sigint_timeout, sigterm_timeout: escalation delays when stopping [s].
    """

    def __init__(
        self,
        graph: Graph,
        restart: bool = False,
        sigint_timeout: float = 2.5,
        sigterm_timeout: float = 1.5,
        out: IO[str] = sys.stdout,
        err: IO[str] = sys.stderr,
        diagnostics: bool = True,
    ) -> None:
        self.graph = graph
        self.restart = restart
        self.sigint_timeout = sigint_timeout
        self.sigterm_timeout = sigterm_timeout
        self.out, self.err = out, err
        self.lock = threading.Lock()
        self.tmpdir = Path(tempfile.mkdtemp(prefix="soft-bringup-"))
        self.children: list[_Child] = []
        self._stop = threading.Event()
        self._reason = ""
        self._done: set[int] = set()  # children that exited and will not be restarted
        self.diagnostics = diagnostics
        self.diag = GraphDiagnostics(False)

    def commands(self) -> list[tuple[NodeSpec, list[str], dict[str, str]]]:
        """(node, argv, extra env) for every node; raises GraphError if one cannot be resolved."""
        return [(n, *build_command(n, self.graph.path.parent, self.tmpdir)) for n in self.graph.nodes]

    def request_stop(self, reason: str = "") -> None:
        """Ask the supervision loop to stop all nodes (signal handlers call this)."""
        self._reason = self._reason or reason
        self._stop.set()

    def _on_exit(self, i: int, c: _Child, code: int, pending: dict[int, float]) -> int:
        """React to child ``i`` having exited with ``code``; returns 1 if that is a failure, else 0."""
        if i in pending:
            if time.monotonic() >= pending[i]:
                del pending[i]
                c.join_logs(0.2)
                c.restarts += 1
                c.start()
                self.diag.set(c.node.name, OK, f"restarted (restart {c.restarts}, pid {c.proc.pid})")  # type: ignore[union-attr]
            return 0
        if i in self._done:
            return 0
        c.join_logs(0.5)
        if c.node.required:
            c.say(f"exited with status {code}; it is required: stopping the graph")
            self.diag.set(c.node.name, ERROR, f"exited with status {code} (required: graph stopped)")
            self._done.add(i)
            self.request_stop(f"required node {c.node.name} exited")
            return 1
        if c.node.respawn or self.restart:
            c.say(f"exited with status {code}; restarting in {c.node.respawn_delay:g} s")
            self.diag.set(
                c.node.name, WARN, f"exited with status {code}; restarting in {c.node.respawn_delay:g} s"
            )
            pending[i] = time.monotonic() + c.node.respawn_delay
            return 1 if code != 0 else 0
        c.say(f"exited with status {code}; not restarted (respawn: false): the other nodes keep running")
        self.diag.set(c.node.name, ERROR, f"exited with status {code}; not restarted")
        self._done.add(i)
        return 1

    def run(self, duration: float = 0.0) -> int:
        """Start every node and supervise until stopped; returns the exit status (0, or 1 if a node died)."""
        status = 0
        base_env = dict(os.environ)
        base_env.setdefault("PYTHONUNBUFFERED", "1")
        base_env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
        base_env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")  # log lines appear as they happen
        base_env.update(self.graph.env)
        for node, argv, extra in self.commands():
            env = {**base_env, **extra, **node.env}
            self.children.append(_Child(node, argv, env, self.out, self.err, self.lock))
        self.diag = GraphDiagnostics(self.diagnostics)
        try:
            for c in self.children:
                c.start()
                self.diag.set(c.node.name, OK, f"running (pid {c.proc.pid})")  # type: ignore[union-attr]
            t_end = time.monotonic() + duration if duration > 0 else None
            pending: dict[int, float] = {}
            next_diag = time.monotonic() + 1.0
            while not self._stop.wait(0.05):
                if t_end is not None and time.monotonic() >= t_end:
                    self.request_stop(f"--duration {duration:g} s elapsed")
                    break
                for i, c in enumerate(self.children):
                    code = c.poll()
                    if code is not None:
                        status |= self._on_exit(i, c, code, pending)
                if len(self._done) == len(self.children):
                    self.request_stop("every node has exited")
                if time.monotonic() >= next_diag:
                    self.diag.publish()
                    next_diag += 1.0
        finally:
            self.stop_all()
            self.diag.close()
            shutil.rmtree(self.tmpdir, ignore_errors=True)
        return status

    def stop_all(self) -> None:
        """SIGINT every node, SIGTERM after ``sigint_timeout``, SIGKILL after ``sigterm_timeout`` more."""
        t0 = time.monotonic()
        for sig, wait in (
            (signal.SIGINT, self.sigint_timeout),
            (signal.SIGTERM, self.sigterm_timeout),
            (signal.SIGKILL, 1.0),
        ):
            running = [c for c in self.children if c.poll() is None]
            if not running:
                break
            for c in running:
                if sig != signal.SIGINT:
                    c.say(f"still running: sending {signal.Signals(sig).name}")
                c.signal(sig)
            t_end = time.monotonic() + wait
            while time.monotonic() < t_end and any(c.poll() is None for c in running):
                time.sleep(0.02)
        for c in self.children:
            c.join_logs(0.5)
        with self.lock:
            codes = ", ".join(f"{c.node.name}={c.poll()}" for c in self.children)
            self.err.write(
                f"[soft-bringup] stopped in {time.monotonic() - t0:.2f} s"
                f"{' (' + self._reason + ')' if self._reason else ''}: {codes}\n"
            )
            self.err.flush()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``soft-bringup``; returns the exit status (2 on a bad graph file)."""
    p = argparse.ArgumentParser(
        prog="soft-bringup",
        description=__doc__.split("\n\n")[0],
        epilog="Graph file format: see the module docstring or docs/ros_graph.md.",
    )
    p.add_argument("graph", metavar="GRAPH.yaml")
    p.add_argument("--dry-run", action="store_true", help="print the commands and exit")
    p.add_argument(
        "--restart", action="store_true", help="restart any node that exits (default: per node's respawn)"
    )
    p.add_argument(
        "--no-diagnostics", action="store_true", help="do not publish the nodes' states on /diagnostics"
    )
    p.add_argument(
        "--duration", type=float, default=0.0, help="stop after this many seconds (0: until Ctrl-C)"
    )
    p.add_argument("--sigint-timeout", type=float, default=2.5, help="wait after SIGINT before SIGTERM [s]")
    p.add_argument("--sigterm-timeout", type=float, default=1.5, help="wait after SIGTERM before SIGKILL [s]")
    args = p.parse_args(argv)
    try:
        graph = load_graph(args.graph)
        runner = Bringup(
            graph,
            restart=args.restart,
            sigint_timeout=args.sigint_timeout,
            sigterm_timeout=args.sigterm_timeout,
            diagnostics=not args.no_diagnostics,
        )
        if args.dry_run:
            for node, cmd, extra in runner.commands():
                env = {**graph.env, **extra, **node.env}
                env_txt = " ".join(f"{k}={shlex.quote(v)}" for k, v in env.items())
                print(f"[{node.name}] {env_txt + ' ' if env_txt else ''}{shlex.join(cmd)}")
                if node.parameters:
                    print(f"    inline parameters: {dict(node.parameters)}")
            shutil.rmtree(runner.tmpdir, ignore_errors=True)
            return 0
    except GraphError as exc:
        print(f"soft-bringup: {exc}", file=sys.stderr)
        return 2

    def on_signal(signum: int, _frame: Any) -> None:
        runner.request_stop(f"{signal.Signals(signum).name} received")

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        return runner.run(duration=args.duration)
    except GraphError as exc:
        print(f"soft-bringup: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
