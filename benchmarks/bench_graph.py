"""Benchmarks of the ROS graph tools: plant real-time factor, recorder throughput, bag size per minute.

Run: ``python benchmarks/bench_graph.py [--quick]`` (from the repository root, venv active).
Writes ``benchmarks/results/graph.json`` and ``benchmarks/results/graph.md``.

- ``plant_rtf_core``: simulated seconds per wall second of the plant's stepper alone
  (``TrapezoidStepper`` on config/plant_model.yaml) at 500 Hz and 1 kHz;
- ``plant_rtf_node``: the ``plant`` node in ``time_mode:=fast`` (every stream published, no
  sleeping), from the span of its ``/clock`` against wall time, recorded by ``soft-bag record``;
- ``recorder``: a publisher process sends JointStates as fast as it can; messages/s published and
  recorded, and how many were lost;
- ``bag_size``: bag bytes per minute of the plant's streams in real time (config/plant.yaml rates,
  ``/joint_states`` on), from a 10 s recording.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
PY = sys.executable

_BLAST = r"""
import sys, time, rclpy
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node("blaster")
pub = node.create_publisher(JointState, "/blast", QoSProfile(depth=1000))
t_end = time.monotonic() + 20
while pub.get_subscription_count() == 0 and time.monotonic() < t_end:
    time.sleep(0.02)
time.sleep(1.0)
n = int(sys.argv[1]); rate = float(sys.argv[2]); msg = JointState()
msg.name = ["link1_elongation", "link1_curvature_x", "link1_curvature_y"]
t0 = time.perf_counter()
for i in range(n):
    msg.position = [float(i), 0.0, 0.0]
    pub.publish(msg)
    if rate > 0:
        time.sleep(max(0.0, t0 + (i + 1) / rate - time.perf_counter()))
dt = time.perf_counter() - t0
print(f"{n} {dt}", flush=True)
time.sleep(2.0)
rclpy.try_shutdown()
"""


def _env(tmp: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(random.randint(120, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_LOG_DIR=str(tmp / "log"),
        PYTHONUNBUFFERED="1",
        RCUTILS_LOGGING_BUFFERED_STREAM="0",
    )
    return env


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def bench_core(seconds: float) -> dict[str, Any]:
    """Stepper alone: RTF at 500 Hz and 1 kHz (after a JIT warm-up)."""
    from soft_model.core.integrate import TimeSettings, TrapezoidStepper
    from soft_model.tools.modelfile import load_model_file

    model = load_model_file(ROOT / "config" / "plant_model.yaml").build()
    out = {}
    u = np.array([40e3, 0.0, 10e3])
    for rate in (500.0, 1000.0):
        s = TrapezoidStepper(model, TimeSettings(f_s=rate))
        s.reset(0.0, model.initial_state(np.zeros(model.nq)), np.zeros(3))
        for _ in range(50):
            s.step(u)
        n = int(seconds * rate)
        t0 = time.perf_counter()
        for _ in range(n):
            s.step(u)
        wall = time.perf_counter() - t0
        out[f"{int(rate)}Hz"] = {"rtf": n / rate / wall, "step_us": wall / n * 1e6}
    return out


def _info(bag: Path) -> Any:
    from soft_model.tools.bag_cli import bag_info

    return bag_info(bag)


def bench_node_fast(tmp: Path, seconds: float) -> dict[str, Any]:
    """plant in fast mode: RTF from /clock span vs wall span (receive times)."""
    env = _env(tmp)
    plant = subprocess.Popen(
        [
            PY,
            "-m",
            "soft_model.ros.plant_node",
            "--ros-args",
            "--params-file",
            str(ROOT / "config" / "plant.yaml"),
            "-p",
            "time_mode:=fast",
        ],
        env=env,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    bag = tmp / "fast"
    try:
        subprocess.run(
            [
                PY,
                "-m",
                "soft_model.tools.bag_cli",
                "record",
                "-o",
                str(bag),
                "/clock",
                "--duration",
                str(seconds + 3),
            ],
            env=env,
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
    finally:
        _stop(plant)
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as r:
        pts = [(t, ts.deserialize_cdr(d, c.msgtype).clock) for c, t, d in r.messages()]
    recv = np.array([t for t, _ in pts], dtype=np.int64)
    sim = np.array([c.sec * 1_000_000_000 + c.nanosec for _, c in pts], dtype=np.int64)
    keep = recv >= recv[0] + 1_000_000_000  # skip the first second (discovery)
    rtf = float((sim[keep][-1] - sim[keep][0]) / (recv[keep][-1] - recv[keep][0]))
    return {"rate_hz": 500.0, "rtf": rtf, "clock_messages": int(keep.sum())}


def bench_recorder(tmp: Path, n: int, rate: float = 0.0) -> dict[str, Any]:
    """Publisher sending n JointStates at ``rate`` msg/s (0: as fast as it can); recorder rate and loss."""
    env = _env(tmp)
    bag = tmp / f"blast{int(rate)}"
    rec = subprocess.Popen(
        [PY, "-m", "soft_model.tools.bag_cli", "record", "-o", str(bag), "/blast"],
        env=env,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        pub = subprocess.run(
            [PY, "-c", _BLAST, str(n), str(rate)],
            env=env,
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        sent, pub_s = pub.stdout.split()
        time.sleep(1.0)
    finally:
        _stop(rec)
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        ts = np.array([t for _c, t, _d in r.messages()], dtype=np.int64)
    span = (ts[-1] - ts[0]) * 1e-9 if ts.size > 1 else float("nan")
    return {
        "published": int(sent),
        "publish_rate_msg_s": int(sent) / float(pub_s),
        "recorded": int(ts.size),
        "recorded_rate_msg_s": ts.size / span,
        "lost": int(sent) - int(ts.size),
        "bag_bytes": sum(p.stat().st_size for p in bag.iterdir()),
    }


def bench_bag_size(tmp: Path, seconds: float) -> dict[str, Any]:
    """Bag bytes per minute of the plant's streams (plant.yaml rates + measured /joint_states)."""
    env = _env(tmp)
    plant = subprocess.Popen(
        [
            PY,
            "-m",
            "soft_model.ros.plant_node",
            "--ros-args",
            "--params-file",
            str(ROOT / "config" / "plant.yaml"),
            "-p",
            "publish_joint_states:=true",
        ],
        env=env,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    bag = tmp / "plant"
    try:
        time.sleep(4.0)
        subprocess.run(
            [
                PY,
                "-m",
                "soft_model.tools.bag_cli",
                "record",
                "-o",
                str(bag),
                "--all",
                "--exclude",
                "^/(rosout|parameter_events)$",
                "--duration",
                str(seconds),
            ],
            env=env,
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
    finally:
        _stop(plant)
    info = _info(bag)
    return {
        "seconds": info.duration_s,
        "messages": info.count,
        "bytes": info.size_bytes,
        "mb_per_minute": info.size_bytes / info.duration_s * 60 / 1e6,
        "messages_per_s": info.count / info.duration_s,
        "topics": {t.topic: round(t.rate_hz, 1) for t in info.topics},
    }


def main() -> int:
    """Run the benchmarks and write the results."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    a = ap.parse_args()
    RESULTS.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        res: dict[str, Any] = {
            "machine": {
                "cpus": os.cpu_count(),
                "python": platform.python_version(),
                "load_avg_at_start": os.getloadavg()[0],
                "date_utc": time.strftime("%Y-%m-%dT%H:%MZ", time.gmtime()),
            },
            "plant_rtf_core": bench_core(2.0 if a.quick else 5.0),
            "plant_rtf_node": bench_node_fast(tmp, 4.0 if a.quick else 8.0),
            "recorder": bench_recorder(tmp, 10000 if a.quick else 30000),
            "recorder_paced_2000": bench_recorder(tmp, 6000 if a.quick else 20000, 2000.0),
            "bag_size": bench_bag_size(tmp, 6.0 if a.quick else 10.0),
        }
        res["machine"]["load_avg_at_end"] = os.getloadavg()[0]
    (RESULTS / "graph.json").write_text(json.dumps(res, indent=2))
    c, n, r, b = res["plant_rtf_core"], res["plant_rtf_node"], res["recorder"], res["bag_size"]
    rp = res["recorder_paced_2000"]
    md = [
        "# ROS graph benchmarks (`python benchmarks/bench_graph.py`)",
        "",
        f"Machine: {res['machine']['cpus']} CPUs, Python {res['machine']['python']}, load average "
        f"{res['machine']['load_avg_at_start']:.1f} -> {res['machine']['load_avg_at_end']:.1f} "
        "(shared machine), "
        f"{res['machine']['date_utc']}.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| plant stepper alone, 500 Hz: real-time factor / step | {c['500Hz']['rtf']:.2f} / "
        f"{c['500Hz']['step_us']:.0f} us |",
        f"| plant stepper alone, 1 kHz: real-time factor / step | {c['1000Hz']['rtf']:.2f} / "
        f"{c['1000Hz']['step_us']:.0f} us |",
        f"| plant node, fast mode, 500 Hz, all streams published: real-time factor | {n['rtf']:.2f} |",
        f"| recorder: messages/s recorded (publisher sent {r['publish_rate_msg_s']:.0f}/s) | "
        f"{r['recorded_rate_msg_s']:.0f} ({r['lost']} of {r['published']} lost) |",
        f"| recorder, publisher paced at 2000 msg/s: messages/s recorded | "
        f"{rp['recorded_rate_msg_s']:.0f} ({rp['lost']} of {rp['published']} lost) |",
        f"| bag size of the plant's streams ({b['messages_per_s']:.0f} msg/s) | "
        f"{b['mb_per_minute']:.2f} MB/min |",
        "",
        "Recorded rates of the plant's streams [Hz]: "
        + ", ".join(f"`{k}` {v}" for k, v in b["topics"].items()),
        "",
    ]
    (RESULTS / "graph.md").write_text("\n".join(md))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
