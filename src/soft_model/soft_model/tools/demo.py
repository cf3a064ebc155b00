"""`make demo`: the whole stack in one run, each step a command a user can rerun by hand.

1. Simulate the seed's six-link arm (Example 3.6) and the one-link trunk robot, plot tip paths,
   states over time and backbone snapshots.
2. Start the simulated ROS graph (plant + estimator + controller + model monitor) with
   ``soft-bringup``, record it with ``soft-bag record`` into ``bags/``, print how to open the bag.
3. The story users come for: an experiment bag with a hidden effect is diagnosed with the baseline
   model; the failure and the top candidate are printed; the candidate is added and refitted; the
   error before and after is printed; the report's path comes last.

Outputs go to ``demo_output/`` (plots, models, report) and ``bags/`` (the recorded bag).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[4]


def _banner(text: str) -> None:
    print(f"\n=== {text} " + "=" * max(3, 76 - len(text)), flush=True)


def _exe(name: str) -> str:
    """Console script of the venv (same directory as this interpreter), else on PATH."""
    local = Path(sys.executable).parent / name
    if local.exists():
        return str(local)
    found = shutil.which(name)
    if found is None:
        raise SystemExit(f"demo: executable {name!r} not found; run `make setup` first")
    return found


def _run(cmd: list[str], **kw: object) -> subprocess.CompletedProcess:
    print("$ " + " ".join(cmd), flush=True)
    return subprocess.run(cmd, check=False, **kw)  # type: ignore[call-overload]


# --------------------------------------------------------------------------------------------
# 1. simulations and plots
# --------------------------------------------------------------------------------------------
def simulate_and_plot(out: Path) -> None:
    """Six-link arm under 125 kPa cos(pi t) on link 1 and the trunk robot under a heading sweep."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from soft_model.core.integrate import TimeSettings, simulate
    from soft_model.core.kinematics import backbone, tip_position
    from soft_model.tools.modelfile import load_model

    cases = [
        ("arm6", ROOT / "config/models/arm6_table32.yaml", 10.0, 50.0),
        ("trunk", ROOT / "config/models/trunk_hyperelastic.yaml", 12.0, 100.0),
    ]
    for name, path, T, f_s in cases:
        model = load_model(path)
        nb = model.n_bellows
        t_u = np.linspace(0.0, T, int(T * 200) + 1)
        U = np.zeros((t_u.size, nb))
        if name == "arm6":
            U[:, :3] = 125e3 * np.cos(np.pi * t_u)[:, None] * np.array([1.0, 0.0, 0.0])
            title = "six-link arm, 125 kPa cos(pi t) on bellow 1 of link 1 (seed eq. 3.58)"
        else:
            amp = 30e3 * np.minimum(t_u / 4.0, 1.0)
            for k in range(3):
                U[:, k] = amp * (0.5 + 0.5 * np.sin(2.0 * t_u + 2.0 * np.pi * k / 3.0))
            title = "trunk robot, growing heading sweep (seed eq. 3.56 shape)"
        q0 = np.zeros(model.description.nq)
        x0 = model.initial_state(q0, None, U[0])
        t_out = np.linspace(0.0, T, int(T * 50) + 1)
        # a short run first, so that the time below excludes numba's one-off compilation
        simulate(model, t_u[:21], U[:21], x0, t_out[:3], TimeSettings(f_s=f_s))
        t0 = time.process_time()
        res = simulate(model, t_u, U, x0, t_out, TimeSettings(f_s=f_s))
        cpu = time.process_time() - t0
        body = model.body
        tips = np.array([tip_position(body, q) for q in res.q])
        print(
            f"{name}: {T:.0f} s simulated in {cpu:.2f} s CPU ({T / cpu:.0f}x real time, f_s = {f_s:.0f} Hz, "
            f"N_s = {model.spatial.n_s}); final tip at {np.round(tips[-1] * 1e3, 1)} mm"
        )

        fig = plt.figure(figsize=(14, 4.5))
        ax1 = fig.add_subplot(1, 3, 1)
        names = model.description.joint_names()
        for j in range(res.q.shape[1]):
            if names[j].endswith("elongation"):
                continue
            ax1.plot(res.t, res.q[:, j], lw=0.8, label=names[j] if res.q.shape[1] <= 6 else None)
        ax1.set_xlabel("t [s]")
        ax1.set_ylabel("curvature [1/m]")
        ax1.set_title("states over time")
        if res.q.shape[1] <= 6:
            ax1.legend(fontsize=7)
        ax2 = fig.add_subplot(1, 3, 2)
        planar = np.ptp(tips[:, 1]) < 0.05 * max(np.ptp(tips[:, 0]), 1e-9)
        if planar:  # motion in the x-z plane: a side view says more than a top view
            ax2.plot(tips[:, 0] * 1e3, -tips[:, 2] * 1e3, lw=0.8)
            ax2.set_ylabel("-z [mm] (up)")
            ax2.set_title("tip path (side view, x-z plane)")
        else:
            ax2.plot(tips[:, 0] * 1e3, tips[:, 1] * 1e3, lw=0.8)
            ax2.set_ylabel("y [mm]")
            ax2.set_title("tip path (top view)")
        ax2.set_xlabel("x [mm]")
        ax2.set_aspect("equal", adjustable="datalim")
        ax3 = fig.add_subplot(1, 3, 3, projection="3d")
        for k in np.linspace(0, len(res.t) - 1, 8).astype(int):
            pts = backbone(body, res.q[k], 40)
            ax3.plot(pts[:, 0] * 1e3, pts[:, 1] * 1e3, -pts[:, 2] * 1e3, lw=1.2)
        half = 0.55 * model.description.total_length * 1e3
        ax3.set_xlim(-half, half)
        ax3.set_ylim(-half, half)
        ax3.set_zlim(-2 * half, 0.0)
        ax3.set_box_aspect((1.0, 1.0, 2.0))
        ax3.set_xlabel("x [mm]")
        ax3.set_ylabel("y [mm]")
        ax3.set_zlabel("-z [mm] (up)")
        ax3.set_title("backbone snapshots")
        fig.suptitle(title)
        fig.tight_layout()
        png = out / f"sim_{name}.png"
        fig.savefig(png, dpi=110)
        plt.close(fig)
        print(f"  plot: {png.relative_to(ROOT)}")


# --------------------------------------------------------------------------------------------
# 2. the ROS graph, recorded
# --------------------------------------------------------------------------------------------
def controller_faults(bag: Path) -> list[str]:
    """Messages of every ERROR status the controller published (``/pbac/status``) in a bag."""
    from soft_model.bags import deserialize, read_messages

    out = []
    for m in read_messages(bag, quiet=True).messages:
        if m.topic == "/pbac/status":
            for st in deserialize(m.data, m.msgtype).status:
                level = int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level)
                if level == 2 and st.message not in out:
                    out.append(st.message)
    return out


def run_graph(seconds: float) -> Path | None:
    """Start config/graph_sim.yaml, record every topic into bags/, stop both cleanly."""
    stamp = time.strftime("%Y%m%d_%H%M%S")
    bag = ROOT / "bags" / f"demo_sim_graph_{stamp}"
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    print(f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} (localhost only)")
    graph_cmd = [_exe("soft-bringup"), str(ROOT / "config/graph_sim.yaml")]
    print("$ " + " ".join(graph_cmd) + "   (in the background)")
    graph = subprocess.Popen(graph_cmd, cwd=ROOT, env=env, start_new_session=True)
    time.sleep(3.0)
    # camera images are several MB/s: left out of the demo bag (record them by name if wanted)
    rec_cmd = [_exe("soft-bag"), "record", "-o", str(bag), "--all", "--exclude", "^/camera/"]
    print("$ " + " ".join(rec_cmd) + "   (in the background)")
    rec = subprocess.Popen(rec_cmd, cwd=ROOT, env=env, start_new_session=True)
    try:
        time.sleep(seconds)
    finally:
        for proc in (rec, graph):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in (rec, graph):
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
    if not (bag / "metadata.yaml").exists():
        print(f"demo: the recorder wrote no bag at {bag}")
        return None
    _run([_exe("soft-bag"), "info", str(bag)], cwd=ROOT)
    faults = controller_faults(bag)
    if faults:
        print(f"demo: the controller faulted during the run ({faults[0]}): the robot was not controlled, "
              f"so {bag.relative_to(ROOT)} is not a recording of the closed loop; stopping here")
        return None
    print(f"recorded bag: {bag.relative_to(ROOT)}")
    print(
        "open it with: soft-bag info BAG | soft-bag play BAG | Foxglove Studio (open the .mcap file) | "
        "PlotJuggler (DataLoad MCAP plugin)"
    )
    return bag


# --------------------------------------------------------------------------------------------
# 3. compare, see where it fails, find the missing effect, add it, watch the error fall
# --------------------------------------------------------------------------------------------
def diagnose_story(out: Path, hidden: str) -> int:
    train = ROOT / "bags" / f"{hidden}_train"
    val = ROOT / "bags" / f"{hidden}_val"
    if not (train / "metadata.yaml").exists():
        print(f"demo: {train.relative_to(ROOT)} is missing; regenerating the example bags")
        if _run([_exe("soft-make-bags"), "--out", str(ROOT / "bags")], cwd=ROOT).returncode != 0:
            return 1
    base = out / "baseline.yaml"
    print(
        f"experiment: {train.relative_to(ROOT)} (train) and {val.relative_to(ROOT)} (validation), "
        "simulated by the plant model with one effect the baseline lacks"
    )
    _banner("3a. identify the baseline model on the train bag")
    if _run([_exe("soft-identify"), str(train), "--out", str(base)], cwd=ROOT).returncode != 0:
        return 1
    _banner("3b. diagnose: compare the baseline with the measurements")
    j1 = out / "diagnose_baseline.json"
    if (
        _run(
            [_exe("soft-diagnose"), str(train), str(val), "--model", str(base), "--json", str(j1)], cwd=ROOT
        ).returncode
        != 0
    ):
        return 1
    d1 = json.loads(j1.read_text())
    top = d1["candidates"][0] if d1.get("candidates") else None
    for f in d1.get("failures", [])[:3]:
        print(
            f"failure: {f['t_start']:.1f}-{f['t_end']:.1f} s in {', '.join(f['signals'])}: "
            f"{f.get('note', '')}"
        )
    if top is None:
        print("no candidate effect was ranked")
        return 1
    print(
        f"top candidate: {top['effect']} (error reduction {top['error_reduction']:.0%} on held-out data, "
        f"significant: {top['significant']})"
    )
    _banner(f"3c. add {top['effect']} and refit")
    better = out / f"baseline_plus_{top['effect']}.yaml"
    if (
        _run(
            [
                _exe("soft-identify"),
                str(train),
                "--model",
                str(base),
                "--add",
                top["effect"],
                "--out",
                str(better),
            ],
            cwd=ROOT,
        ).returncode
        != 0
    ):
        return 1
    _banner("3d. watch the error fall (validation bag, models side by side)")
    j2 = out / "diagnose_compare.json"
    report = out / "report"
    if (
        _run(
            [
                _exe("soft-diagnose"),
                str(val),
                "--model",
                str(base),
                "--model",
                str(better),
                "--json",
                str(j2),
                "--report",
                str(report),
                "--no-rank",  # the ranking was step 3b; here the two models are only compared
            ],
            cwd=ROOT,
        ).returncode
        != 0
    ):
        return 1
    d2 = json.loads(j2.read_text())
    models = d2.get("models", [d2])
    print("\nvalidation nrmse (lower is better):")
    for m in models:
        label = "+".join(
            e
            for e in m.get("model_effects", [])
            if e not in ("gravity", "linear_elasticity", "rayleigh_damping", "pneumatic_actuation")
        )
        print(f"  {('baseline + ' + label) if label else 'baseline':40s} nrmse = {m['metrics']['nrmse']:.3f}")
    if len(models) >= 2:
        n0, n1 = models[0]["metrics"]["nrmse"], models[1]["metrics"]["nrmse"]
        print(
            f"error before {n0:.3f} -> after {n1:.3f} ({1 - n1 / n0:.0%} lower); "
            f"the hidden effect was {hidden}"
        )
    html = report / "index.html"
    print(f"\nreport: {html if html.exists() else report}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="soft-demo", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out", type=Path, default=ROOT / "demo_output", help="output folder (default demo_output/)"
    )
    ap.add_argument("--graph-seconds", type=float, default=10.0, help="how long the ROS graph runs [s]")
    ap.add_argument("--hidden", default="viscoelastic_creep", help="which example bag pair to diagnose")
    ap.add_argument("--skip", nargs="*", default=[], choices=["sim", "graph", "diagnose"])
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    status = 0
    if "sim" not in args.skip:
        _banner("1. simulate the six-link arm and the one-link trunk robot")
        simulate_and_plot(args.out)
    if "graph" not in args.skip:
        _banner("2. the simulated ROS graph, recorded into bags/")
        if run_graph(args.graph_seconds) is None:
            return 1  # no bag, or the controller faulted: nothing further is worth recommending
    if "diagnose" not in args.skip:
        _banner("3. my model does not match my robot: diagnose, add the missing effect, refit")
        status = diagnose_story(args.out, args.hidden) or status
    return status


if __name__ == "__main__":
    sys.exit(main())
