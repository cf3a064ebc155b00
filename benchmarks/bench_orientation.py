"""Benchmark: the IMU driver's orientation filter against maintained ones (vqf, imufusion, ahrs).

Same simulated data for every filter: the trunk of ``config/plant_model.yaml`` (the plant's model,
implicit trapezoid at 400 Hz) bent by random pressure steps (every 1.5 s, each bellow in
[-60, 100] kPa through the regulators' 50 ms lag) for ``--duration`` s; the ideal tip IMU of the
plant (``imu_kinematics``: orientation, angular velocity, specific force in ``soft_tip``) at 200 Hz
plus white noise (gyro 0.002 rad/s, accel 0.02 m/s^2, the plant's defaults) and, in the second
scenario, a constant gyro bias of (0.02, -0.015, 0.01) rad/s (~1 deg/s, an uncalibrated MPU-6050).

Metrics (after a 2 s start): the tilt error, i.e. the angle between the true and the estimated
direction of gravity in the tip frame (the part of the attitude the estimator uses; yaw is
unobservable without a magnetometer): RMS, 95th percentile and maximum [deg]; its drift (mean over
the last 10 s minus mean over 2-12 s) [deg]; CPU per sample [us] of the per-sample Python call the
driver would make (``time.process_time``). Each library's earth frame has z up: the comparison uses
only the gravity direction, so frame conventions do not matter (one sign per filter, fixed by its
documented convention).

Usage: nice python benchmarks/bench_orientation.py [--duration 60] [--out benchmarks/results]
Writes orientation.json and orientation.md.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[1]
FS_IMU = 200.0
G = 9.81


def simulate(duration: float, seed: int = 1) -> dict[str, np.ndarray]:
    """True tip orientation R (n, 3, 3), gyro (n, 3) [rad/s], specific force (n, 3) [m/s^2] at 200 Hz."""
    from soft_model.ros.params import load_node_model
    from soft_model.ros.plant_node import imu_kinematics, plant_stepper

    model = load_node_model(str(REPO / "config" / "plant_model.yaml"), 60)
    h = 1.0 / 400.0
    st = plant_stepper(model, h, 5)
    nq, nb = model.nq, model.n_bellows
    st.reset(0.0, model.initial_state(np.zeros(nq)), np.zeros(nb))
    rng = np.random.default_rng(seed)
    gravity = model.description.gravity_vector
    u, sp = np.zeros(nb), np.zeros(nb)
    Rs, gyr, acc = [], [], []
    n = int(duration * 400)
    for i in range(n):
        t = i * h
        if i % 600 == 0 and t > 0.5:
            sp = rng.uniform(-60e3, 100e3, nb)
        u = sp + (u - sp) * np.exp(-h / 0.05)
        st.step(u)
        if i % 2 == 1:
            x = st.x
            R, w, a = imu_kinematics(model.body, x[:nq], x[nq : 2 * nq], st.qdd, gravity)
            Rs.append(R)
            gyr.append(w)
            acc.append(a)
    return {"R": np.array(Rs), "gyro": np.array(gyr), "acc": np.array(acc), "gravity": gravity}


def true_up(R: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """Direction of the specific force at rest (-gravity) in the tip frame, (n, 3)."""
    d = -gravity / np.linalg.norm(gravity)
    return np.einsum("nji,j->ni", R, d)


def up_from_wxyz(q: np.ndarray, up_earth: np.ndarray) -> np.ndarray:
    """(n, 3) direction ``up_earth`` of a filter's earth frame in the sensor frame; q (n, 4) (w,x,y,z)."""
    R = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
    return np.einsum("nji,j->ni", R, up_earth)


def run_ours(gyro: np.ndarray, acc: np.ndarray, gravity: np.ndarray, ki: float) -> tuple[np.ndarray, float]:
    from soft_drivers.core.orientation import ComplementaryFilter

    f = ComplementaryFilter(gravity=tuple(gravity), kp=2.0, ki=ki)
    out = np.empty((len(gyro), 4))
    c0 = time.process_time()
    for i in range(len(gyro)):
        out[i] = f.update(gyro[i], acc[i], 1.0 / FS_IMU)
    cpu = (time.process_time() - c0) / len(gyro)
    return up_from_wxyz(out, -gravity / np.linalg.norm(gravity)), cpu


def run_vqf(gyro: np.ndarray, acc: np.ndarray, tau_acc: float = 3.0) -> tuple[np.ndarray, float]:
    from vqf import VQF

    f = VQF(1.0 / FS_IMU, tauAcc=tau_acc)
    out = np.empty((len(gyro), 4))
    g = np.ascontiguousarray(gyro, float)
    a = np.ascontiguousarray(acc, float)
    c0 = time.process_time()
    for i in range(len(g)):
        f.update(g[i], a[i])
        out[i] = f.getQuat6D()
    cpu = (time.process_time() - c0) / len(g)
    return up_from_wxyz(out, np.array([0.0, 0.0, 1.0])), cpu


def run_imufusion(gyro: np.ndarray, acc: np.ndarray) -> tuple[np.ndarray, float]:
    import imufusion

    s = imufusion.AhrsSettings()
    s.sample_rate = int(FS_IMU)
    f = imufusion.Ahrs()
    f.set_settings(s)
    bs = imufusion.BiasSettings()
    bs.sample_rate = FS_IMU
    bias = imufusion.Bias()
    bias.set_settings(bs)
    gd = np.degrees(gyro)
    ag = acc / G
    out = np.empty((len(gyro), 4))
    c0 = time.process_time()
    for i in range(len(gd)):
        f.update_no_magnetometer(bias.update(gd[i]), ag[i])
        out[i] = f.get_quaternion()
    cpu = (time.process_time() - c0) / len(gd)
    return up_from_wxyz(out, np.array([0.0, 0.0, 1.0])), cpu  # NWU: z up


def run_ahrs(gyro: np.ndarray, acc: np.ndarray, name: str) -> tuple[np.ndarray, float]:
    from ahrs.filters import Madgwick, Mahony

    from soft_drivers.core.orientation import quat_from_two_vectors

    f = Mahony(frequency=FS_IMU) if name == "mahony" else Madgwick(frequency=FS_IMU)
    # started from the first accelerometer sample, as ours and vqf start (from identity these
    # filters need minutes to turn a hanging robot's tip, whose z axis points down, upside down)
    q = quat_from_two_vectors(acc[0], np.array([0.0, 0.0, 1.0]))
    out = np.empty((len(gyro), 4))
    c0 = time.process_time()
    for i in range(len(gyro)):
        q = f.updateIMU(q, gyro[i], acc[i])
        out[i] = q
    cpu = (time.process_time() - c0) / len(gyro)
    return up_from_wxyz(out, np.array([0.0, 0.0, 1.0])), cpu


def metrics(u_est: np.ndarray, u_true: np.ndarray, cpu: float) -> dict[str, float]:
    """Tilt error statistics [deg] after 2 s, drift [deg], CPU [us/sample]."""
    err = np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", u_est, u_true), -1.0, 1.0)))
    k0, k10 = int(2 * FS_IMU), int(10 * FS_IMU)
    e = err[k0:]
    return {
        "rms_deg": float(np.sqrt(np.mean(e**2))),
        "p95_deg": float(np.percentile(e, 95)),
        "max_deg": float(e.max()),
        "drift_deg": float(np.mean(err[-k10:]) - np.mean(err[k0 : k0 + k10])),
        "cpu_us": 1e6 * cpu,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results"))
    args = ap.parse_args()
    sim = simulate(args.duration)
    u_true = true_up(sim["R"], sim["gravity"])
    rng = np.random.default_rng(7)
    n = len(u_true)
    filters: dict[str, Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, float]]] = {
        "ours (complementary, kp 2, ki 0: driver default)": lambda g, a: run_ours(g, a, sim["gravity"], 0.0),
        "ours (complementary, kp 2, ki 0.05)": lambda g, a: run_ours(g, a, sim["gravity"], 0.05),
        "vqf 2.1.2 (VQF, defaults: tauAcc 3 s)": run_vqf,
        "vqf 2.1.2 (VQF, tauAcc 1 s: the imu node's default)": lambda g, a: run_vqf(g, a, 1.0),
        "imufusion 1.3.3 (Ahrs + Bias, defaults)": run_imufusion,
        "ahrs 0.4.0 Mahony": lambda g, a: run_ahrs(g, a, "mahony"),
        "ahrs 0.4.0 Madgwick": lambda g, a: run_ahrs(g, a, "madgwick"),
    }
    scenarios = {"noise only (gyro calibrated at start)": np.zeros(3),
                 "gyro bias (0.02, -0.015, 0.01) rad/s": np.array([0.02, -0.015, 0.01])}
    results: dict[str, dict[str, dict[str, float]]] = {}
    tilt = np.degrees(np.arccos(np.clip(u_true @ np.array([0.0, 0.0, -1.0]), -1, 1)))
    for sc, bias in scenarios.items():
        gyro = sim["gyro"] + bias + rng.normal(0.0, 0.002, (n, 3))
        acc = sim["acc"] + rng.normal(0.0, 0.02, (n, 3))
        results[sc] = {}
        for name, fn in filters.items():
            u_est, cpu = fn(gyro, acc)
            results[sc][name] = metrics(u_est, u_true, cpu)
            print(sc, "|", name, {k: round(v, 3) for k, v in results[sc][name].items()}, flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"duration_s": args.duration, "samples": n, "tilt_max_deg": float(tilt.max()),
            "tilt_mean_deg": float(tilt.mean()), "machine": platform.processor() or platform.machine()}
    (out / "orientation.json").write_text(json.dumps({"meta": meta, "results": results}, indent=1))
    lines = [
        "# Orientation filters on the simulated bending trunk",
        "",
        f"`nice python benchmarks/bench_orientation.py --duration {args.duration:g}`: {n} IMU samples at "
        f"200 Hz, tip tilt up to {meta['tilt_max_deg']:.0f} deg (mean {meta['tilt_mean_deg']:.0f} deg). "
        "Tilt error after 2 s [deg]; drift = mean error of the last 10 s minus that of 2-12 s; CPU of one "
        "per-sample call [us] on a shared, loaded 2-core VM (compare the ratios).",
        "",
    ]
    for sc, rows in results.items():
        lines += [f"## {sc}", "", "| filter | RMS | p95 | max | drift | CPU [us/sample] |"]
        lines.append("|---|---|---|---|---|---|")
        for name, m in rows.items():
            lines.append(f"| {name} | {m['rms_deg']:.2f} | {m['p95_deg']:.2f} | {m['max_deg']:.2f} | "
                         f"{m['drift_deg']:+.2f} | {m['cpu_us']:.0f} |")
        lines.append("")
    (out / "orientation.md").write_text("\n".join(lines))
    print(f"wrote {out / 'orientation.md'}")


if __name__ == "__main__":
    main()
