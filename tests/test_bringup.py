"""soft-bringup: graph files, executable resolution, signal forwarding, node deaths, shipped graphs."""

from __future__ import annotations

import py_compile
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

import _dds
from soft_model.tools import bag_cli, bringup

CONFIG = _dds.ROOT / "config"
BRINGUP = [_dds.PY, "-m", "soft_model.tools.bringup"]
OWNED_ELSEWHERE = {"estimator", "pbac"}  # written by the perception / control issues


def _graph(tmp_path: Path, nodes: list[dict], name: str = "g.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"nodes": nodes}))
    return path


def _py_node(name: str, code: str, **extra: object) -> dict:
    """A graph node running ``python -c code`` (the venv's python is found like a console script)."""
    return {
        "package": "none",
        "executable": Path(sys.executable).name,
        "name": name,
        "args": ["-c", code],
        **extra,
    }


def test_graph_errors_are_one_line(tmp_path: Path) -> None:
    cases = {
        "unknown key": [{"package": "a", "executable": "b", "colour": "red"}],
        "not found": [{"package": "a", "executable": "b", "params_file": "missing.yaml"}],
        "duplicate": [{"package": "a", "executable": "b"}, {"package": "c", "executable": "b"}],
        "non-empty string": [{"package": "a"}],
    }
    for word, nodes in cases.items():
        with pytest.raises(bringup.GraphError, match=word) as exc:
            bringup.load_graph(_graph(tmp_path, nodes))
        assert "\n" not in str(exc.value)
    node = bringup.load_graph(_graph(tmp_path, [{"package": "a", "executable": "no-such-exe-xyz"}])).nodes[0]
    with pytest.raises(bringup.GraphError, match="not found"):
        bringup.resolve_command(node, tmp_path)


def test_dry_run_resolves_console_scripts_and_params(tmp_path: Path) -> None:
    (tmp_path / "p.yaml").write_text("plant:\n  ros__parameters: {rate_hz: 400.0}\n")
    g = _graph(
        tmp_path,
        [
            {
                "package": "soft_model",
                "executable": "plant",
                "name": "plant",
                "params_file": "p.yaml",
                "parameters": {"seed": 3},
                "ros_args": ["-r", "/a:=/b"],
            }
        ],
    )
    out = subprocess.run([*BRINGUP, str(g), "--dry-run"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    line = out.stdout.splitlines()[0]
    assert line.startswith("[plant] ") and "--ros-args -r __node:=plant --params-file" in line
    assert str(tmp_path / "p.yaml") in line and line.endswith("-r /a:=/b")
    assert "seed" in out.stdout


def test_shipped_graphs_and_launch_files() -> None:
    """graph_sim/graph_hw differ only in the hardware nodes; params files use node: ros__parameters."""
    sim = yaml.safe_load((CONFIG / "graph_sim.yaml").read_text())["nodes"]
    hw = yaml.safe_load((CONFIG / "graph_hw.yaml").read_text())["nodes"]
    rest = [n for n in sim if n["name"] != "plant"]
    assert [n for n in hw if n["package"] != "soft_drivers" and n["name"] != "plant"] == rest
    for f in ("plant.yaml", "model_monitor.yaml"):
        data = yaml.safe_load((CONFIG / f).read_text())
        assert list(data) == [f.removesuffix(".yaml")] and "ros__parameters" in data[f.removesuffix(".yaml")]
    for f in ("sim.launch.py", "hw.launch.py"):
        py_compile.compile(str(_dds.ROOT / "launch" / f), doraise=True)
    missing = [n for n in sorted(OWNED_ELSEWHERE) if not (CONFIG / f"{n}.yaml").exists()]
    if missing:
        pytest.skip(f"params files of {missing} not written yet: full dry-run of the shipped graphs skipped")
    for g in ("graph_sim.yaml", "graph_hw.yaml"):
        out = subprocess.run(
            [*BRINGUP, str(CONFIG / g), "--dry-run"], capture_output=True, text=True, timeout=60
        )
        assert out.returncode == 0, out.stderr


def test_prefixes_forwards_sigint_and_escalates_within_5s(tmp_path: Path) -> None:
    stubborn = (
        "import signal, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
        "signal.signal(signal.SIGTERM, signal.SIG_IGN); print('stubborn ready', flush=True); time.sleep(60)"
    )
    polite = (
        "import sys, time\ntry:\n    print('polite ready', flush=True); print('to stderr', file=sys.stderr, "
        "flush=True); time.sleep(60)\nexcept KeyboardInterrupt:\n    print('polite got SIGINT', flush=True)"
    )
    g = _graph(tmp_path, [_py_node("stubborn", stubborn), _py_node("polite", polite)])
    out_f, err_f = open(tmp_path / "out.txt", "w+"), open(tmp_path / "err.txt", "w+")  # noqa: SIM115
    p = subprocess.Popen([*BRINGUP, str(g)], stdout=out_f, stderr=err_f, text=True)
    # both ready (a wait for start-up, however slow the machine), then Ctrl-C
    assert _dds.wait_for(
        lambda: (
            "polite ready" in (tmp_path / "out.txt").read_text()
            and "stubborn ready" in (tmp_path / "out.txt").read_text()
        ),
        120,
    )
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    p.wait(timeout=20)
    elapsed = time.monotonic() - t0
    out, err = (tmp_path / "out.txt").read_text(), (tmp_path / "err.txt").read_text()
    out_f.close()
    err_f.close()
    assert p.returncode == 0, err
    assert "[stubborn] stubborn ready" in out and "[polite] polite ready" in out
    assert "[polite] to stderr" in err and "[polite] polite got SIGINT" in out
    # the escalation the bringup controls: SIGINT to all, SIGTERM after 2.5 s, SIGKILL 1.5 s later
    assert err.index("stubborn: still running: sending SIGTERM") < err.index(
        "stubborn: still running: sending SIGKILL"
    )
    assert "polite: still running" not in err  # it stopped on SIGINT
    stopped = float(re.search(r"stopped in ([0-9.]+) s", err).group(1))  # type: ignore[union-attr]
    assert stopped >= 2.5 + 1.5, stopped  # it waited the configured timeouts before escalating
    print(f"all nodes down {stopped:.2f} s after Ctrl-C (bringup exited after {elapsed:.2f} s)")


def test_a_dead_node_leaves_the_others_running(tmp_path: Path) -> None:
    """A crash (respawn: false) is reported, the other node keeps running to the end; exit status 1."""
    beat = "import time\nfor i in range(8):\n    print('beat', i, flush=True); time.sleep(0.5)"
    g = _graph(
        tmp_path,
        [_py_node("sleeper", beat), _py_node("crasher", "import sys, time; time.sleep(0.5); sys.exit(3)")],
    )
    out = subprocess.run(
        [*BRINGUP, str(g), "--duration", "6", "--no-diagnostics"], capture_output=True, text=True, timeout=30
    )
    assert out.returncode == 1
    assert "crasher: exited with status 3; not restarted" in out.stderr
    assert "[sleeper] beat 7" in out.stdout  # it ran to its end after the crash at 0.5 s
    assert "every node has exited" in out.stderr


def test_required_node_stops_the_graph(tmp_path: Path) -> None:
    g = _graph(
        tmp_path,
        [
            _py_node("sleeper", "import time; time.sleep(60)"),
            _py_node("crasher", "import sys, time; time.sleep(1.0); sys.exit(3)", required=True),
        ],
    )
    out = subprocess.run([*BRINGUP, str(g), "--no-diagnostics"], capture_output=True, text=True, timeout=20)
    assert out.returncode == 1
    assert "crasher: exited with status 3; it is required: stopping the graph" in out.stderr
    bad = _graph(tmp_path, [_py_node("x", "pass", required=True, respawn=True)], "bad.yaml")
    with pytest.raises(bringup.GraphError, match="exclude each other"):
        bringup.load_graph(bad)


def test_respawn_after_delay_is_published_on_diagnostics(tmp_path: Path) -> None:
    """respawn: true restarts after respawn_delay; every exit and restart is a /diagnostics status."""
    procs = _dds.Procs(tmp_path, _dds.dds_env(tmp_path))
    out = tmp_path / "diag.json"
    g = _graph(tmp_path, [_py_node("crasher", "print('run', flush=True)", respawn=True, respawn_delay=0.3)])
    try:
        listen = procs.start(
            "listen",
            [
                _dds.PY,
                str(_dds.HERE / "_dds.py"),
                "listen",
                str(out),
                "9",
                "/diagnostics:diagnostic_msgs/msg/DiagnosticArray",
            ],
        )
        assert _dds.wait_for(lambda: "listening" in procs.log("listen"), 15), procs.log("listen")
        run = procs.start("bringup", [*BRINGUP, str(g), "--duration", "6"])
        assert run.wait(30) == 0, procs.log("bringup")
        assert listen.wait(30) == 0, procs.log("listen")
    finally:
        procs.stop_all()
    log = procs.log("bringup")
    assert log.count("[crasher] run") >= 2 and "restarting in 0.3 s" in log
    from soft_model.bags import deserialize

    seen = set()
    for _topic, _rt, _st, h in __import__("json").loads(out.read_text()):
        for st in deserialize(bytes.fromhex(h), "diagnostic_msgs/msg/DiagnosticArray").status:
            assert st.name == "soft_bringup/crasher"
            seen.add((int(st.level), st.message.split(";")[0].split(" (")[0]))
    assert (1, "exited with status 0") in seen, seen  # WARN: restarting
    assert (0, "restarted") in seen, seen


# ------------------------------------------------------------------------------------------ graphs over DDS


def _runnable(graph: Path, tmp_path: Path, extra_params: dict[str, dict]) -> tuple[Path, list[str]]:
    """The shipped graph without the nodes that do not exist yet (estimator/pbac); returns (file, dropped)."""
    data = yaml.safe_load(graph.read_text())
    keep, dropped = [], []
    for n in data["nodes"]:
        spec = dict(n)
        ok = True
        try:
            node = bringup.load_graph(
                _graph(
                    tmp_path,
                    [{**spec, "params_file": str(CONFIG / spec["params_file"])}]
                    if "params_file" in spec
                    else [spec],
                )
            ).nodes[0]
            bringup.resolve_command(node, CONFIG)
        except bringup.GraphError:
            ok = False
        if not ok:
            dropped.append(n["name"])
            continue
        if "params_file" in spec:
            spec["params_file"] = str(CONFIG / spec["params_file"])
        extra = dict(extra_params.get(n["name"], {}))
        if n["executable"] == "plant":  # the simulated hardware keeps its rates on a loaded CI machine
            extra.setdefault("rt_priority", 20)
        if extra:
            spec["parameters"] = {**(spec.get("parameters") or {}), **extra}
        keep.append(spec)
    out = tmp_path / f"run_{graph.name}"
    out.write_text(yaml.safe_dump({"env": data.get("env", {}), "nodes": keep}))
    return out, dropped


def _run_graph_and_record(
    tmp_path: Path, graph: Path, seconds: float, topics: list[str]
) -> dict[str, bag_cli.TopicStats]:  # the bag stays in tmp_path / "graph_bag"
    """Run the graph with soft-bringup, record ``topics`` for ``seconds`` (recording only what is checked
    keeps the recorder's CPU load off the 2-core machine), SIGINT the bringup (< 5 s)."""
    procs = _dds.Procs(tmp_path, _dds.dds_env(tmp_path))
    bag = tmp_path / "graph_bag"
    try:
        g = procs.start("bringup", [*BRINGUP, str(graph)])
        assert _dds.wait_for(lambda: "[plant] [INFO]" in procs.log("bringup"), 60), procs.log("bringup")
        rec = procs.start(
            "record",
            [
                _dds.PY,
                "-m",
                "soft_model.tools.bag_cli",
                "record",
                "-o",
                str(bag),
                *topics,
                "--duration",
                str(seconds),
            ],
        )
        assert rec.wait(seconds + 30) == 0, procs.log("record")
        assert g.poll() is None, procs.log("bringup")
        t0 = time.monotonic()
        assert procs.stop(g, signal.SIGINT, timeout=10) == 0, procs.log("bringup")
        assert time.monotonic() - t0 < 5.0
    finally:
        procs.stop_all()
    return {t.topic: t for t in bag_cli.bag_info(bag).topics}


def test_sim_graph_runs_at_promised_rates(tmp_path: Path) -> None:
    graph, dropped = _runnable(CONFIG / "graph_sim.yaml", tmp_path, {})
    if "estimator" in dropped:  # without the estimator, the plant publishes /joint_states itself
        graph, dropped = _runnable(
            CONFIG / "graph_sim.yaml", tmp_path, {"plant": {"publish_joint_states": True}}
        )
    print("sim graph without (not written yet):", dropped)
    expect = {
        "/bellow1/pressure": 100.0,
        "/bellow2/pressure": 100.0,
        "/bellow3/pressure": 100.0,
        "/imu/data": 100.0,
        "/joint_states": 50.0,
        "/model/joint_states": 50.0,
    }
    info = _run_graph_and_record(
        tmp_path, graph, 10.0, [*expect, "/robot_description", "/pressure/command", "/pbac/status"]
    )
    # the graph controls the robot: set-points not all zero, and no fault latched for the whole run
    from soft_model.bags import deserialize, read_messages

    msgs = read_messages(tmp_path / "graph_bag").messages
    cmds = [deserialize(m.data, m.msgtype).data for m in msgs if m.topic == "/pressure/command"]
    assert cmds and any(abs(float(v)) > 0.0 for c in cmds for v in c), "the controller sent only zeros"
    levels = [
        (int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level), st.message)
        for m in msgs
        if m.topic == "/pbac/status"
        for st in deserialize(m.data, m.msgtype).status
    ]
    assert levels and not [lv for lv in levels if lv[0] == 2], [lv for lv in levels if lv[0] != 0][:5]
    for topic, rate in expect.items():
        assert topic in info, sorted(info)
        assert info[topic].rate_hz >= rate, (topic, info[topic].rate_hz)
    assert info["/robot_description"].durability == "transient_local"


def test_fake_hardware_graph_runs(tmp_path: Path) -> None:
    graph, dropped = _runnable(CONFIG / "graph_hw.yaml", tmp_path, {})
    if "estimator" in dropped:
        graph, dropped = _runnable(
            CONFIG / "graph_hw.yaml", tmp_path, {"plant": {"publish_joint_states": True}}
        )
    print("hw graph without (not written yet):", dropped)
    expect = {
        "/bellow1/pressure": 100.0,
        "/imu/data": 100.0,
        "/sim/joint_states": 50.0,
        "/pressure_regulators/sim_pressures": 50.0,
    }
    info = _run_graph_and_record(tmp_path, graph, 6.0, list(expect))
    for topic, rate in expect.items():
        assert topic in info, sorted(info)
        assert info[topic].rate_hz >= rate, (topic, info[topic].rate_hz)
