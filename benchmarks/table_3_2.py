"""The seed's Table 3.2 benchmark (Example 3.6): six-link arm, error and CPU time per (N_s, f_s) cell.

Set-up (seed Example 3.6, ``config/models/arm6_table32.yaml``): six links of 25 mm and 50 g
(L = 0.15 m) hanging down from rest (q = 0), 125 kPa cos(pi t) on bellow 1 of link 1 and zero
elsewhere (eq. 3.58), T = 10 s, implicit trapezoid (``soft_model.core.integrate.simulate``) at
f_s with N_s spatial steps (``SpatialSettings(N_s, scheme)``, ``--scheme rk2`` the seed's
explicit second-order MDE sweep, ``magnus4`` ours), tip positions from the scheme's own sweep.
The error of a cell is eq. 3.59: the mean tip distance to a reference over the samples of the
cell's own time grid in the last period [T - 1, T] (T_c = 1 s, Remark 3.7), in % of L.

Reference (``--ref``): by default ``dop853``, ONE reference that is neither scheme under test:
scipy's DOP853 (8th-order explicit Runge-Kutta, adaptive, rtol 1e-10, atol 1e-12) on the
magnus4 sweep at N_s = 60 (``--ref-ns``; magnus4 is N_s-converged there, see the magnus4
self-convergence table), the same model and input samples; it is computed once
and cached in ``benchmarks/results/table_3_2_reference.json`` (reused when its settings match),
so both schemes' tables are measured against the same trajectory. ``--ref NsxFs`` instead uses
the seed's own choice, the scheme under test at (N_s, f_s), e.g. ``500x500`` (self-convergence).
CPU time is the process time of ``simulate`` (numba compiled beforehand).

Usage::

    python benchmarks/table_3_2.py --reference-only                  # the DOP853 reference (~20 CPU min)
    python benchmarks/table_3_2.py --scheme magnus4 --json benchmarks/results/table_3_2.json
    python benchmarks/table_3_2.py --scheme rk2 --json benchmarks/results/table_3_2_rk2.json
    python benchmarks/table_3_2.py --cells 60x50,24x25               # a few cells

Writes the JSON ``{"scheme", "cells": [{"Ns", "fs", "error_percent", "cpu_s", "realtime_factor"}, ...],
"reference": {...}, ...}`` and, next to it, a Markdown table and a PNG plot (same stem).
``--scaling`` adds how the cost of a simulated second grows with the number of links (1..12) and with N_s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "soft_model"))

from soft_model.core.dynamics import SpatialSettings, Workspace, lagrangian  # noqa: E402
from soft_model.core.integrate import TimeSettings, simulate  # noqa: E402
from soft_model.tools.modelfile import load_model  # noqa: E402

MODEL = ROOT / "config" / "models" / "arm6_table32.yaml"
NS_ALL = (24, 36, 60, 90, 120, 180)
FS_ALL = (25, 50, 75, 100, 150, 250)
P_A = 125e3  # Pa, eq. 3.58
# seed Table 3.2 (MATLAB): (N_s, f_s) -> (error in % of L, CPU time [s])
SEED = {
    (24, 25): (19.0, 1.77), (36, 25): (9.37, 2.54), (60, 25): (5.36, 4.06),
    (90, 25): (4.63, 5.98), (120, 25): (4.62, 7.93), (180, 25): (4.43, 11.75),
    (24, 50): (17.5, 3.50), (36, 50): (7.04, 5.04), (60, 50): (4.33, 6.73),
    (90, 50): (3.69, 11.60), (120, 50): (3.60, 15.3), (180, 50): (3.69, 22.71),
    (24, 75): (13.77, 5.31), (36, 75): (5.80, 7.56), (60, 75): (4.51, 12.41),
    (90, 75): (4.22, 17.49), (120, 75): (3.68, 22.35), (180, 75): (3.72, 33.33),
    (24, 100): (14.73, 6.48), (36, 100): (6.12, 9.10), (60, 100): (4.42, 14.54),
    (90, 100): (3.71, 21.46), (120, 100): (3.53, 28.35), (180, 100): (2.89, 42.03),
    (24, 150): (15.22, 7.26), (36, 150): (5.73, 9.78), (60, 150): (4.32, 15.58),
    (90, 150): (3.46, 23.07), (120, 150): (3.16, 30.38), (180, 150): (2.67, 45.06),
    (24, 250): (14.61, 11.98), (36, 250): (5.32, 16.71), (60, 250): (4.14, 27.11),
    (90, 250): (3.35, 40.19), (120, 250): (2.86, 53.06), (180, 250): (2.21, 78.61),
}  # fmt: skip


def parse_cells(text: str) -> list[tuple[int, int]]:
    """``"60x50,24x25"`` -> [(60, 50), (24, 25)] as (N_s, f_s)."""
    cells = []
    for item in text.split(","):
        item = item.strip().lower()
        if not item:
            continue
        try:
            ns, fs = item.split("x")
            cells.append((int(ns), int(fs)))
        except ValueError:
            raise SystemExit(f"table_3_2: --cells: got {item!r}, expected NsxFs like 60x50") from None
    if not cells:
        raise SystemExit("table_3_2: --cells: got no cell, expected e.g. 60x50,24x25")
    return cells


def inputs(n_bellows: int, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Pressure samples (t_u (K,), U (K, n_bellows)) of eq. 3.58 at 2 kHz."""
    t_u = np.linspace(0.0, T, int(round(T * 2000)) + 1)
    U = np.zeros((t_u.size, n_bellows))
    U[:, 0] = P_A * np.cos(np.pi * t_u)
    return t_u, U


def grid(fs: float, T: float) -> np.ndarray:
    return np.linspace(0.0, T, int(round(T * fs)) + 1)


def run(ns: int, fs: float, T: float, scheme: str, t_out: np.ndarray | None = None, model_path: Path = MODEL):
    """Simulate one cell; returns (SimResult, model)."""
    model = load_model(model_path, SpatialSettings(ns, scheme))
    t_u, U = inputs(model.n_bellows, T)
    x0 = model.initial_state(np.zeros(model.nq), None, U[0])
    t_out = grid(fs, T) if t_out is None else t_out
    res = simulate(model, t_u, U, x0, t_out, TimeSettings(f_s=fs))
    return res, model


def tips(model, q: np.ndarray) -> np.ndarray:
    """Tip positions (T, 3) [m] as the model's own spatial scheme computes them (ws.g_tip of the sweep).

    For magnus4 this is the exact closed form; for rk2 it carries the scheme's O(h^2) error, as the
    seed's gamma(L, q) from its MDE does.
    """
    body = model.body
    ws = Workspace(body)
    zero = np.zeros(body.nq)
    out = np.empty((len(q), 3))
    for k, qi in enumerate(q):
        lagrangian(body, ws, np.ascontiguousarray(qi, dtype=float), zero)
        out[k] = ws.g_tip[:3, 3]
    return out


REF_NS = 60
REF_FS_OUT = 1500
"""Hz: the reference's output grid on [T - 1, T]; a multiple of every f_s of the table (and of 500)."""
REF_RTOL, REF_ATOL = 1e-10, 1e-12
REF_CACHE = ROOT / "benchmarks" / "results" / "table_3_2_reference.json"


def _covers(t_ref: np.ndarray, cells: list[tuple[int, int]], T: float) -> bool:
    for _, fs in cells:
        t = grid(fs, T)
        t = t[t >= T - 1.0 - 1e-9]
        idx = np.minimum(np.searchsorted(t_ref, t - 1e-9), t_ref.size - 1)
        if np.any(np.abs(t_ref[idx] - t) > 1e-9):
            return False
    return True


def _dop853(model, t_u: np.ndarray, U: np.ndarray, x0: np.ndarray, t_out: np.ndarray):
    """scipy DOP853 on the model's compiled right-hand side (``TrapezoidStepper.evaluate``, the same
    xdot the trapezoid solves; only the time stepping differs), inputs interpolated linearly."""
    from scipy.integrate import solve_ivp

    from soft_model.core.integrate import TrapezoidStepper, input_interpolator

    stepper = TrapezoidStepper(model, TimeSettings())
    u_of_t = input_interpolator(t_u, U, model.n_bellows)
    out = np.empty(x0.size)
    t_end = float(t_out[-1])
    mark = [0.0]

    def fun(t: float, y: np.ndarray) -> np.ndarray:
        if t >= mark[0]:
            print(f"reference: t = {t:5.2f} / {t_end} s", flush=True)
            mark[0] += 0.5
        return stepper.evaluate(t, y, u_of_t(t), out).copy()

    sol = solve_ivp(fun, (float(t_out[0]), t_end), x0, method="DOP853", t_eval=t_out,
                    rtol=REF_RTOL, atol=REF_ATOL)
    if not sol.success:
        raise SystemExit(f"table_3_2: reference (DOP853) failed: {sol.message}")
    return sol


def _model_hash() -> str:
    """sha256 of the resolved model file (robot and effects): the cache follows parameter changes."""
    import hashlib

    from soft_model.tools.modelfile import load_model_file

    text = json.dumps(load_model_file(MODEL).to_dict(), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def dop853_reference(T: float, ns: int, cache: Path, cells: list[tuple[int, int]]
                     ) -> tuple[dict, np.ndarray, np.ndarray]:
    """The one reference of both tables: DOP853 (rtol 1e-10, atol 1e-12) on the magnus4 sweep at N_s.

    Cached in ``cache`` (JSON) and reused when T, N_s and tolerances match. Returns (summary for the
    result JSON, output times on [T - 1, T] (K,), tip positions (K, 3) [m]).
    """
    key = {"method": "DOP853", "scheme": "magnus4", "Ns": ns, "rtol": REF_RTOL, "atol": REF_ATOL,
           "T_s": T, "fs_out": REF_FS_OUT, "model": str(MODEL.relative_to(ROOT)),
           "model_sha256": _model_hash()}
    data = None
    if cache.exists():
        data = json.loads(cache.read_text())
        if data.get("settings") != key:
            print(f"reference: {cache} has other settings, recomputing", flush=True)
            data = None
    if data is None:
        model = load_model(MODEL, SpatialSettings(ns, "magnus4"))
        t_u, U = inputs(model.n_bellows, T)
        x0 = model.initial_state(np.zeros(model.nq), None, U[0])
        t_last = grid(REF_FS_OUT, T)
        t_last = t_last[t_last >= T - 1.0 - 1e-9]
        t_out = np.concatenate([[0.0], t_last])
        print(f"reference: DOP853 rtol {REF_RTOL:g} on magnus4 N_s {ns}, T = {T} s (minutes) ...", flush=True)
        cpu0 = time.process_time()
        sol = _dop853(model, t_u, U, x0, t_out)
        cpu = time.process_time() - cpu0
        tip = tips(model, sol.y.T[1:, : model.nq])
        data = {"settings": key, "cpu_s": cpu, "n_evaluations": int(sol.nfev),
                "L_m": model.description.total_length, "t": t_last.tolist(), "tip_m": tip.tolist(),
                "loadavg_end": [round(x, 2) for x in os.getloadavg()]}
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps(data))
        print(f"reference: {data['n_evaluations']} evaluations, {data['cpu_s']:.0f} s CPU -> {cache}",
              flush=True)
    t_ref, tip = np.asarray(data["t"]), np.asarray(data["tip_m"])
    if not _covers(t_ref, cells, T):
        raise SystemExit(f"table_3_2: the reference's {REF_FS_OUT} Hz grid does not hold every cell's "
                         f"samples; use f_s dividing {REF_FS_OUT}")
    summary = {"method": "DOP853", "scheme": "magnus4", "Ns": ns, "rtol": REF_RTOL, "atol": REF_ATOL,
               "cpu_s": data["cpu_s"], "n_evaluations": data["n_evaluations"], "L_m": data["L_m"],
               "cache": str(cache.relative_to(ROOT)) if cache.is_relative_to(ROOT) else str(cache),
               "t_last": t_ref.tolist(), "tip_last_mm": (tip * 1e3).tolist(), "self_error_percent": None}
    return summary, t_ref, tip


RICH_FS = (3000, 6000)
"""Hz: the two trapezoid runs of the Richardson reference (multiples of REF_FS_OUT: outputs on steps)."""


def richardson_reference(T: float, ns: int, cells: list[tuple[int, int]], check_T: float | None
                         ) -> tuple[dict, np.ndarray, np.ndarray, float]:
    """The one reference of both tables: Richardson extrapolation of the trapezoid (order 2 -> 4).

    Two runs on the magnus4 sweep at N_s, f_s = 3000 and 6000 Hz, Newton tolerances 1e-12, output
    on their own steps; tip_ref = (4 tip_6000 - tip_3000) / 3, a fourth-order solution that is
    neither cell scheme (each cell is the plain second-order trapezoid at f_s <= 250 Hz, rk2 cells
    also on another sweep). Its error estimate is |tip_ref - tip_6000|. With ``check_T`` the
    extrapolation is also compared with scipy DOP853 (rtol 1e-10) over [0, check_T] (a full 10 s
    DOP853 run costs ~350 CPU s: ``--ref dop853``).
    """
    model = load_model(MODEL, SpatialSettings(ns, "magnus4"))
    t_u, U = inputs(model.n_bellows, T)
    x0 = model.initial_state(np.zeros(model.nq), None, U[0])
    t_last = grid(REF_FS_OUT, T)
    t_last = t_last[t_last >= T - 1.0 - 1e-9]
    t_out = np.concatenate([[0.0], t_last])
    tipsets, cpu = [], 0.0
    for fs in RICH_FS:
        print(f"reference: trapezoid magnus4 N_s {ns} at {fs} Hz ...", flush=True)
        res = simulate(model, t_u, U, x0, t_out, TimeSettings(f_s=fs, rtol=1e-12, atol=1e-12, max_newton=30))
        cpu += res.info["cpu_s"]
        tipsets.append(tips(model, res.q[1:]))
    tip = (4.0 * tipsets[1] - tipsets[0]) / 3.0
    L = model.description.total_length
    est = float(np.mean(np.linalg.norm(tip - tipsets[1], axis=1)) / L * 100.0)
    print(f"reference: Richardson correction of the {RICH_FS[1]} Hz run {est:.2e} % of L", flush=True)
    summary = {"method": "richardson", "scheme": "magnus4", "Ns": ns, "fs": list(RICH_FS), "cpu_s": cpu,
               "L_m": L, "correction_percent": est, "t_last": t_last.tolist(),
               "tip_last_mm": (tip * 1e3).tolist(), "self_error_percent": None}
    if check_T:
        tc = grid(REF_FS_OUT, check_T)
        rich = []
        for fs in RICH_FS:
            r = simulate(model, t_u, U, x0, tc, TimeSettings(f_s=fs, rtol=1e-12, atol=1e-12, max_newton=30))
            rich.append(tips(model, r.q))
        rtip = (4.0 * rich[1] - rich[0]) / 3.0
        cpu0 = time.process_time()
        sol = _dop853(model, t_u, U, x0, tc)
        dtip = tips(model, sol.y.T[:, : model.nq])
        d = np.linalg.norm(rtip - dtip, axis=1) / L * 100.0
        summary["check"] = {"method": "DOP853", "rtol": REF_RTOL, "atol": REF_ATOL, "T_s": check_T,
                            "cpu_s": time.process_time() - cpu0, "n_evaluations": int(sol.nfev),
                            "mean_percent": float(d.mean()), "max_percent": float(d.max()),
                            "plain_6000_mean_percent": float(np.mean(np.linalg.norm(
                                rich[1] - dtip, axis=1)) / L * 100.0)}
        print(f"reference check: Richardson vs DOP853 over [0, {check_T}] s: mean {d.mean():.2e}, "
              f"max {d.max():.2e} % of L", flush=True)
    return summary, t_last, tip, L


def self_reference(text: str, cells: list[tuple[int, int]], T: float, scheme: str, check: bool
                   ) -> tuple[dict, np.ndarray, np.ndarray, float]:
    """The seed's choice: the scheme under test at (N_s, f_s) of ``text`` (e.g. ``500x500``)."""
    (ref_ns, ref_fs) = parse_cells(text)[0]
    t_ref = np.unique(np.concatenate([grid(fs, T) for _, fs in cells] + [grid(ref_fs, T)]))
    t_ref = np.concatenate([[0.0], t_ref[t_ref >= T - 1.0 - 1e-9]])
    print(f"reference: {scheme} trapezoid at N_s {ref_ns}, f_s {ref_fs} Hz ...", flush=True)
    ref, ref_model = run(ref_ns, ref_fs, T, scheme, t_out=t_ref)
    ref_tip = tips(ref_model, ref.q)
    L = ref_model.description.total_length
    reference = {"method": "trapezoid", "scheme": scheme, "Ns": ref_ns, "fs": ref_fs,
                 "cpu_s": ref.info["cpu_s"],
                 "newton_iterations": ref.info.get("newton_iterations"), "t_last": ref.t[1:].tolist(),
                 "tip_last_mm": (ref_tip[1:] * 1e3).tolist(), "self_error_percent": None}
    if check:
        chk, chk_model = run(2 * ref_ns, 2 * ref_fs, T, scheme, t_out=t_ref)
        d = np.linalg.norm(tips(chk_model, chk.q[1:]) - ref_tip[1:], axis=1)
        reference["check"] = {"Ns": 2 * ref_ns, "fs": 2 * ref_fs, "cpu_s": chk.info["cpu_s"]}
        reference["self_error_percent"] = float(np.mean(d) / L * 100.0)
        print(f"reference check: {reference['self_error_percent']:.4f} % of L", flush=True)
    return reference, ref.t[1:], ref_tip[1:], L


def cell_tips(res, model, T: float) -> tuple[np.ndarray, np.ndarray]:
    """The cell's own samples in the last period [T - 1, T]: times (K,) and tips (K, 3) [m]."""
    sel = res.t >= T - 1.0 - 1e-9
    return res.t[sel], tips(model, res.q[sel])


def tip_error(t: np.ndarray, tip: np.ndarray, ref_t: np.ndarray, ref_tip: np.ndarray, L: float) -> float:
    """Eq. 3.59: mean tip distance to the reference at the cell's samples, in % of L."""
    idx = np.minimum(np.searchsorted(ref_t, t - 1e-9), ref_t.size - 1)
    if np.any(np.abs(ref_t[idx] - t) > 1e-9):
        raise RuntimeError("reference output times do not cover the cell's time grid")
    return float(np.mean(np.linalg.norm(tip - ref_tip[idx], axis=1)) / L * 100.0)


def reusable_cells(path: Path | None, scheme: str, T: float) -> dict[tuple[int, int], dict]:
    """Cells (with their tips and CPU times) of an earlier run of the same scheme, model and T."""
    if path is None:
        return {}
    data = json.loads(path.read_text())
    if data.get("scheme") != scheme or data.get("T_s") != T or data.get("model_sha256") != _model_hash():
        raise SystemExit(f"table_3_2: --reuse {path}: other scheme, T or model, expected {scheme}, T = {T}")
    return {(c["Ns"], c["fs"]): c for c in data["cells"] if "tip_last_m" in c}


def scaling(scheme: str, T: float = 2.0) -> dict:
    """CPU seconds per simulated second vs links (1..12, 10 steps per link) and vs N_s (six links)."""
    import tempfile

    import yaml

    from soft_model.tools.modelfile import load_model_file

    base = yaml.safe_load(MODEL.read_text())
    link = base["robot"]["links"][0]
    eff = load_model_file(MODEL).to_dict()["effects"]  # alpha_from resolved to one row per link
    per_link = {k: {p: [v[0]] for p, v in e.items()} if e else {} for k, e in eff.items()}
    out: dict = {"T_s": T, "fs": 50, "links": [], "ns": []}
    with tempfile.TemporaryDirectory() as tmp:
        for n in range(1, 13):
            data = {
                "robot": {**base["robot"], "name": f"chain{n}", "links": [link] * n},
                "effects": {k: {p: v * n for p, v in e.items()} for k, e in per_link.items()},
                "fit": {},
            }
            path = Path(tmp) / f"chain{n}.yaml"
            path.write_text(yaml.safe_dump(data))
            res, _ = run(10 * n, 50, T, scheme, model_path=path)
            cpu = res.info["cpu_s"]
            out["links"].append(
                {"n_links": n, "Ns": 10 * n, "cpu_s_per_s": cpu / T, "realtime_factor": T / cpu}
            )
            print(f"scaling: {n:2d} links, N_s {10 * n:3d}: {T / cpu:7.1f}x real time", flush=True)
    for ns in NS_ALL + (240, 360):
        res, _ = run(ns, 50, T, scheme)
        cpu = res.info["cpu_s"]
        out["ns"].append({"Ns": ns, "cpu_s_per_s": cpu / T, "realtime_factor": T / cpu})
        print(f"scaling: six links, N_s {ns:3d}: {T / cpu:7.1f}x real time", flush=True)
    return out


GOALS = {"rk2": (((60, 50), 30.0),), "magnus4": (((60, 50), 100.0), ((24, 25), 150.0))}
"""Real-time goals per scheme (issue 15 item 1): (N_s, f_s) -> minimum T / CPU time."""


def describe_reference(ref: dict) -> str:
    """One line naming the reference trajectory."""
    if ref.get("method") == "richardson":
        line = (f"Richardson extrapolation (4 x_6000 - x_3000) / 3 of the trapezoid at {ref['fs'][0]} and "
                f"{ref['fs'][1]} Hz on the magnus4 sweep at N_s = {ref['Ns']} (Newton tolerance 1e-12, "
                f"{ref['cpu_s']:.0f} s CPU; correction of the 6000 Hz run "
                f"{ref['correction_percent']:.1e} % of L)")
        if ref.get("check"):
            c = ref["check"]
            line += (f"; over [0, {c['T_s']:g}] s it differs from scipy DOP853 (rtol {c['rtol']:g}) by "
                     f"{c['mean_percent']:.1e} % of L on average, {c['max_percent']:.1e} at most")
        return line
    if ref.get("method") == "DOP853":
        return (f"scipy DOP853 (rtol {ref['rtol']:g}, atol {ref['atol']:g}) on the magnus4 sweep at "
                f"N_s = {ref['Ns']}, {ref['n_evaluations']} evaluations, {ref['cpu_s']:.0f} s CPU, "
                f"cached in {ref['cache']}")
    return (f"the {ref['scheme']} trapezoid itself at N_s = {ref['Ns']}, f_s = {ref['fs']} Hz "
            f"({ref['cpu_s']:.1f} s CPU; the seed's self-reference)")


def write_markdown(res: dict, path: Path) -> None:
    lines = [
        "# Seed Table 3.2 benchmark (six-link arm, T = 10 s)",
        "",
        f"Command: `{res['command']}`  ",
        f"Scheme: {res['scheme']}; reference: {describe_reference(res['reference'])}.  ",
        f"Machine: {res['machine']['cores']} cores, load average {res['machine']['loadavg_start']} at start, "
        f"{res['machine']['loadavg_end']} at end (CPU = process time, unaffected by waiting).",
        "",
        *([f"Cells simulated and timed by the run that wrote `{res['reused_cells_from']}` "
           "(same scheme and model); only their error is measured here.", ""]
          if res.get("reused_cells_from") else []),
        "Each cell: error in % of L (eq. 3.59, last period) / CPU time [s] / real-time factor; "
        "the seed's MATLAB figures in brackets (error / CPU).",
        "",
    ]
    if res["reference"].get("self_error_percent") is not None:
        lines += [
            f"Reference check: N_s = {res['reference']['check']['Ns']}, "
            f"f_s = {res['reference']['check']['fs']} Hz "
            f"differs from the reference by {res['reference']['self_error_percent']:.2g} % of L.",
            "",
        ]
    cells = {(c["Ns"], c["fs"]): c for c in res["cells"]}
    ns_list = sorted({c["Ns"] for c in res["cells"]})
    fs_list = sorted({c["fs"] for c in res["cells"]})
    lines.append("| f_s \\ N_s | " + " | ".join(str(n) for n in ns_list) + " |")
    lines.append("|---" * (len(ns_list) + 1) + "|")
    for fs in fs_list:
        row = [f"{fs} Hz"]
        for ns in ns_list:
            c = cells.get((ns, fs))
            if c is None:
                row.append("")
                continue
            s = f"{c['error_percent']:.2g} / {c['cpu_s']:.2f} s / {c['realtime_factor']:.0f}x"
            if (ns, fs) in SEED:
                s += f" ({SEED[(ns, fs)][0]} / {SEED[(ns, fs)][1]} s)"
            row.append(s)
        lines.append("| " + " | ".join(row) + " |")
    goals = res["goals"]
    lines += ["", "Goals (issue 15 item 1):", ""]
    for k, v in goals.items():
        lines.append(f"- {k}: {v}")
    if res.get("scaling"):
        sc = res["scaling"]
        lines += [
            "",
            f"## Cost per simulated second (f_s = {sc['fs']} Hz, T = {sc['T_s']} s runs)",
            "",
            "| links | N_s | CPU s per s | real-time factor |",
            "|---|---|---|---|",
        ]
        for r in sc["links"]:
            lines.append(
                f"| {r['n_links']} | {r['Ns']} | {r['cpu_s_per_s']:.4f} | {r['realtime_factor']:.1f}x |"
            )
        lines += ["", "| six links, N_s | CPU s per s | real-time factor |", "|---|---|---|"]
        for r in sc["ns"]:
            lines.append(f"| {r['Ns']} | {r['cpu_s_per_s']:.4f} | {r['realtime_factor']:.1f}x |")
    lines.append("")
    path.write_text("\n".join(lines))


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.3))
    fs_list = sorted({c["fs"] for c in res["cells"]})
    for fs in fs_list:
        rows = sorted((c for c in res["cells"] if c["fs"] == fs), key=lambda c: c["Ns"])
        ns_ = [c["Ns"] for c in rows]
        (line,) = ax[0].plot(ns_, [c["error_percent"] for c in rows], "o-", label=f"{fs} Hz")
        seed = [(c["Ns"], SEED[(c["Ns"], fs)][0]) for c in rows if (c["Ns"], fs) in SEED]
        if seed:
            ax[0].plot(*zip(*seed, strict=True), "x:", color=line.get_color())
        ax[1].plot([c["Ns"] for c in rows], [c["realtime_factor"] for c in rows], "o-", label=f"{fs} Hz")
    ax[0].set(xlabel="N_s", ylabel="tip error [% of L]", title="error (o: this stack, x: seed MATLAB)")
    ax[0].set_yscale("log")
    ax[1].set(xlabel="N_s", ylabel="real-time factor", title="speed (T / CPU time)")
    ax[1].set_yscale("log")
    ax[1].axhline(30, color="grey", ls=":")
    ax[1].axhline(150, color="grey", ls="--")
    rtip = np.asarray(res["reference"]["tip_last_mm"])
    ax[2].plot(rtip[:, 0], rtip[:, 2], "k.", ms=2, label="reference, last period")
    ax[2].set(xlabel="x [mm]", ylabel="z [mm] (down)", title="tip path in the periodic regime")
    ax[2].invert_yaxis()
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default=None, help="NsxFs list, e.g. 60x50,24x25 (default: all 36)")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "table_3_2.json")
    ap.add_argument("--scheme", default="magnus4", choices=("magnus4", "rk2"))
    ap.add_argument("--ref", default="richardson",
                    help="richardson (default) or dop853: one reference for both schemes; or NsxFs: the "
                         "scheme under test at those settings, the seed's self-reference (seed: 500x500)")
    ap.add_argument("--ref-check-T", type=float, default=None,
                    help="with --ref richardson: compare it with DOP853 over [0, this] s")
    ap.add_argument("--ref-ns", type=int, default=REF_NS, help="N_s of the DOP853 reference's magnus4 sweep")
    ap.add_argument("--ref-cache", type=Path, default=REF_CACHE, help="cache of the DOP853 reference (JSON)")
    ap.add_argument("--reference-only", action="store_true", help="compute (or check) the reference and stop")
    ap.add_argument("--reuse", type=Path, default=None,
                    help="take the cells (tips, CPU times) of an earlier JSON of the same scheme and model, "
                         "measure them against this run's reference")
    ap.add_argument("--ref-check", action="store_true",
                    help="with --ref NsxFs: also run a finer self-reference (2x N_s, 2x f_s)")
    ap.add_argument("--T", type=float, default=10.0, help="simulated time [s] (seed: 10)")
    ap.add_argument("--scaling", action="store_true", help="also cost vs links (1..12) and vs N_s")
    args = ap.parse_args(argv)
    cells = parse_cells(args.cells) if args.cells else [(ns, fs) for fs in FS_ALL for ns in NS_ALL]
    T = args.T
    t0 = time.perf_counter()
    load = [round(x, 2) for x in os.getloadavg()]

    # compile / warm up numba and the model code outside the timings
    run(12, 50, 0.2, args.scheme)
    if args.ref.lower() == "dop853":
        reference, ref_t, ref_tip = dop853_reference(T, args.ref_ns, args.ref_cache, cells)
        L = reference["L_m"]
    elif args.ref.lower() == "richardson":
        reference, ref_t, ref_tip, L = richardson_reference(T, args.ref_ns, cells, args.ref_check_T)
    else:
        reference, ref_t, ref_tip, L = self_reference(args.ref, cells, T, args.scheme, args.ref_check)
    if args.reference_only:
        print(f"reference ready: {args.ref_cache}")
        return 0

    out_cells = []
    reuse = reusable_cells(args.reuse, args.scheme, T)
    for ns, fs in cells:
        if (ns, fs) in reuse:  # simulated (and timed) by the earlier run; only the error is new
            c = dict(reuse[(ns, fs)])
            t_c, tip_c = np.asarray(c["t_last"]), np.asarray(c["tip_last_m"])
            cpu = c["cpu_s"]
        else:
            res, model = run(ns, fs, T, args.scheme)
            t_c, tip_c = cell_tips(res, model, T)
            cpu = res.info["cpu_s"]
            c = {
                "Ns": ns,
                "fs": fs,
                "cpu_s": cpu,
                "realtime_factor": T / cpu,
                "newton_iterations": res.info.get("newton_iterations"),
                "unconverged_steps": res.info.get("unconverged_steps"),
                "t_last": t_c.tolist(),
                "tip_last_m": tip_c.tolist(),
            }
        err = tip_error(t_c, tip_c, ref_t, ref_tip, L)
        c["error_percent"] = err
        if (ns, fs) in SEED:
            c["seed_error_percent"], c["seed_cpu_s"] = SEED[(ns, fs)]
        out_cells.append(c)
        print(
            f"N_s {ns:3d} f_s {fs:3d} Hz: error {err:6.3f} % of L"
            + (f" (seed {SEED[(ns, fs)][0]})" if (ns, fs) in SEED else "")
            + f", CPU {cpu:6.3f} s, {T / cpu:6.1f}x real time, Newton iterations {c['newton_iterations']}",
            flush=True,
        )

    goals = {}
    by = {(c["Ns"], c["fs"]): c for c in out_cells}
    seeded = [c for c in out_cells if "seed_error_percent" in c]
    if seeded:
        worse = [f"{c['Ns']}x{c['fs']}" for c in seeded if c["error_percent"] > c["seed_error_percent"]]
        goals["every cell at or below the seed's error"] = "yes" if not worse else f"no: {', '.join(worse)}"
    for (ns, fs), goal in GOALS[args.scheme]:
        if (ns, fs) in by:
            rtf = by[(ns, fs)]["realtime_factor"]
            verdict = "yes" if rtf >= goal else "no"
            goals[f"({ns}, {fs} Hz) >= {goal:.0f}x real time"] = f"{verdict} ({rtf:.1f}x)"

    import numba

    res_all = {
        "command": "python benchmarks/table_3_2.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "scheme": args.scheme,
        "T_s": T,
        "L_m": L,
        "input": "125 kPa cos(pi t) on bellow 1 of link 1 (seed eq. 3.58)",
        "model": str(MODEL.relative_to(ROOT)),
        "model_sha256": _model_hash(),
        "reused_cells_from": None if args.reuse is None else str(args.reuse),
        "cells": out_cells,
        "reference": reference,
        "goals": goals,
        "machine": {
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "numba": numba.__version__,
            "loadavg_start": load,
        },
    }
    if args.scaling:
        res_all["scaling"] = scaling(args.scheme)
    res_all["machine"]["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    res_all["wall_s"] = time.perf_counter() - t0
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res_all, indent=2))
    write_markdown(res_all, args.json.with_suffix(".md"))
    plot(res_all, args.json.with_suffix(".png"))
    for k, v in goals.items():
        print(f"goal: {k}: {v}")
    print(f"wrote {args.json}, {args.json.with_suffix('.md').name}, {args.json.with_suffix('.png').name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
