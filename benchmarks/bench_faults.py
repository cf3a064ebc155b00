"""Fault injection on the running graphs: what a crash, a flood or a bad command does to the robot.

Run: ``nice python benchmarks/bench_faults.py [--graphs sim hw] [--settle 20]`` from the repository
root (venv active). Writes ``benchmarks/results/faults.json`` and ``benchmarks/results/faults.md``.

Each graph (``config/graph_sim.yaml``, ``config/graph_hw.yaml``) is started as shipped with
``soft-bringup``, except that every node may respawn (``respawn: true``, ``respawn_delay: 1``), so
that one run can kill each node in turn; in the fake-hardware graph the IMU driver's fake bus fails
``--imu-error-rate`` of its transactions throughout (IMU bus errors). ``soft-bag record --all
--exclude ^/camera/`` records everything else. Then, one after the other, with ``--settle`` s
between them:

- every node is killed with SIGKILL; ``--recover`` s later the controller's latched fault (if
  any) is cleared through its ``/pbac/reset`` Trigger service;
- (sim graph) ``/pressure/command`` is flooded at 10 kHz for 2 s, then 100 NaN commands and 100
  of the wrong length are sent;
- finally the recorder itself is killed with SIGKILL and the bag is repaired with ``soft-bag
  reindex``.

Before each fault the benchmark waits until the controller has commanded non-zero pressure for
2 s, then ``--settle`` s. For each fault, measured live by the benchmark's own node: time to a
safe state (every ``/bellow<k>/pressure`` at or below 1 kPa), time until the killed node's topic
is back after it went quiet, time until the controller commands non-zero pressure again (after
the reset, when it latched), the controller's statuses, the bringup's lines, and which other nodes
exited; for the recorder, what ``soft-bag reindex`` kept and how old the last kept message is.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
sys.path.insert(0, str(ROOT / "tests"))
import _dds  # noqa: E402

NODE_TOPIC = {  # a topic each node publishes: when it is back
    "plant": "/sim/joint_states",
    "estimator": "/joint_states",
    "pbac": "/pressure/command",
    "model_monitor": "/model/joint_states",
    "state_publisher": "/tf",
    "pressure_regulators": "/pressure_regulators/sim_pressures",
    "imu": "/imu/data",
}
SAFE_PA = 1000.0

FLOOD = r"""
import math, sys, time, rclpy
from std_msgs.msg import Float64MultiArray
rclpy.init()
node = rclpy.create_node("flooder")
pub = node.create_publisher(Float64MultiArray, "/pressure/command", 10)
time.sleep(2.0)
def send(values, n, period):
    t0 = time.perf_counter()
    for i in range(n):
        m = Float64MultiArray(); m.data = values; pub.publish(m)
        time.sleep(max(0.0, t0 + (i + 1) * period - time.perf_counter()))
    return time.perf_counter() - t0
t = time.time_ns(); dt = send([30000.0, 30000.0, 30000.0], 20000, 1e-4)
print("flood", t, 20000, dt, flush=True)
t = time.time_ns(); send([math.nan, 1000.0, 1000.0], 100, 0.01); print("nan", t, 100, flush=True)
t = time.time_ns(); send([1000.0, 1000.0], 100, 0.01); print("short", t, 100, flush=True)
time.sleep(0.5)
rclpy.try_shutdown()
"""


def _graph_file(name: str, tmp: Path, imu_error_rate: float) -> Path:
    """The shipped graph with absolute params files and respawn on every node."""
    data = yaml.safe_load((ROOT / "config" / f"graph_{name}.yaml").read_text())
    for n in data["nodes"]:
        if "params_file" in n:
            n["params_file"] = str(ROOT / "config" / n["params_file"])
        n["respawn"], n["respawn_delay"] = True, 1.0
        if n["executable"] == "imu" and imu_error_rate > 0:
            n["parameters"] = {**(n.get("parameters") or {}), "fake_error_rate": imu_error_rate}
    out = tmp / f"graph_{name}.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def _pid(log: str, name: str) -> int | None:
    """The pid of the last start of ``name`` in the bringup's log."""
    pids = re.findall(rf"\[soft-bringup\] {name}: started \(pid (\d+)\)", log)
    return int(pids[-1]) if pids else None


class _Monitor:
    """The benchmark's node: what the robot does, live (pressures, commands, node topics, statuses),
    and the controller's /pbac/reset Trigger client."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import FluidPressure
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger

        self.rclpy, self.Trigger = rclpy, Trigger
        rclpy.init()
        self.node = rclpy.create_node("bench_faults")
        self.client = self.node.create_client(Trigger, "/pbac/reset")
        be = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.pressure: dict[int, float] = {}
        self.last: dict[str, int] = {}  # topic -> wall time [ns] of its last message
        self.cmd_nonzero_since: int | None = None
        self.cmd_zero = 0
        self.status: list[tuple[int, int, str]] = []
        for k in (1, 2, 3):
            self.node.create_subscription(
                FluidPressure, f"/bellow{k}/pressure", lambda m, k=k: self._on_p(k, m), be
            )
        self.node.create_subscription(Float64MultiArray, "/pressure/command", self._on_cmd, be)
        self.node.create_subscription(DiagnosticArray, "/pbac/status", self._on_status, 50)
        types = {
            "/sim/joint_states": "sensor_msgs/JointState",
            "/joint_states": "sensor_msgs/JointState",
            "/model/joint_states": "sensor_msgs/JointState",
            "/tf": "tf2_msgs/TFMessage",
            "/pressure_regulators/sim_pressures": "std_msgs/Float64MultiArray",
            "/imu/data": "sensor_msgs/Imu",
        }
        for topic, typ in types.items():
            pkg, name = typ.split("/")
            try:
                cls = getattr(__import__(f"{pkg}.msg", fromlist=[name]), name)
            except (ImportError, AttributeError):
                continue
            self.node.create_subscription(cls, topic, lambda _m, t=topic: self._seen(t), be)

    def _seen(self, topic: str) -> None:
        self.last[topic] = time.time_ns()

    def _on_p(self, k: int, m: Any) -> None:
        self.pressure[k] = float(m.fluid_pressure)

    def _on_cmd(self, m: Any) -> None:
        now = time.time_ns()
        self._seen("/pressure/command")
        if len(m.data) and all(v == 0.0 for v in m.data):
            self.cmd_nonzero_since, self.cmd_zero = None, now
        elif self.cmd_nonzero_since is None:
            self.cmd_nonzero_since = now

    def _on_status(self, m: Any) -> None:
        for st in m.status:
            lv = int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level)
            self.status.append((time.time_ns(), lv, st.message))

    def spin(self, seconds: float) -> None:
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            self.rclpy.spin_once(self.node, timeout_sec=0.01)

    def safe(self) -> bool:
        """Every bellow's latest measured pressure at or below 1 kPa."""
        return len(self.pressure) == 3 and max(abs(v) for v in self.pressure.values()) <= SAFE_PA

    def controlling(self, for_s: float = 2.0) -> bool:
        """Non-zero commands for the last ``for_s`` seconds."""
        since = self.cmd_nonzero_since
        return since is not None and time.time_ns() - since > for_s * 1e9

    def reset(self, timeout: float = 5.0) -> str:
        """Call /pbac/reset; its answer."""
        if not self.client.wait_for_service(timeout_sec=timeout):
            return "no /pbac/reset service"
        fut = self.client.call_async(self.Trigger.Request())
        t_end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < t_end:
            self.rclpy.spin_once(self.node, timeout_sec=0.05)
        return fut.result().message if fut.done() and fut.result() is not None else "no answer"

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _watch(mon: _Monitor, t0: int, node: str, recover: float, limit: float) -> dict[str, Any]:
    """After a fault at wall time ``t0``: time to safe, to the node's return, to control again."""
    topic = NODE_TOPIC.get(node, "")
    safe = back = ctrl = zero = None
    p_before = max((abs(v) for v in mon.pressure.values()), default=float("nan"))
    n_status = len(mon.status)
    answer = ""
    quiet_since = None  # the killed node's topic went quiet (so that "back" means the new process)
    while (time.time_ns() - t0) * 1e-9 < limit:
        mon.spin(0.01)
        now = time.time_ns()
        dt = (now - t0) * 1e-9
        if safe is None and mon.safe():
            safe = dt
        if zero is None and mon.cmd_zero > t0:
            zero = (mon.cmd_zero - t0) * 1e-9
        if topic and back is None:
            last = mon.last.get(topic, 0)
            if quiet_since is None and now - last > 300_000_000:
                quiet_since = now
            elif quiet_since is not None and last > quiet_since:
                back = (last - t0) * 1e-9
        if not answer and dt > recover and any(lv == 2 for _t, lv, _m in mon.status[n_status:]):
            answer = mon.reset()
        since = mon.cmd_nonzero_since
        if ctrl is None and mon.cmd_zero > t0 and since is not None and since > mon.cmd_zero:
            ctrl = (since - t0) * 1e-9
        if (
            dt > recover
            and (ctrl is not None or mon.cmd_zero < t0)
            and (back is not None or quiet_since is None)
        ):
            break
    msgs: list[str] = []
    for _t, lv, m in mon.status[n_status:]:
        text = f"{['OK', 'WARN', 'ERROR', 'STALE'][min(lv, 3)]}: {re.sub(r'[0-9.]+ s', 'N s', m)}"
        if lv > 0 and text not in msgs:
            msgs.append(text)

    def r3(v: float | None) -> float | None:
        return None if v is None else round(v, 3)

    return {
        "p_max_before_kpa": round(p_before * 1e-3, 2),
        "zero_command_s": r3(zero),
        "safe_s": r3(safe),
        "node_back_s": r3(back),
        "control_back_s": r3(ctrl),
        "pbac_status": msgs[:4],
        "reset": answer or "not needed",
    }


def run_graph(name: str, tmp: Path, settle: float, recover: float, imu_error_rate: float) -> list[dict]:
    """One graph: start, inject every fault in turn, measured live (module docstring)."""
    from soft_model.bags import read_messages
    from soft_model.tools import bag_cli

    graph = _graph_file(name, tmp, imu_error_rate)
    nodes = [n["name"] for n in yaml.safe_load(graph.read_text())["nodes"]]
    procs = _dds.Procs(tmp, _dds.dds_env(tmp))
    bag = tmp / f"faults_{name}"
    rows: list[dict[str, Any]] = []
    mon = None
    try:
        os.environ.update({k: v for k, v in procs.env.items() if k.startswith("ROS_")})
        g = procs.start("bringup", [_dds.PY, "-m", "soft_model.tools.bringup", str(graph)])
        rec = procs.start(
            "record",
            [
                _dds.PY,
                "-m",
                "soft_model.tools.bag_cli",
                "record",
                "-o",
                str(bag),
                "--all",
                "--exclude",
                "^/camera/",
            ],
        )
        mon = _Monitor()
        faults: list[tuple[str, str]] = [(f"SIGKILL {n}", n) for n in nodes]
        if name == "sim":
            faults.append(("flood /pressure/command 10 kHz 2 s (30 kPa), then 100 NaN, 100 wrong-length", ""))
        for label, node in faults:
            t_ready = time.monotonic()
            while not mon.controlling() and time.monotonic() - t_ready < 120.0:
                mon.spin(0.1)
            ready = round(time.monotonic() - t_ready, 1)
            mon.spin(settle)
            log0 = len(procs.log("bringup"))
            t0 = time.time_ns()
            row: dict[str, Any] = {
                "graph": name,
                "fault": label,
                "waited_for_control_s": ready,
                "controlling_before": mon.controlling(settle),
            }
            fl = None
            if node:
                pid = _pid(procs.log("bringup"), node)
                if pid is not None:
                    os.kill(pid, signal.SIGKILL)
            else:
                fl = procs.start("flood", [_dds.PY, "-c", FLOOD])
            row.update(_watch(mon, t0, node, recover, 20.0 if fl is not None else 60.0))
            if fl is not None:
                fl.wait(120)
                row["flood"] = procs.log("flood").strip().splitlines()[-3:]
            lines = _lines(procs.log("bringup")[log0:])
            row["bringup"] = lines
            row["others_exited"] = sorted({ln.split(":")[0] for ln in lines if "exited" in ln} - {node})
            rows.append(row)
            print(f"[{name}] {row}", flush=True)
        mon.spin(2.0)
        t_rec_kill = time.time_ns()
        rec.send_signal(signal.SIGKILL)
        rec.wait(10)
        g_alive = g.poll() is None
        procs.stop(g, signal.SIGINT, timeout=10)
    finally:
        if mon is not None:
            mon.close()
        procs.stop_all()
        subprocess.run(
            [str(Path(_dds.PY).parent / "fastdds"), "shm", "clean"], capture_output=True, check=False
        )
    kept, dropped = bag_cli.reindex(bag)
    last = max(m.log_time_ns for m in read_messages(bag, quiet=True).messages)
    rows.append(
        {
            "graph": name,
            "fault": "SIGKILL soft-bag record",
            "kept_messages": kept,
            "dropped_tail_bytes": dropped,
            "data_lost_s": round((t_rec_kill - last) * 1e-9, 3),
            "bringup_alive_at_end": g_alive,
        }
    )
    return rows


def clock_jump(tmp: Path, seconds: float = 14.0) -> dict[str, Any]:
    """The controller (``use_sim_time``) on a replay whose clock jumps back: ``soft-bag play --loop
    --rate 2`` of a 3 s bag (robot description + /joint_states at 100 Hz) runs the clock back by 3 s
    every 1.5 s. Reports the controller's statuses and how long after each jump it commands again."""
    from soft_model.bags import ContractBagWriter, deserialize
    from soft_model.core.description import trunk_description

    desc = trunk_description()
    t0 = 1_700_000_000_000_000_000
    bag = tmp / "replay"
    with ContractBagWriter(bag) as w:
        w.write_description(desc, t0)
        for i in range(300):
            w.write_joint_state(t0 + i * 10_000_000, desc.joint_names(), [0.0, 2.0, 0.0], [0.0, 0.0, 0.0])
    procs = _dds.Procs(tmp, _dds.dds_env(tmp))
    out = tmp / "replay_got.json"
    try:
        ctrl = procs.start(
            "pbac",
            [
                str(Path(_dds.PY).with_name("pbac")),
                "--ros-args",
                "--params-file",
                str(ROOT / "config" / "pbac.yaml"),
                "-p",
                "use_sim_time:=true",
            ],
        )
        listen = procs.start(
            "listen",
            [
                _dds.PY,
                str(_dds.HERE / "_dds.py"),
                "listen",
                str(out),
                str(seconds + 25),
                "/pressure/command:std_msgs/msg/Float64MultiArray",
                "/pbac/status:diagnostic_msgs/msg/DiagnosticArray",
                "/clock:rosgraph_msgs/msg/Clock",
            ],
        )
        _dds.wait_for(lambda: "listening" in procs.log("listen"), 20)
        play = procs.start(
            "play",
            [
                _dds.PY,
                "-m",
                "soft_model.tools.bag_cli",
                "play",
                str(bag),
                "--loop",
                "--rate",
                "2",
                "--wait-for-subscribers",
                "20",
            ],
        )
        time.sleep(seconds + 20.0)  # the controller's start-up, then the replay
        procs.stop(play)
        alive = ctrl.poll() is None
        listen.wait(60)
    finally:
        procs.stop_all()
    got = json.loads(out.read_text())
    clock = [
        (rt, deserialize(bytes.fromhex(h), "rosgraph_msgs/msg/Clock").clock)
        for tp, rt, _s, h in got
        if tp == "/clock"
    ]
    clock_ns = [(rt, c.sec * 1_000_000_000 + c.nanosec) for rt, c in clock]
    jumps = [rt for (rt0, c0), (rt, c) in zip(clock_ns, clock_ns[1:], strict=False) if c < c0]
    cmds = [
        (rt, np.asarray(deserialize(bytes.fromhex(h), tp_type).data))
        for tp, rt, _s, h in got
        for tp_type in ["std_msgs/msg/Float64MultiArray"]
        if tp == "/pressure/command"
    ]
    back = []
    for j in jumps:
        nz = [rt for rt, c in cmds if rt > j and np.any(c != 0.0)]
        back.append(round((nz[0] - j) * 1e-9, 3) if nz else None)
    statuses = sorted(
        {
            f"{_level(st.level)}: {re.sub(r'[0-9.]+ s', 'N s', st.message)}"
            for tp, _rt, _s, h in got
            if tp == "/pbac/status"
            for st in deserialize(bytes.fromhex(h), "diagnostic_msgs/msg/DiagnosticArray").status
        }
    )
    return {
        "graph": "replay",
        "fault": "clock jumps back 3 s (soft-bag play --loop --rate 2)",
        "jumps": len(jumps),
        "control_back_s": back,
        "statuses": statuses,
        "pbac_alive": alive,
        "nonzero_commands": int(sum(1 for _rt, c in cmds if np.any(c != 0.0))),
        "commands": len(cmds),
    }


def _level(level: Any) -> int:
    """A DiagnosticStatus level as int (rclpy gives bytes, rosbags an int)."""
    return int.from_bytes(level, "little") if isinstance(level, bytes) else int(level)


def _lines(text: str) -> list[str]:
    """The bringup's own lines (not the nodes' output)."""
    return [ln.split("] ", 1)[1][:120] for ln in text.splitlines() if ln.startswith("[soft-bringup]")][:6]


def _md(rows: list[dict], cmd: str) -> str:
    out = [
        "# Fault injection on the running graphs",
        "",
        f"`{cmd}` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs at the end)",
        "",
        "safe: every /bellow<k>/pressure <= 1 kPa (s after the fault, measured live by the benchmark node); "
        "back: the killed node's topic again after it went quiet; control: non-zero commands again after the "
        "zero ones (after the reset through /pbac/reset if the controller latched); others exited: nodes "
        "other than the killed one that the bringup saw exit.",
        "",
        "| graph | fault | max bellow before [kPa] | zero command [s] | safe [s] | node back [s] "
        "| control back [s] | others exited | controller reported | bringup reported |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["graph"] == "replay":
            out.append(
                f"| replay | {r['fault']} | - | - | - | - | {r['control_back_s']} after each of "
                f"{r['jumps']} jumps | - "
                f"| {'; '.join(r['statuses'])} (pbac alive: {r['pbac_alive']}; {r['nonzero_commands']} of "
                f"{r['commands']} commands non-zero) | - |"
            )
            continue
        if r["fault"] == "SIGKILL soft-bag record":
            out.append(
                f"| {r['graph']} | {r['fault']} | - | - | - | - | - | - | - | "
                f"reindex kept {r['kept_messages']} "
                f"messages, dropped a {r['dropped_tail_bytes']} B tail; last kept message "
                f"{r['data_lost_s']} s before the kill |"
            )
            continue
        extra = f" ({'; '.join(r['flood'])})" if r.get("flood") else ""
        ready = "" if r.get("controlling_before") else " (not controlling before the fault)"
        out.append(
            f"| {r['graph']} | {r['fault']}{extra}{ready} | {r.get('p_max_before_kpa')} | "
            f"{r.get('zero_command_s')} | {r.get('safe_s')} | {r.get('node_back_s')} | "
            f"{r.get('control_back_s')} | {', '.join(r.get('others_exited', [])) or 'none'} | "
            f"{'; '.join(r.get('pbac_status', [])) or '-'} (reset: {r.get('reset')}) | "
            f"{'; '.join(ln for ln in r.get('bringup', []) if 'started' not in ln) or '-'} |"
        )
    return "\n".join(out) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--graphs", nargs="+", default=["sim", "hw", "replay"], choices=["sim", "hw", "replay"])
    ap.add_argument("--settle", type=float, default=8.0, help="seconds between faults")
    ap.add_argument("--recover", type=float, default=3.0, help="seconds after a kill before the reset")
    ap.add_argument("--imu-error-rate", type=float, default=0.2, help="fake IMU bus error rate (hw graph)")
    ap.add_argument("--keep", type=Path, help="copy the repaired bags and logs into this directory")
    args = ap.parse_args()
    rows: list[dict] = []
    for name in args.graphs:
        with tempfile.TemporaryDirectory(prefix=f"bench_faults_{name}_") as d:
            if name == "replay":
                rows.append(clock_jump(Path(d)))
                print(rows[-1], flush=True)
            else:
                rows += run_graph(name, Path(d), args.settle, args.recover, args.imu_error_rate)
            if args.keep:
                import shutil

                shutil.copytree(d, args.keep / name, dirs_exist_ok=True)
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / "faults.json").write_text(json.dumps(rows, indent=1, default=str))  # after every graph
    cmd = "nice python benchmarks/bench_faults.py " + " ".join(sys.argv[1:])
    text = _md(rows, cmd.strip())
    (RESULTS / "faults.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
