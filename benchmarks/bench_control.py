"""Benchmark of soft_control: per-call cost of the laws, the node's timer, the closed loop over ROS.

    python benchmarks/bench_control.py [--duration 60] [--rate 250] [--skip-ros]

Writes benchmarks/results/control.json and control.md:

1. ``law_cost``: microseconds per ``step`` of PBAC / PD+gravity / computed torque on the Example 3.7
   control model (one spatial sweep, n_s = 60), mean, p50, p99 over 2000 calls.
2. ``ros_loop``: ``plant`` (soft_model, Example 3.7 true model, measured /joint_states at 250 Hz,
   regulator lag and noise of config/plant.yaml) -> ``pbac`` (initial estimates 0.75/0.45/0.65 x
   truth, eq. 3.61 reference; config/pbac.yaml gains, state_timeout 0.5 s) -> plant, over DDS for
   ``--duration`` s: the node's timer rate and p99 jitter (from /pbac/status, measured inside the
   node), the steady-state joint and tip tracking error (from /pbac/error and /pbac/reference,
   t >= duration / 2) and the final estimates.
   Falls back to the test fake plant when the ``plant`` executable is absent.
Also records the machine's load average, which dominates the timing figures on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"
STATE_TIMEOUT = 0.5
"""[s] the node's default is 0.1 s; on the shared, loaded machine the plant's /joint_states stalls for
more than 0.1 s now and then, which (correctly) latches a fault and ends the measurement."""


def law_cost(n: int = 2000) -> dict:
    """Per-call cost of the three laws [us]."""
    from soft_control.core.baselines import ComputedTorque, CTGains, PDGains, PDGravity
    from soft_control.core.pbac import PBAC
    from soft_control.core.scenarios import example_3_7

    sc = example_3_7()
    laws = {
        "pbac": PBAC(sc.control_model, sc.gains, sc.limits, theta0=sc.theta0),
        "pd_gravity": PDGravity(sc.control_model, PDGains(sc.gains.Kp, sc.gains.Kd), sc.limits,
                                theta=sc.theta0),
        "computed_torque": ComputedTorque(sc.control_model, CTGains(np.full(3, 10.0), np.ones(3)), sc.limits,
                                          theta=sc.theta0),
    }
    rng = np.random.default_rng(0)
    out = {}
    for name, law in laws.items():
        times = []
        for k in range(n):
            q = np.array([0.01, 20.0, -10.0]) + rng.normal(size=3) * [0.005, 5.0, 5.0]
            qd = rng.normal(size=3) * [0.01, 20.0, 20.0]
            ref = sc.reference.sample(k * 0.002)
            t0 = time.perf_counter()
            law.step(k * 0.002, q, qd, ref, 0.002)
            times.append(time.perf_counter() - t0)
        us = 1e6 * np.array(times[50:])
        out[name] = {"mean_us": float(us.mean()), "p50_us": float(np.percentile(us, 50)),
                     "p99_us": float(np.percentile(us, 99))}
    return out


def _status(m: object) -> dict:
    """Values of the first DiagnosticStatus of a /pbac/status message, plus level (int) and message."""
    st = m.status[0]  # type: ignore[attr-defined]
    level = int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level)
    return {kv.key: kv.value for kv in st.values} | {"level": level, "message": st.message}


def _isolated_env(tmp: Path) -> dict[str, str]:
    """Environment of the benchmark's nodes (random ROS_DOMAIN_ID, localhost, logs in tmp), also set
    for this process so that its probe node joins the same domain."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(random.randint(100, 200)), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp / "log"))
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR")})
    return env


def _write_models(tmp: Path) -> tuple[Path, Path]:
    from soft_control.core.scenarios import ALPHA_SI, INITIAL_RATIO, PAYLOAD_KG, example_effects
    from soft_model.core.description import trunk_description

    desc = trunk_description()
    robot = desc.to_dict()
    a0 = np.array(ALPHA_SI)
    r = INITIAL_RATIO
    a0[[0, 1, 3, 4]] *= [r[0], r[1], r[2], r[3]]
    plant = tmp / "plant_ex37.yaml"
    plant.write_text(yaml.safe_dump({"robot": robot, "effects": example_effects(desc, ALPHA_SI, PAYLOAD_KG)}))
    ctrl = tmp / "ctrl_ex37.yaml"
    ctrl.write_text(yaml.safe_dump({"robot": robot, "effects": example_effects(desc, a0, PAYLOAD_KG * r[4])}))
    return plant, ctrl


def ros_loop(duration: float, rate: float) -> dict:
    """Closed loop plant -> pbac -> plant over DDS (see module docstring)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from soft_model.core.description import trunk_description
    from soft_model.core.dynamics import Body
    from soft_model.core.kinematics import tip_position

    tmp = Path(tempfile.mkdtemp(prefix="bench_control_"))
    env = _isolated_env(tmp)
    plant_file, ctrl_file = _write_models(tmp)
    bindir = Path(sys.executable).parent
    if (bindir / "plant").exists():
        plant_cmd = [str(bindir / "plant"), "--ros-args",
                     "--params-file", str(ROOT / "config" / "plant.yaml"),
                     "-p", f"model_file:={plant_file}", "-p", "publish_joint_states:=true",
                     "-p", "joint_states_rate_hz:=250.0"]
        plant_kind = "soft_model plant (config/plant.yaml: regulator lag 50 ms, joint noise)"
    else:
        plant_cmd = [sys.executable, str(ROOT / "src/soft_control/test/fake_plant.py"),
                     str(plant_file), "250"]
        plant_kind = "test fake plant"
    pbac_cmd = [str(bindir / "pbac"), "--ros-args", "--params-file", str(ROOT / "config" / "pbac.yaml"),
                "-p", f"model_file:={ctrl_file}", "-p", "reference:=circle_3_61", "-p", f"rate_hz:={rate}",
                "-p", f"state_timeout:={STATE_TIMEOUT}"]
    procs = [subprocess.Popen(plant_cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT),
             subprocess.Popen(pbac_cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)]
    rclpy.init()
    node = rclpy.create_node("bench_control_probe")
    err, ref, status, par = [], [], [], []
    node.create_subscription(JointState, "/pbac/error", lambda m: err.append(
        (time.monotonic(), np.array(m.position))), 50)
    node.create_subscription(JointState, "/pbac/reference", lambda m: ref.append(
        (time.monotonic(), np.array(m.position))), 50)
    node.create_subscription(DiagnosticArray, "/pbac/status", lambda m: status.append(_status(m)), 50)
    node.create_subscription(Float64MultiArray, "/pbac/parameters", lambda m: par.append(
        ([d.label for d in m.layout.dim], list(m.data))), 10)
    try:
        t_wait = time.monotonic()
        while not err and time.monotonic() - t_wait < 180.0:
            rclpy.spin_once(node, timeout_sec=0.1)
        t0 = time.monotonic()
        while time.monotonic() - t0 < duration:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
    if not err:
        return {"error": "no /pbac/error received", "plant": plant_kind}
    body = Body.from_description(trunk_description())
    t_err = np.array([t for t, _ in err]) - t0
    E = np.array([e for _, e in err])
    R = np.array([r for _, r in ref])
    n = min(len(E), len(R))
    steady = t_err[:n] >= duration / 2
    tip_e = np.array([np.linalg.norm(tip_position(body, R[k] + E[k]) - tip_position(body, R[k]))
                      for k in range(n)])
    st = [s for s in status if "rate_hz" in s]
    last = st[-1] if st else {}
    faults = sorted({s["message"] for s in status if s.get("level") == 2})
    return {
        "plant": plant_kind, "duration_s": duration, "rate_hz_set": rate, "state_timeout_s": STATE_TIMEOUT,
        "pbac_params": "config/pbac.yaml + model_file (Example 3.7 initial estimates), reference circle_3_61",
        "timer_rate_hz": float(last.get("rate_hz", "nan")),
        "timer_period_p99_ms": float(last.get("period_p99_ms", "nan")),
        "timer_jitter_p99_ms": float(last.get("jitter_p99_ms", "nan")),
        "law_us_mean_in_node": float(last.get("law_us_mean", "nan")),
        "steady_from_s": duration / 2,
        "q_rms_steady": (np.sqrt(np.mean(E[:n][steady] ** 2, axis=0)).tolist() if steady.any() else None),
        "tip_rms_mm_steady": (1e3 * float(np.sqrt(np.mean(tip_e[steady] ** 2))) if steady.any() else None),
        "faults": faults,
        "estimates_final": dict(zip(*par[-1], strict=True)) if par else None,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=250.0)
    ap.add_argument("--skip-ros", action="store_true")
    args = ap.parse_args()
    res: dict = {"machine": {"cpus": os.cpu_count(), "load_avg_start": list(os.getloadavg())}}
    res["law_cost"] = law_cost()
    if not args.skip_ros:
        res["ros_loop"] = ros_loop(args.duration, args.rate)
    res["machine"]["load_avg_end"] = list(os.getloadavg())
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "control.json").write_text(json.dumps(res, indent=2) + "\n")
    lines = ["# Control benchmark (benchmarks/bench_control.py)", "",
             f"Machine: {res['machine']['cpus']} CPUs, load average at start "
             f"{res['machine']['load_avg_start'][0]:.1f}, "
             f"at end {res['machine']['load_avg_end'][0]:.1f}.", "",
             "## Per-call cost of the laws (Example 3.7 model, n_s = 60)", "",
             "| law | mean [us] | p50 [us] | p99 [us] |", "|---|---|---|---|"]
    for k, v in res["law_cost"].items():
        lines.append(f"| {k} | {v['mean_us']:.0f} | {v['p50_us']:.0f} | {v['p99_us']:.0f} |")
    if "ros_loop" in res:
        r = res["ros_loop"]
        lines += ["", "## Closed loop over ROS (plant -> pbac -> plant, eq. 3.61)", ""]
        lines += [f"- {k}: {v}" for k, v in r.items()]
    (OUT / "control.md").write_text("\n".join(lines) + "\n")
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
