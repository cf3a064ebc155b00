"""Helpers for the DDS tests: isolated environments, child processes, small publisher/listener.

Import from the tests (``import _dds``); also runnable as a script for the child processes::

    python tests/_dds.py pattern N PERIOD_S          # publish N JointStates with a 1:2:3 period pattern
    python tests/_dds.py listen OUT.json DURATION_S TOPIC:TYPE [...]   # record receive/source times
    python tests/_dds.py probe_plant OUT.json        # command latency, bad commands, watchdog
    python tests/_dds.py stalls OUT.json DURATION_S CPU  # stalls seen by a SCHED_FIFO loop on CPU
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PY = sys.executable


def dds_env(tmp_path: Path, **extra: str) -> dict[str, str]:
    """Environment for one test: random ROS_DOMAIN_ID, localhost discovery, ROS_LOG_DIR in tmp_path."""
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(random.Random(os.getpid() * 7919 + time.time_ns()).randint(1, 100)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_LOG_DIR=str(tmp_path / "roslog"),
        PYTHONUNBUFFERED="1",
        RCUTILS_COLORIZED_OUTPUT="0",
        RCUTILS_LOGGING_BUFFERED_STREAM="0",
    )
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.update(extra)
    return env


class Procs:
    """Child processes of one test; each in its own session, logs in files; ``stop_all`` in teardown."""

    def __init__(self, tmp_path: Path, env: dict[str, str]) -> None:
        self.tmp = tmp_path
        self.env = env
        self.procs: list[tuple[str, subprocess.Popen]] = []

    def start(self, name: str, cmd: list[str], **kw: Any) -> subprocess.Popen:
        """Start ``cmd`` with stdout+stderr in ``tmp/<name>.log``."""
        log = open(self.tmp / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
        p = subprocess.Popen(
            cmd,
            env=kw.pop("env", self.env),
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            cwd=kw.pop("cwd", ROOT),
            **kw,
        )
        self.procs.append((name, p))
        return p

    def log(self, name: str) -> str:
        """Text of a child's log so far."""
        path = self.tmp / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def stop(self, p: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 5.0) -> int:
        """Signal ``p``; escalate to SIGKILL after ``timeout`` s; returns its exit status."""
        if p.poll() is None:
            try:
                p.send_signal(sig)
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        return p.returncode

    def stop_all(self) -> None:
        """SIGINT everything still running, then SIGKILL what does not stop."""
        for _name, p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        t_end = time.monotonic() + 5
        for _name, p in self.procs:
            try:
                p.wait(max(0.1, t_end - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)


def wait_for(pred: Any, timeout: float, period: float = 0.05) -> bool:
    """Poll ``pred()`` until true or ``timeout`` s passed."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(period)
    return bool(pred())


# ---------------------------------------------------------------- child-process programs


def _pattern(n: int, period: float) -> None:
    """Publish a latched /robot_description and n JointStates (position = index) at a 1:2:3 period pattern."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node("pattern_pub")
    latched = node.create_publisher(
        String, "/robot_description", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    )
    latched.publish(String(data="robot: {name: test}"))
    pub = node.create_publisher(JointState, "/joint_states", 10)
    wait_for(lambda: pub.get_subscription_count() > 0, 15.0)
    time.sleep(1.0)
    t = time.monotonic()
    for i in range(n):
        msg = JointState()
        msg.name = ["link1_elongation"]
        msg.position = [float(i)]
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 1_000_000_000)
        pub.publish(msg)
        t += period * (0.5 + 0.5 * (i % 3))
        time.sleep(max(0.0, t - time.monotonic()))
    print(f"published {n}", flush=True)
    time.sleep(1.0)
    rclpy.try_shutdown()


def _listen(out: str, duration: float, specs: list[str]) -> None:
    """Subscribe to TOPIC:TYPE specs; write [[topic, received_ns, source_ns, raw hex]] to ``out`` as JSON."""
    import importlib

    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile

    try:  # receive timestamps are taken when the DDS thread wakes up: keep it on time on a loaded machine
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except OSError:
        pass
    rclpy.init()
    node = rclpy.create_node("listener")
    got: list[list[Any]] = []
    for spec in specs:
        topic, msgtype = spec.split(":")
        pkg, kind, name = msgtype.split("/")
        cls = getattr(importlib.import_module(f"{pkg}.{kind}"), name)
        qos = QoSProfile(depth=1000)
        if topic == "/robot_description":
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL

        def cb(data: bytes, info: dict, topic: str = topic) -> None:
            got.append([topic, info["received_timestamp"], info["source_timestamp"], data.hex()])

        node.create_subscription(cls, topic, cb, qos, raw=True)
    print("listening", flush=True)
    t_end = time.monotonic() + duration
    try:
        while time.monotonic() < t_end:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        Path(out).write_text(json.dumps(got))
        rclpy.try_shutdown()


def _probe_plant(out: str, n_bellows: int = 3) -> None:
    """Exercise a running plant (or driver) through /pressure/command and /bellow1/pressure.

    Writes JSON: ``latency_ms`` (command -> first pressure message that moved > 1 kPa, from the
    command's send time to the DDS receive time of that message), ``bad`` (readings while only bad
    commands arrive), ``held`` (the level before), ``vent_ms`` (last valid command -> first reading
    clearly below the held level).
    """
    import rclpy
    from sensor_msgs.msg import FluidPressure
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node("plant_probe")
    readings: list[tuple[int, float]] = []
    node.create_subscription(
        FluidPressure,
        "/bellow1/pressure",
        lambda m, i: readings.append((i["received_timestamp"], m.fluid_pressure)),
        100,
    )
    pub = node.create_publisher(Float64MultiArray, "/pressure/command", 10)

    def spin_for(seconds: float, command: list[float] | None = None, period: float = 0.02) -> None:
        t_end = time.monotonic() + seconds
        next_send = time.monotonic()
        while time.monotonic() < t_end:
            if command is not None and time.monotonic() >= next_send:
                pub.publish(Float64MultiArray(data=command))
                next_send += period
            rclpy.spin_once(node, timeout_sec=0.001)

    result: dict[str, Any] = {}
    t_end = time.monotonic() + 60  # a first start may JIT-compile the model kernels for ~20 s
    while (pub.get_subscription_count() == 0 or not readings) and time.monotonic() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    zero = [0.0] * n_bellows
    spin_for(1.0, zero)
    lat = []
    for i in range(6):
        level = 50_000.0 if i % 2 == 0 else 0.0
        cmd = [level] + [0.0] * (n_bellows - 1)
        before = readings[-1][1]
        t_send = time.time_ns()
        pub.publish(Float64MultiArray(data=cmd))
        got = None
        t_stop = time.monotonic() + 1.0
        next_send = time.monotonic() + 0.02
        while time.monotonic() < t_stop:
            rclpy.spin_once(node, timeout_sec=0.0005)
            if got is None:
                for rt, v in readings[-5:]:
                    if rt > t_send and abs(v - before) > 1000.0:
                        got = (rt - t_send) * 1e-6
                        break
            if time.monotonic() >= next_send:
                pub.publish(Float64MultiArray(data=cmd))
                next_send += 0.02
        lat.append(got)
    result["latency_ms"] = lat
    # bad commands: hold 30 kPa, then 0.12 s of NaN / wrong-length commands only
    spin_for(0.6, [30_000.0] + [0.0] * (n_bellows - 1))
    result["held"] = readings[-1][1]
    n0 = len(readings)
    bad = [[float("nan")] + [0.0] * (n_bellows - 1), [1.0] * (n_bellows + 1)]
    t_bad_end = time.monotonic() + 0.12
    k = 0
    while time.monotonic() < t_bad_end:
        pub.publish(Float64MultiArray(data=bad[k % 2]))
        k += 1
        spin_for(0.02)
    result["bad"] = [v for _t, v in readings[n0:]]
    # watchdog: hold 40 kPa, then silence
    spin_for(0.6, [40_000.0] + [0.0] * (n_bellows - 1))
    held = readings[-1][1]
    t_last = time.time_ns()
    pub.publish(Float64MultiArray(data=[40_000.0] + [0.0] * (n_bellows - 1)))
    n0 = len(readings)
    spin_for(0.6)
    vent = next(((rt - t_last) * 1e-6 for rt, v in readings[n0:] if v < held - 2000.0), None)
    result["vent_ms"] = vent
    Path(out).write_text(json.dumps(result))
    print("probe done", flush=True)
    rclpy.try_shutdown()


def _stalls(out: str, duration: float, cpu: int, period_ns: int = 500_000, min_ns: int = 500_000) -> None:
    """Control measurement for timing tests: a SCHED_FIFO loop pinned to ``cpu`` that wakes every
    ``period_ns`` and writes [[wall_ns, late_ns]] for every wake-up later than ``min_ns`` (stalls of that
    CPU that no process there avoids: the VM's or the kernel's)."""
    try:
        os.sched_setaffinity(0, {cpu})
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(30))
    except OSError:
        pass
    stalls: list[list[int]] = []
    print("stall probe running", flush=True)
    target = time.monotonic_ns()
    end = target + int(duration * 1e9)
    while target < end:
        target += period_ns
        dt = target - time.monotonic_ns()
        if dt > 0:
            time.sleep(dt * 1e-9)
        late = time.monotonic_ns() - target
        if late > min_ns:
            stalls.append([time.time_ns() - late, late])
            target = time.monotonic_ns()
    Path(out).write_text(json.dumps(stalls))


if __name__ == "__main__":
    if sys.argv[1] == "pattern":
        _pattern(int(sys.argv[2]), float(sys.argv[3]))
    elif sys.argv[1] == "listen":
        _listen(sys.argv[2], float(sys.argv[3]), sys.argv[4:])
    elif sys.argv[1] == "stalls":
        _stalls(sys.argv[2], float(sys.argv[3]), int(sys.argv[4]))
    elif sys.argv[1] == "probe_plant":
        _probe_plant(sys.argv[2])
