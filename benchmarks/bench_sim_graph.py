"""Closed loop over the whole simulated graph: plant -> estimator -> pbac -> plant (issue 5, section 3).

    python benchmarks/bench_sim_graph.py [--duration 60] [--rate 250] [--state-timeout 0.1]

Nodes, each its own process over DDS, exactly as ``config/graph_sim.yaml`` starts them:

* ``plant`` (soft_model): the Example 3.7 true model (one link, 0.1 kg tip payload, hyper-elastic
  stiffness of the seed's Table 3.1), ``config/plant.yaml`` (regulator lag 50 ms, pressure noise) at
  250 Hz with 12 spatial steps (one link: far below the estimator's noise; the default 500 Hz / 60
  steps plus rendering cannot keep real time on 2 shared cores next to the other two nodes),
  with the simulated RealSense plug-in (424x240 colour + depth at 30 Hz, ArUco base plate, tip marker)
  and the simulated IMU; it does not publish ``/joint_states``.
* ``estimator`` (soft_perception): ``config/estimator.yaml``; ArUco + Hough tip + depth + IMU, IK,
  complementary filter; publishes ``/joint_states`` at 100 Hz. Its pressure path is off
  (``use_pressure: false``) by default here, because in closed loop it closes an algebraic loop:
  the quasi-static estimate moves with the commanded pressure at once (gain a_kappa / (k_b L^2)) and
  the controller answers the moved estimate with pressure (gain K_p / a_kappa, more with K_d); the
  loop gain is at least K_p / (k_b L^2) = 5e-5 / (0.00505 x 64.4e-3^2) = 2.4 > 1 for this soft,
  payload-carrying link (1.1 even with its true k_b ~ 0.011; 0.2 for the trunk of
  config/plant_model.yaml), and the estimate diverges within a second of the controller starting
  (measured: ``--with-pressure``). With ``--with-pressure`` the fast linear map
  (``quasi_static: linear``) gets the stiffness of the controller's initial model.
* ``pbac`` (soft_control): ``config/pbac.yaml`` with ``rt_priority: 30`` (SCHED_FIFO, as a lab
  runs a controller; ``--pbac-param rt_priority:=0`` for normal priority), the controller's model
  with the seed's initial estimates (0.75, 0.75, 0.45, 0.45, 0.65) x truth, reference eq. 3.61
  (``circle_3_61``) with the curvature amplitude 15 1/m by default (``--kappa-amp``). The seed's
  30 1/m bends the link 111 deg, where the tip marker points away from the simulated camera and is
  hidden by the body's end in about half of the headings, so the camera cannot measure the
  elongation there; at 15 1/m (56 deg) the marker is found in every frame (measured offline with
  the renderer: ``--camera-check``).

Measured (second half of the run = steady state):

* tracking error against the plant's ground truth ``/sim/joint_states`` (what the robot really
  does), in joints and at the tip [mm], and against the estimate (what the controller sees);
* the estimator's error (estimate vs ground truth);
* the controller's timer rate and p99 jitter (measured inside the node, /pbac/status) and the rate of
  ``/joint_states`` actually received;
* faults latched by the controller (a state timeout ends the run's tracking: zero pressure).

Writes benchmarks/results/sim_graph.json and sim_graph.md (+ sim_graph.png).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_control import _isolated_env, _status, _write_models  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


def _stamp(m: object) -> float:
    s = m.header.stamp  # type: ignore[attr-defined]
    return s.sec + 1e-9 * s.nanosec


def _cpu_s(pid: int) -> float:
    """User + system CPU time of a running process [s] (from /proc; nan when gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def run(duration: float, rate: float, state_timeout: float, kappa_amp: float, use_pressure: bool,
        plant_rate: float = 250.0, plant_ns: int = 12, extra: dict[str, list[str]] | None = None,
        setpoint: list[float] | None = None, plot: bool = True, exact_model: bool = False) -> dict:
    """Start the three nodes, record for ``duration`` s after the first /pbac/error, evaluate.

    ``setpoint`` (3,): track this set-point instead of eq. 3.61 (the CI test of the sim graph);
    ``exact_model``: the controller starts from the true parameters instead of the seed's estimates.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from soft_model.core.description import trunk_description
    from soft_model.core.dynamics import Body
    from soft_model.core.kinematics import tip_position

    tmp = Path(tempfile.mkdtemp(prefix="bench_sim_graph_"))
    env = _isolated_env(tmp)
    plant_file, ctrl_file = _write_models(tmp)
    if exact_model:
        ctrl_file = plant_file
    bindir = Path(sys.executable).parent
    cfg = ROOT / "config"
    # the estimator's fast quasi-static map (linear elasticity, numpy, microseconds) with the stiffness
    # the controller starts from at eps = 0.01, beta = 1.93 rad (its model file's alpha, eq. 3.45-3.46)
    from soft_control.core.scenarios import ALPHA_SI, INITIAL_RATIO, stiffness_functions

    a0 = np.array(ALPHA_SI)
    a0[[0, 1, 3, 4]] *= INITIAL_RATIO[:4]
    ke0, kb0 = (float(v) for v in stiffness_functions(a0, np.array(0.01), np.array(1.93)))
    lk = trunk_description().links[0]
    cmds = {
        "plant": [str(bindir / "plant"), "--ros-args", "--params-file", str(cfg / "plant.yaml"),
                  "-p", f"model_file:={plant_file}", "-p", "publish_joint_states:=false",
                  "-p", f"rate_hz:={plant_rate}", "-p", f"spatial_steps:={plant_ns}",
                  "-p", 'sensors:=["soft_perception.ros.camera_sim:RgbdCameraSensor"]'],
        "estimator": [str(bindir / "estimator"), "--ros-args", "--params-file", str(cfg / "estimator.yaml"),
                      "-p", f"use_pressure:={str(use_pressure).lower()}", "-p", "quasi_static:=linear",
                      "-p", f"k_e:=[{ke0}]", "-p", f"k_b:=[{kb0}]",
                      "-p", f"a_eps:=[{lk.a_eps_geometric}]", "-p", f"a_kappa:=[{lk.a_kappa_geometric}]"],
        "pbac": [str(bindir / "pbac"), "--ros-args", "--params-file", str(cfg / "pbac.yaml"),
                 "-p", f"model_file:={ctrl_file}", "-p", "reference:=circle_3_61", "-p", f"rate_hz:={rate}",
                 "-p", f"state_timeout:={state_timeout}", "-p", f"kappa_amp:={kappa_amp}",
                 # a gap beyond state_timeout degrades (zero pressure, then resume); one beyond
                 # latch_after latches: keep the node's 10x ratio of its defaults (0.1 s / 1 s)
                 "-p", f"latch_after:={max(1.0, 10.0 * state_timeout)}",
                 "-p", "rt_priority:=30"],
    }
    if setpoint is not None:
        cmds["pbac"] += ["-p", "reference:=setpoint", "-p", f"setpoint:={[float(v) for v in setpoint]}"]
    for node_name, overrides in (extra or {}).items():
        for o in overrides:
            cmds[node_name] += ["-p", o]
    logs = {k: open(tmp / f"{k}.log", "w") for k in cmds}  # noqa: SIM115
    # bring-up order of a lab: plant (robot) and estimator first, the controller once the estimate flows
    t_proc0 = time.monotonic()
    procs = {k: subprocess.Popen(cmds[k], env=env, stdout=logs[k], stderr=subprocess.STDOUT)
             for k in ("plant", "estimator")}
    rclpy.init()
    node = rclpy.create_node("bench_sim_graph_probe")
    truth, est, ref, status, par, err = [], [], [], [], [], []
    node.create_subscription(JointState, "/sim/joint_states", lambda m: truth.append(
        (_stamp(m), time.monotonic(), np.array(m.position))), 100)
    node.create_subscription(JointState, "/joint_states", lambda m: est.append(
        (_stamp(m), time.monotonic(), np.array(m.position))), 100)
    node.create_subscription(JointState, "/pbac/reference", lambda m: ref.append(
        (time.monotonic(), np.array(m.position))), 100)
    node.create_subscription(JointState, "/pbac/error", lambda m: err.append(time.monotonic()), 100)
    node.create_subscription(DiagnosticArray, "/pbac/status", lambda m: status.append(_status(m)), 50)
    node.create_subscription(Float64MultiArray, "/pbac/parameters", lambda m: par.append(
        ([d.label for d in m.layout.dim], list(m.data))), 10)
    t0 = None
    res_start: dict = {}
    try:
        t_wait = time.monotonic()
        while time.monotonic() - t_wait < 240.0 and all(p.poll() is None for p in procs.values()):
            rclpy.spin_once(node, timeout_sec=0.1)
            recent = [r for _t, r, _q in est if r > time.monotonic() - 2.0]
            if len(recent) > 100:  # > 50 Hz for 2 s
                break
        res_start = {"estimator_ready_after_s": time.monotonic() - t_wait}
        procs["pbac"] = subprocess.Popen(cmds["pbac"], env=env, stdout=logs["pbac"], stderr=subprocess.STDOUT)
        t_wait = time.monotonic()
        while not err and time.monotonic() - t_wait < 240.0:
            rclpy.spin_once(node, timeout_sec=0.1)
            if any(p.poll() is not None for p in procs.values()):
                break
        t0 = time.monotonic()
        while time.monotonic() - t0 < duration and all(p.poll() is None for p in procs.values()):
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        cpu = {k: _cpu_s(p.pid) for k, p in procs.items()}
        node.destroy_node()
        rclpy.try_shutdown()
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        for f in logs.values():
            f.close()
    dead = {k: p.returncode for k, p in procs.items() if p.returncode not in (0, -2, None)}
    res: dict = {"duration_s": duration, "rate_hz_set": rate, "state_timeout_s": state_timeout,
                 "kappa_amp_per_m": kappa_amp, "estimator_use_pressure": use_pressure,
                 "logs": str(tmp), "exit_codes_nonzero": dead, **res_start,
                 "cpu_s_per_node": cpu,
                 "cpu_fraction_per_node": {k: (v / (time.monotonic() - t_proc0)) for k, v in cpu.items()}}
    res["plant_rate_hz"], res["plant_spatial_steps"] = plant_rate, plant_ns
    slipped = [ln for ln in (tmp / "plant.log").read_text().splitlines() if "cannot keep real time" in ln]
    res["plant_slip_warnings"] = slipped[-1:] if slipped else []
    if not ref or not truth or not est:
        res["error"] = (f"too little data: {len(truth)} /sim/joint_states, {len(est)} /joint_states, "
                        f"{len(ref)} /pbac/reference (logs in {tmp})")
        return res
    np.savez(tmp / "series.npz",
             truth_t=np.array([t for t, _r, _ in truth]), truth_rx=np.array([r for _t, r, _ in truth]),
             truth_q=np.array([q for _t, _r, q in truth]),
             est_t=np.array([t for t, _r, _ in est]), est_rx=np.array([r for _t, r, _ in est]),
             est_q=np.array([q for _t, _r, q in est]),
             ref_t=np.array([t for t, _ in ref]), ref_q=np.array([q for _, q in ref]))
    body = Body.from_description(trunk_description())
    tr_t = np.array([t for t, _ in ref])
    tr_q = np.array([q for _, q in ref])
    t_end = tr_t[-1]
    t_steady = t_end - duration / 2

    def on_ref(samples: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # tracking error on the wall clock of this probe (receive times): what the robot does while the
        # controller asks for q_d; immune to the plant's sim clock slipping behind on a loaded machine
        ts = np.array([s[1] for s in samples])
        qs = np.array([s[-1] for s in samples])
        keep = (ts >= t_steady) & (ts <= t_end)
        qd = np.column_stack([np.interp(ts[keep], tr_t, tr_q[:, j]) for j in range(tr_q.shape[1])])
        return ts[keep], qs[keep], qd

    def tip_err(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return np.array([np.linalg.norm(tip_position(body, a) - tip_position(body, b))
                         for a, b in zip(q, qd, strict=True)])

    ts_t, q_t, qd_t = on_ref(truth)
    ts_e, q_e, qd_e = on_ref(est)
    if len(ts_t) < 10 or len(ts_e) < 10:
        res["error"] = (f"no steady-state samples ({len(ts_t)} truth, {len(ts_e)} estimate in "
                        f"[{t_steady:.1f}, {t_end:.1f}]): did the plant slip behind real time? logs in {tmp}")
        return res
    e_truth, e_est = q_t - qd_t, q_e - qd_e
    # estimator error: estimate vs truth at the estimate's stamps
    ts_e_stamp = np.array([t for t, r, _ in est if ts_e[0] <= r <= ts_e[-1]])
    tt = np.array([t for t, _r, _ in truth])
    qq = np.array([q for _t, _r, q in truth])
    # estimator error on the data clock: the estimate's stamp is the time of the data it used
    q_true_at_e = np.column_stack([np.interp(ts_e_stamp, tt, qq[:, j]) for j in range(qq.shape[1])])
    est_tip = tip_err(q_e, q_true_at_e)
    tip_truth = tip_err(q_t, qd_t)
    st = [s for s in status if "rate_hz" in s]
    last = st[-1] if st else {}
    rx = np.array([r for _, r, _ in est])
    rx = rx[rx >= t0] if t0 is not None else rx
    L = trunk_description().links[0].length
    res.update({
        "steady_from_s": duration / 2,
        "samples_steady": {"truth": int(len(ts_t)), "estimate": int(len(ts_e))},
        "tip_rms_mm_steady_truth": 1e3 * float(np.sqrt(np.mean(tip_truth ** 2))),
        "tip_rms_percent_length_truth": 100 * float(np.sqrt(np.mean(tip_truth ** 2))) / L,
        "tip_max_mm_steady_truth": 1e3 * float(tip_truth.max()),
        "q_rms_steady_truth": np.sqrt(np.mean(e_truth ** 2, axis=0)).tolist(),
        "q_rms_steady_estimate": np.sqrt(np.mean(e_est ** 2, axis=0)).tolist(),
        "estimator_q_rms": np.sqrt(np.mean((q_e - q_true_at_e) ** 2, axis=0)).tolist(),
        "estimator_tip_rms_mm": 1e3 * float(np.sqrt(np.mean(est_tip ** 2))),
        "joint_states_rate_hz": float((len(rx) - 1) / (rx[-1] - rx[0])) if len(rx) > 1 else None,
        "timer_rate_hz": float(last.get("rate_hz", "nan")),
        "timer_jitter_p99_ms": float(last.get("jitter_p99_ms", "nan")),
        "law_us_mean_in_node": float(last.get("law_us_mean", "nan")),
        "faults": sorted({s["message"] for s in status if s.get("level") == 2}),
        "estimates_final": dict(zip(*par[-1], strict=True)) if par else None,
        "load_avg": list(os.getloadavg()),
    })
    if plot:
        _plot(res, ts_t - ts_t[0], q_t, qd_t, ts_e - ts_t[0], q_e)
    return res


def _plot(res: dict, t: np.ndarray, q: np.ndarray, qd: np.ndarray, te: np.ndarray, qe: np.ndarray) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    labels = ["elongation [-]", "kappa_x [1/m]", "kappa_y [1/m]"]
    for j in range(3):
        ax[j].plot(t, qd[:, j], "k--", lw=1, label="reference eq. 3.61")
        ax[j].plot(t, q[:, j], lw=1.2, label="plant (ground truth)")
        ax[j].plot(te, qe[:, j], lw=0.8, alpha=0.7, label="estimate (/joint_states)")
        ax[j].set_ylabel(labels[j])
    ax[0].legend(loc="upper right", fontsize=7)
    ax[-1].set_xlabel("time in the steady window [s]")
    fig.suptitle(f"plant -> estimator -> pbac -> plant: tip RMS {res['tip_rms_mm_steady_truth']:.2f} mm "
                 f"(ground truth)", fontsize=10)
    fig.tight_layout()
    fig.savefig(OUT / "sim_graph.png", dpi=110)
    plt.close(fig)


def camera_check(amplitudes: tuple[float, ...] = (10.0, 15.0, 20.0, 25.0, 30.0), t_end: float = 8.0) -> dict:
    """Offline (no ROS): on the eq. 3.61 circle of each curvature amplitude [1/m], the fraction of
    rendered frames of the default simulated camera in which the tip marker is measured, and the
    estimator's errors (pipeline of soft_perception, 30 Hz frames)."""
    from soft_model.core.description import trunk_description
    from soft_model.core.dynamics import Body
    from soft_perception.core.pipeline import Pipeline, PipelineConfig
    from soft_perception.core.quasi_static import LinearQuasiStatic
    from soft_perception.core.simulate import SensorSimulator, run_pipeline

    desc = trunk_description()
    chain = Body.from_description(desc)
    qs = LinearQuasiStatic.from_description(desc, k_e=13.0, k_b=0.06)
    out = {}
    for amp in amplitudes:
        def q_of_t(t: np.ndarray, a: float = amp) -> np.ndarray:
            t = np.asarray(t)
            return np.stack([0.04 + 0.01 * np.sin(t), a * np.sin(t), a * np.cos(t)], axis=-1)

        sim = SensorSimulator(chain, plant_qs=qs, seed=0)
        pipe = Pipeline(chain, PipelineConfig(), intr=sim.intr, quasi_static=qs)
        res = run_pipeline(pipe, sim, q_of_t, t_end)
        m = res.t > 2.0
        fm = res.is_frame & m
        meas = np.linalg.norm(res.tip_meas[fm] - res.tip_true[fm], axis=1)
        e = res.q_est[m] - res.q_true[m]
        out[f"{amp:g}"] = {
            "bending_deg": float(np.degrees(amp * desc.links[0].length * 1.04)),
            "tip_marker_missing_fraction": float(np.mean(~np.isfinite(meas))),
            "elongation_rms": float(np.sqrt(np.mean(e[:, 0] ** 2))),
            "curvature_rms": float(np.sqrt(np.mean(e[:, 1:] ** 2))),
        }
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="recorded time after the loop closed [s]")
    ap.add_argument("--rate", type=float, default=250.0, help="controller rate [Hz]")
    ap.add_argument("--state-timeout", type=float, default=0.1, help="controller state timeout [s]")
    ap.add_argument("--kappa-amp", type=float, default=15.0,
                    help="curvature amplitude of eq. 3.61 [1/m] (seed: 30; see the module docstring)")
    ap.add_argument("--with-pressure", action="store_true",
                    help="estimator with its pressure path (unstable here: see the module docstring)")
    for k in ("plant", "estimator", "pbac"):
        ap.add_argument(f"--{k}-param", action="append", default=[], metavar="NAME:=VALUE",
                        help=f"extra parameter of the {k} node (repeatable)")
    ap.add_argument("--camera-check", action="store_true",
                    help="only the offline check of the tip marker's visibility vs the amplitude (no ROS)")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    if args.camera_check:
        chk = camera_check()
        (OUT / "sim_graph_camera_check.json").write_text(json.dumps(chk, indent=2) + "\n")
        print(json.dumps(chk, indent=2))
        return 0
    load0 = list(os.getloadavg())
    extra = {"plant": args.plant_param, "estimator": args.estimator_param, "pbac": args.pbac_param}
    res = run(args.duration, args.rate, args.state_timeout, args.kappa_amp, args.with_pressure, extra=extra)
    res["extra_parameters"] = {k: v for k, v in extra.items() if v}
    res["load_avg_start"] = load0
    res["command"] = "python benchmarks/bench_sim_graph.py " + " ".join(sys.argv[1:])
    (OUT / "sim_graph.json").write_text(json.dumps(res, indent=2) + "\n")
    lines = ["# Closed loop over the simulated graph (benchmarks/bench_sim_graph.py)", "",
             f"Command: `{res['command']}`; {os.cpu_count()} CPUs, load average at start {load0[0]:.1f}.", "",
             "plant (Example 3.7 truth, simulated RealSense + IMU) -> estimator -> pbac (eq. 3.61) -> plant,",
             "three processes over DDS. Errors in the steady window (second half), against the plant's",
             "ground truth `/sim/joint_states` unless said otherwise.", ""]
    lines += [f"- {k}: {v}" for k, v in res.items() if k not in ("command",)]
    if (OUT / "sim_graph.png").exists():
        lines += ["", "![closed loop](sim_graph.png)"]
    (OUT / "sim_graph.md").write_text("\n".join(lines) + "\n")
    print(json.dumps(res, indent=2))
    return 0 if "error" not in res else 1


if __name__ == "__main__":
    sys.exit(main())
