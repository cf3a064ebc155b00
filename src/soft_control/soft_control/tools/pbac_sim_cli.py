"""soft-pbac-sim: closed-loop simulation of the seed's Example 3.7 with the core's model.

    soft-pbac-sim --scenario example_3_7 --json OUT.json [--law pbac|pd_gravity|computed_torque]
                  [--plots DIR] [--t-end 120] [--compare pd_gravity,computed_torque|none]
                  [--adaptation composite|gradient] [--composite-gain 1e-6]

The chosen law runs against the true plant (controller at ``--control-rate`` Hz, zero-order hold,
plant stepped by one ``soft_model.core.integrate.TrapezoidStepper`` at ``--plant-rate`` Hz); the laws of
``--compare`` run on the same scenario afterwards, with the same (wrong) initial estimates held
fixed. ``--adaptation composite`` (default) adds the concurrent-learning term of
``soft_control.core.pbac.CompositeSettings`` to the seed's gradient law; ``gradient`` is eq. 3.55
alone. JSON::

    {"tip_rms_mm_steady": ..., "tip_rms_percent_length": ..., "estimate_ratio_final": {"alpha1": ...,
     "alpha2": ..., "alpha4": ..., "alpha5": ..., "m_delta": ...}, "realtime_factor": ...,
     "stiffness_ratio_final": {"k_e": ..., "k_b": ...}, "adaptation": {...}, "settings": {...},
     "comparison": {law: {...}}}

Steady state is t >= ``--steady-from`` (30 s). Exit status 0 when the runs completed, 2 with a
one-line reason on standard error otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

LAWS = ("pbac", "pd_gravity", "computed_torque")


def build_law(name: str, sc: Any, ct_omega: float = 10.0) -> Any:
    """The controller ``name`` on scenario ``sc`` (baselines keep the initial estimates fixed)."""
    from soft_control.core.baselines import ComputedTorque, CTGains, PDGains, PDGravity
    from soft_control.core.pbac import PBAC

    if name == "pbac":
        return PBAC(sc.control_model, sc.gains, sc.limits, theta0=sc.theta0, composite=sc.composite)
    if name == "pd_gravity":
        return PDGravity(sc.control_model, PDGains(sc.gains.Kp, sc.gains.Kd), sc.limits, theta=sc.theta0)
    if name == "computed_torque":
        nq = sc.control_model.nq
        return ComputedTorque(sc.control_model, CTGains(np.full(nq, ct_omega), np.ones(nq)), sc.limits,
                              theta=sc.theta0)
    raise ValueError(f"--law: got {name!r}, expected one of {', '.join(LAWS)}")


def evaluate_run(sc: Any, res: Any, steady_from: float) -> dict[str, Any]:
    """Figures of one run: tip RMS in steady state, final estimate ratios, stiffness ratios."""
    from soft_control.core.scenarios import ESTIMATE_KEYS, stiffness_functions
    from soft_model.core.kinematics import tip_position

    body = sc.plant.body
    L = sc.description.total_length
    tip = np.array([tip_position(body, q) for q in res.q])
    tip_d = np.array([tip_position(body, q) for q in res.q_d])
    err = np.linalg.norm(tip - tip_d, axis=1)
    steady = res.t >= steady_from
    rms = float(np.sqrt(np.mean(err[steady] ** 2))) if np.any(steady) else float("nan")
    ratio = res.theta[-1] / sc.theta_true
    # stiffness functions along the last period (2 pi s) of the run
    last = res.t >= res.t[-1] - 2.0 * np.pi
    eps = res.q[last, 0]
    beta = np.hypot(res.q[last, 1], res.q[last, 2]) * L * (1.0 + eps)
    a_true = np.array(sc.plant.effect("hyperelastic_stiffening").alpha[0])
    a_hat = a_true.copy()
    a_hat[[0, 1, 3, 4]] = res.theta[-1][:4]
    ke, kb = stiffness_functions(a_true, eps, beta)
    ke_h, kb_h = stiffness_functions(a_hat, eps, beta)
    q_rms = np.sqrt(np.mean((res.q[steady] - res.q_d[steady]) ** 2, axis=0)) if np.any(steady) else None
    return {
        "tip_rms_mm_steady": 1e3 * rms,
        "tip_rms_percent_length": 100.0 * rms / L,
        "tip_max_mm_steady": 1e3 * float(np.max(err[steady])) if np.any(steady) else None,
        "q_rms_steady": None if q_rms is None else dict(
            zip(sc.description.joint_names(), map(float, q_rms), strict=True)),
        "estimate_ratio_final": {k: float(v) for k, v in zip(ESTIMATE_KEYS, ratio, strict=True)},
        "stiffness_ratio_final": {"k_e": float(np.mean(ke_h / ke)), "k_b": float(np.mean(kb_h / kb))},
        "saturated_fraction": float(np.mean(res.saturated)),
        "pressure_range_pa": [float(res.u.min()), float(res.u.max())],
        "realtime_factor": float(res.info["realtime_factor"]),
        "controller_us_per_call": float(res.info["controller_us_per_call"]),
    }


def plot_run(sc: Any, res: Any, out_dir: Path, tag: str,
             comparison: dict[str, Any] | None = None, information: np.ndarray | None = None) -> list[str]:
    """Figures like the seed's Fig. 3.20 (states vs reference) and 3.21 (estimates): PNG paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from soft_control.core.scenarios import ESTIMATE_KEYS, stiffness_functions
    from soft_model.core.kinematics import tip_position

    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    labels = [r"$\varepsilon$ [-]", r"$\kappa_x$ [1/m]", r"$\kappa_y$ [1/m]"]
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for j in range(3):
        axes[j].plot(res.t, res.q_d[:, j], "k--", lw=1.0, label="reference $q_d$")
        axes[j].plot(res.t, res.q[:, j], lw=1.0, label=tag)
        axes[j].set_ylabel(labels[j])
    axes[0].legend(loc="upper right")
    body = sc.plant.body
    err = np.linalg.norm(np.array([tip_position(body, q) for q in res.q])
                         - np.array([tip_position(body, q) for q in res.q_d]), axis=1)
    axes[3].semilogy(res.t, np.maximum(1e3 * err, 1e-4), lw=1.0)
    axes[3].set_ylabel("tip error [mm]")
    axes[3].set_xlabel("t [s]")
    fig.suptitle(f"Example 3.7: states vs reference ({tag})")
    fig.tight_layout()
    p = out_dir / f"fig_3_20_states_{tag}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    files.append(str(p))
    if res.theta.shape[1] and tag == "pbac":
        L = sc.description.total_length
        a_true = np.array(sc.plant.effect("hyperelastic_stiffening").alpha[0])
        eps = res.q[:, 0]
        beta = np.hypot(res.q[:, 1], res.q[:, 2]) * L * (1.0 + eps)
        a_hat = np.tile(a_true, (len(res.t), 1))
        a_hat[:, [0, 1, 3, 4]] = res.theta[:, :4]
        ke, kb = stiffness_functions(a_true, eps, beta)
        ke_h = a_hat[:, 0] + a_hat[:, 1] * (np.tanh(a_hat[:, 2] * eps) ** 2 - 1.0)
        kb_h = a_hat[:, 3] + a_hat[:, 4] * (np.tanh(a_hat[:, 5] * beta) ** 2 - 1.0)
        n_ax = 4 if information is not None else 3
        fig, axes = plt.subplots(n_ax, 1, figsize=(8, 2.5 * n_ax), sharex=True)
        axes[0].plot(res.t, ke_h / ke, label=r"$\tilde k_e / k_e$")
        axes[0].plot(res.t, kb_h / kb, label=r"$\tilde k_b / k_b$")
        axes[0].plot(res.t, res.theta[:, 4] / sc.theta_true[4], label=r"$\tilde m_\delta / m_\delta$")
        axes[0].axhline(1.0, color="k", lw=0.8, ls="--")
        axes[0].set_ylabel("estimate / truth")
        axes[0].legend(loc="lower right")
        for j, k in enumerate(ESTIMATE_KEYS):
            axes[1].plot(res.t, res.theta[:, j] / sc.theta_true[j], label=k)
        axes[1].axhline(1.0, color="k", lw=0.8, ls="--")
        axes[1].set_ylabel("parameter / truth")
        axes[1].legend(loc="lower right", ncol=3)
        axes[2].plot(res.t, res.u / 1e3, lw=0.8)
        axes[2].set_ylabel("pressure [kPa]")
        if information is not None:
            axes[3].semilogy(res.t, np.maximum(information, 1e-6), lw=1.0)
            axes[3].set_ylabel(r"stack $\sigma_{min}$ [Pa]")
        axes[-1].set_xlabel("t [s]")
        mode = "composite" if information is not None else "gradient"
        fig.suptitle(f"Example 3.7: stiffness and payload estimates (PBAC, {mode} adaptation)")
        fig.tight_layout()
        p = out_dir / f"fig_3_21_estimates_{tag}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(str(p))
    if comparison:
        fig, ax = plt.subplots(figsize=(8, 4))
        for name, r in comparison.items():
            e = np.linalg.norm(np.array([tip_position(body, q) for q in r.q])
                               - np.array([tip_position(body, q) for q in r.q_d]), axis=1)
            ax.semilogy(r.t, np.maximum(1e3 * e, 1e-4), lw=0.9, label=name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("tip error [mm]")
        ax.legend()
        ax.set_title("Example 3.7: tip tracking error by law")
        fig.tight_layout()
        p = out_dir / "tip_error_comparison.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(str(p))
    return files


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    vals = tuple(float(v) for v in text.split(","))
    if len(vals) != n:
        raise ValueError(f"{what}: got {len(vals)} numbers, expected {n} (comma-separated)")
    return vals


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``soft-pbac-sim``."""
    ap = argparse.ArgumentParser(prog="soft-pbac-sim", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="example_3_7", choices=["example_3_7"])
    ap.add_argument("--json", required=True, type=Path, help="output JSON file")
    ap.add_argument("--law", default="pbac", choices=LAWS)
    ap.add_argument("--plots", type=Path, default=None, help="directory for PNG figures")
    ap.add_argument("--t-end", type=float, default=120.0, help="simulated time [s]")
    ap.add_argument("--steady-from", type=float, default=30.0, help="start of the steady state [s]")
    ap.add_argument("--compare", default="pd_gravity,computed_torque",
                    help="comma-separated laws to run on the same scenario, or 'none'")
    ap.add_argument("--control-rate", type=float, default=500.0, help="controller rate [Hz]")
    ap.add_argument("--plant-rate", type=float, default=1000.0, help="plant trapezoid step rate [Hz]")
    ap.add_argument("--asymmetry", action="store_true",
                    help="add radial_asymmetry (gain 1) to plant and model")
    ap.add_argument("--kappa-amp", type=float, default=30.0, help="curvature amplitude of eq. 3.61 [1/m]")
    ap.add_argument("--kpi", default=None, help="adaptation rates a1,a2,a4,a5,m (5 numbers)")
    ap.add_argument("--kd", default=None, help="K_d eps,kx,ky (3 numbers)")
    ap.add_argument("--adaptation", default="composite", choices=["composite", "gradient"],
                    help="PBAC update: gradient (eq. 3.55) + concurrent-learning stack, or gradient only")
    ap.add_argument("--composite-gain", type=float, default=None,
                    help="k_c of the concurrent-learning term [J/(Pa^2 s^2)] (default 1e-6)")
    ap.add_argument("--ct-omega", type=float, default=10.0, help="computed-torque natural frequency [rad/s]")
    args = ap.parse_args(argv)
    try:
        from soft_control.core.closed_loop import simulate_closed_loop
        from soft_control.core.scenarios import DEFAULT_COMPOSITE_GAIN, DEFAULT_KD, DEFAULT_KPI, example_3_7

        kpi = DEFAULT_KPI if args.kpi is None else _floats(args.kpi, 5, "--kpi")
        kd = DEFAULT_KD if args.kd is None else _floats(args.kd, 3, "--kd")
        compare = [] if args.compare.strip().lower() in ("", "none") else [
            c.strip() for c in args.compare.split(",")]
        for c in compare:
            if c not in LAWS:
                raise ValueError(f"--compare: got {c!r}, expected laws among {', '.join(LAWS)}")
        compare = [c for c in compare if c != args.law]

        kc = DEFAULT_COMPOSITE_GAIN if args.composite_gain is None else args.composite_gain
        record_every = 5

        def run(law_name: str) -> tuple[Any, Any, Any, list[float]]:
            sc = example_3_7(asymmetry=args.asymmetry, kappa_amp=args.kappa_amp, kpi=kpi, kd=kd,
                             adaptation=args.adaptation, composite_gain=kc)
            law = build_law(law_name, sc, args.ct_omega)
            info: list[float] = []
            stack = getattr(law, "stack", None)
            if stack is not None and getattr(law, "composite_on", False):
                step = law.step
                count = [0]

                def logged(t: float, q: Any, qd: Any, ref: Any, dt: float) -> Any:
                    out = step(t, q, qd, ref, dt)
                    if count[0] % record_every == 0:
                        info.append(stack.information())
                    count[0] += 1
                    return out

                law.step = logged
            res = simulate_closed_loop(sc.plant, law, sc.reference.sample, sc.x0, args.t_end,
                                       args.control_rate, args.plant_rate, record_every=record_every)
            return sc, res, law, info

        sc, res, law, info = run(args.law)
        out = {"scenario": args.scenario, "law": args.law, **evaluate_run(sc, res, args.steady_from)}
        if args.law == "pbac":
            out["adaptation"] = {"mode": args.adaptation, "composite_gain": kc if law.composite_on else 0.0,
                                 "stack_size": len(law.stack),
                                 "stack_information_pa": law.stack.information(),
                                 "stack_replacements": law.stack.replacements,
                                 "stack_times_s": sorted(law.stack.times)}
        out["settings"] = {
            "t_end_s": args.t_end, "steady_from_s": args.steady_from, "control_rate_hz": args.control_rate,
            "plant_rate_hz": args.plant_rate, "asymmetry": args.asymmetry, "kappa_amp_per_m": args.kappa_amp,
            "Lambda": sc.gains.Lambda.tolist(), "Kp": sc.gains.Kp.tolist(), "Kd": sc.gains.Kd.tolist(),
            "Kpi": sc.gains.Kpi.tolist(),
            "pressure_limits_pa": [float(sc.limits.u_min[0]), float(sc.limits.u_max[0])],
            "parameters": sc.control_model.param_names(), "theta_true": sc.theta_true.tolist(),
            "theta0": sc.theta0.tolist(), "theta_final": res.theta[-1].tolist(),
        }
        comp_results = {}
        out["comparison"] = {}
        for c in compare:
            sc_c, res_c, _, _ = run(c)
            comp_results[c] = res_c
            ev = evaluate_run(sc_c, res_c, args.steady_from)
            ev.pop("estimate_ratio_final")
            ev.pop("stiffness_ratio_final")
            out["comparison"][c] = ev
        if args.plots is not None:
            allres = {args.law: res, **comp_results}
            files = plot_run(sc, res, args.plots, args.law, allres if compare else None,
                             np.array(info) if len(info) == len(res.t) else None)
            for c, r in comp_results.items():
                files += plot_run(sc, r, args.plots, c)
            out["plots"] = files
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    except (ValueError, FloatingPointError, OSError) as exc:
        print(f"soft-pbac-sim: {exc}", file=sys.stderr)
        return 2
    keys = ("tip_rms_mm_steady", "tip_rms_percent_length", "estimate_ratio_final", "realtime_factor")
    print(json.dumps({k: out[k] for k in keys}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
