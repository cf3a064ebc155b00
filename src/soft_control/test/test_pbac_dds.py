"""DDS test: the pbac node (separate process) with a fake plant (separate process) tracks a set-point,
then goes to zero pressure with a latched fault when the plant stops publishing, and a reset clears it."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

HERE = Path(__file__).resolve().parent
ROBOT = {
    "name": "trunk1",
    "gravity": [0.0, 0.0, 9.81],
    "links": [{"length": 0.0644, "mass": 0.0173, "radius": 0.02}],
    "payload_mass": 0.0,
}


def _effects(ratio: float, payload: float) -> dict:
    """Example 3.7 effects (soft_control.core.scenarios) with the stiffness scaled by ratio."""
    from soft_control.core.scenarios import ALPHA_SI, example_effects
    from soft_model.core.description import RobotDescription

    a = list(ALPHA_SI)
    for j in (0, 1, 3, 4):
        a[j] *= ratio
    return example_effects(RobotDescription.from_dict(ROBOT), a, payload)


def _pbac_exe() -> list[str]:
    exe = Path(sys.executable).with_name("pbac")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "soft_control.ros.pbac_node"]


@pytest.fixture()
def ros_env(tmp_path: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(random.randint(30, 200))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_LOG_DIR"] = str(tmp_path / "log")
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR")})
    return env


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def test_pbac_node_tracks_setpoint_and_times_out(ros_env: dict[str, str], tmp_path: Path) -> None:
    rclpy = pytest.importorskip("rclpy")
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String

    plant_file = tmp_path / "plant.yaml"
    plant_file.write_text(yaml.safe_dump({"robot": ROBOT, "effects": _effects(1.0, 0.1)}))
    ctrl_file = tmp_path / "ctrl.yaml"  # wrong stiffness and payload: adapted
    ctrl_file.write_text(yaml.safe_dump({"robot": ROBOT, "effects": _effects(0.9, 0.09)}))
    plant = subprocess.Popen(
        [sys.executable, str(HERE / "fake_plant.py"), str(plant_file), "250"], env=ros_env
    )
    node_p = subprocess.Popen(
        _pbac_exe()
        + [
            "--ros-args",
            "-p",
            f"model_file:={ctrl_file}",
            "-p",
            "reference:=setpoint",
            "-p",
            "setpoint:=[0.01, 15.0, -5.0]",
            "-p",
            "ramp_time:=1.0",
            "-p",
            "rate_hz:=250.0",
            "-p",
            "Lambda:=[3.0, 3.0, 3.0]",
            "-p",
            "state_timeout:=0.5",
            # robust to a loaded machine (timer rate may drop far below 250 Hz): low eps gains and the
            # desired-compensation variant (no stiffness feedback through the sampled state)
            "-p",
            "kp:=[1.0, 5.0e-5, 5.0e-5]",
            "-p",
            "kd:=[0.01, 1.0e-5, 1.0e-5]",
            "-p",
            "compensation:=desired",
        ],
        env=ros_env,
    )
    rclpy.init()
    node = rclpy.create_node("pbac_test_probe")
    got: dict[str, list] = {"err": [], "cmd": [], "status": [], "par": []}
    node.create_subscription(
        JointState, "/pbac/error", lambda m: got["err"].append((time.monotonic(), np.array(m.position))), 10
    )
    node.create_subscription(
        Float64MultiArray,
        "/pressure/command",
        lambda m: got["cmd"].append((time.monotonic(), np.array(m.data))),
        10,
    )
    node.create_subscription(
        Float64MultiArray,
        "/pbac/parameters",
        lambda m: got["par"].append([d.label for d in m.layout.dim]),
        10,
    )
    node.create_subscription(
        DiagnosticArray,
        "/pbac/status",
        lambda m: got["status"].append((time.monotonic(), m.status[0].level, m.status[0].message)),
        10,
    )
    reset_pub = node.create_publisher(String, "/pbac/reset", 10)
    stop_pub = node.create_publisher(String, "/fake_plant/stop", 10)
    try:
        # start-up (imports, numba compilation of a fresh cache) can take minutes on a loaded machine
        t0 = time.monotonic()
        while time.monotonic() - t0 < 300.0 and not got["err"]:
            rclpy.spin_once(node, timeout_sec=0.05)
            assert node_p.poll() is None, "pbac node exited"
            assert plant.poll() is None, "fake plant exited"
        t0 = time.monotonic()
        while got["err"] and time.monotonic() - t0 < 6.0:
            rclpy.spin_once(node, timeout_sec=0.05)
            assert node_p.poll() is None, "pbac node exited"
        assert got["err"], "no /pbac/error received"
        e_final = got["err"][-1][1]
        assert abs(e_final[0]) < 2e-3 and np.all(np.abs(e_final[1:]) < 0.5), e_final
        assert got["par"] and "tip_payload.mass" in got["par"][-1]
        # the fake plant stops publishing: zero pressure and a latched fault
        stop_pub.publish(String(data="stop"))
        t1 = time.monotonic()
        while time.monotonic() - t1 < 20.0 and not (got["status"] and got["status"][-1][1] in (2, b"\x02")):
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() - t1 > 1.0 and int(time.monotonic() - t1) % 2 == 0:
                stop_pub.publish(String(data="stop"))
        levels = [s[1] for s in got["status"]]
        assert any(lv in (2, b"\x02") for lv in levels), got["status"][-3:]
        t_fault = next(t for t, lv, _ in got["status"] if lv in (2, b"\x02"))
        t2 = time.monotonic()
        while time.monotonic() - t2 < 0.5:
            rclpy.spin_once(node, timeout_sec=0.05)
        after = [c for t, c in got["cmd"] if t > t_fault + 0.1]
        assert after and all(np.all(c == 0.0) for c in after)
        assert "state lost" in next(m for _, lv, m in got["status"] if lv in (2, b"\x02"))
        # latched: still faulted; a reset without fresh states keeps zero pressure
        reset_pub.publish(String(data="fault"))
        t3 = time.monotonic()
        while time.monotonic() - t3 < 1.0:
            rclpy.spin_once(node, timeout_sec=0.05)
        late = [c for t, c in got["cmd"] if t > t3 + 0.3]
        assert late and all(np.all(c == 0.0) for c in late)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        _stop(node_p)
        _stop(plant)


# ------------------------------------------------------------------ gaps, faults, reset on the node's clock
def _model_file(tmp_path: Path) -> Path:
    path = tmp_path / "ctrl.yaml"
    path.write_text(yaml.safe_dump({"robot": ROBOT, "effects": _effects(1.0, 0.1)}))
    return path


class _SimClockProbe:
    """The test's side of the graph: /clock (sim time it controls), states, and what the node sends."""

    def __init__(self, rclpy: object, ns: str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger

        self.rclpy = rclpy
        self.node = rclpy.create_node("pbac_gap_probe")  # type: ignore[attr-defined]
        self.Clock, self.JointState = Clock, JointState
        self.t_ns = 1_000_000_000_000
        self.clock = self.node.create_publisher(Clock, "/clock", 10)
        self.state = self.node.create_publisher(JointState, f"{ns}/joint_states", 10)
        self.cmd: list[tuple[int, np.ndarray]] = []  # (sim time when received, command)
        self.root_cmd: list[np.ndarray] = []
        self.diag: list[tuple[int, int, str]] = []  # (sim time, level, message)
        self.node.create_subscription(
            Float64MultiArray,
            f"{ns}/pressure/command",
            lambda m: self.cmd.append((self.t_ns, np.array(m.data))),
            50,
        )
        self.node.create_subscription(
            Float64MultiArray, "/pressure/command", lambda m: self.root_cmd.append(np.array(m.data)), 50
        )
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)
        self.reset = self.node.create_client(Trigger, f"{ns}/pbac/reset")
        self.Trigger = Trigger
        self.names = ["link1_elongation", "link1_curvature_x", "link1_curvature_y"]

    def _on_diag(self, msg: object) -> None:
        for st in msg.status:  # type: ignore[attr-defined]
            if st.name.endswith("pbac"):
                self.diag.append(
                    (
                        self.t_ns,
                        int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level),
                        st.message,
                    )
                )

    def spin(self, seconds: float) -> None:
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            self.rclpy.spin_once(self.node, timeout_sec=0.002)  # type: ignore[attr-defined]

    def advance(self, sim_s: float, states: bool, step_s: float = 0.01) -> None:
        """Advance the sim clock in steps of step_s (one state per step if ``states``), ~5 ms wall each."""
        for _ in range(int(round(sim_s / step_s))):
            self.t_ns += int(step_s * 1e9)
            c = self.Clock()
            c.clock.sec, c.clock.nanosec = divmod(self.t_ns, 1_000_000_000)
            self.clock.publish(c)
            if states:
                js = self.JointState()
                conv_fill(js, self.names, [0.0, 1.0, 0.0], [0.0, 0.0, 0.0], self.t_ns)
                self.state.publish(js)
            self.spin(0.005)


def conv_fill(msg: object, names: list[str], q: list[float], qd: list[float], t_ns: int) -> None:
    from soft_model import conversions as conv

    conv.fill_joint_state(msg, names, np.array(q), np.array(qd), t_ns=t_ns)


@pytest.mark.timeout(600)
def test_pbac_gap_fault_and_trigger_reset_on_sim_time(ros_env: dict[str, str], tmp_path: Path) -> None:
    """Over DDS, sim time driven by the test (``use_sim_time``), the node in namespace /robot1:
    a short gap (0.15 s > state_timeout 0.1 s) gives zero pressure and resumes without a fault; frozen
    sim time is no gap however long the wall pause; a long gap (1.2 s > latch_after 1 s) latches;
    the Trigger service ~/reset clears it. Nothing reaches the root namespace's /pressure/command."""
    rclpy = pytest.importorskip("rclpy")
    ns = "/robot1"
    node_p = subprocess.Popen(
        _pbac_exe()
        + [
            "--ros-args",
            "-r",
            f"__ns:={ns}",
            "-p",
            "use_sim_time:=true",
            "-p",
            f"model_file:={_model_file(tmp_path)}",
            "-p",
            "setpoint:=[0.01, 15.0, -5.0]",
            "-p",
            "ramp_time:=0.2",
            "-p",
            "rate_hz:=100.0",
            "-p",
            "state_timeout:=0.1",
            "-p",
            "latch_after:=1.0",
            "-p",
            "monitor_every:=5",
        ],
        env=ros_env,
    )
    rclpy.init()
    probe = _SimClockProbe(rclpy, ns)
    try:
        t0 = time.monotonic()  # start-up: imports and the law's warm-up (minutes with a cold numba cache
        while not probe.cmd and time.monotonic() - t0 < 500.0:  # on a loaded machine: a wait, not a check)
            probe.advance(0.01, states=True)
            assert node_p.poll() is None, "pbac node exited"
        assert probe.cmd, "no command from /robot1/pbac"
        probe.advance(1.0, states=True)
        tracking = [c for _t, c in probe.cmd[-20:]]
        assert all(np.any(c != 0.0) for c in tracking), tracking[-3:]

        # frozen sim time: a long wall pause without states is no gap on the node's clock
        n_diag = len(probe.diag)
        probe.spin(0.6)
        assert not any("gap" in m for _t, _lv, m in probe.diag[n_diag:]), probe.diag[n_diag:]

        # short gap: zero pressure from 0.1 s on, then control resumes without a fault
        t_last = probe.t_ns
        probe.advance(0.15, states=False)
        probe.advance(0.3, states=True)
        during = [c for t, c in probe.cmd if t_last + 0.13e9 <= t <= t_last + 0.15e9]
        assert during and all(np.all(c == 0.0) for c in during), during
        msgs = [(lv, m) for t, lv, m in probe.diag if t > t_last]
        assert any(lv == 1 and m.startswith("state gap") for lv, m in msgs), msgs
        assert any("state back after a 0.1" in m for _lv, m in msgs), msgs
        assert not any(lv == 2 for lv, _m in msgs), msgs
        assert all(np.any(c != 0.0) for t, c in probe.cmd if t > t_last + 0.35e9)

        # long gap: latched; returning states keep zero pressure
        t_last = probe.t_ns
        probe.advance(1.2, states=False)
        probe.advance(0.3, states=True)
        assert any(lv == 2 and "state lost" in m for t, lv, m in probe.diag if t > t_last), probe.diag[-5:]
        after = [c for t, c in probe.cmd if t > t_last + 1.1e9]
        assert after and all(np.all(c == 0.0) for c in after)

        # the Trigger service clears the fault; control resumes with the next states
        assert probe.reset.wait_for_service(timeout_sec=10.0)
        fut = probe.reset.call_async(probe.Trigger.Request())
        t1 = time.monotonic()
        while not fut.done() and time.monotonic() - t1 < 10.0:
            probe.spin(0.01)
        assert fut.done() and fut.result().success and "cleared: state lost" in fut.result().message
        t_reset = probe.t_ns
        probe.advance(0.5, states=True)
        assert any(np.any(c != 0.0) for t, c in probe.cmd if t > t_reset + 0.1e9)
        assert not probe.root_cmd, "a namespaced controller published on the root /pressure/command"
    finally:
        probe.node.destroy_node()
        rclpy.try_shutdown()
        _stop(node_p)
