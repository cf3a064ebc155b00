"""Self-contained HTML report of ``soft-diagnose`` (PNGs embedded as base64 and also written beside it).

``write_report(out_dir, result)`` draws, per model and bag: measured vs simulated signals (with
the top candidate's "after" curve when one was fitted), the normalized error over time with the
failure windows shaded, the error against the regimes, the candidate ranking, and a table of
several models side by side. A person should see the failure before reading a number.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out_dir: Path, name: str) -> str:
    """Save ``fig`` as out_dir/name.png and return an <img> tag with the PNG embedded."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    data = buf.getvalue()
    (out_dir / f"{name}.png").write_bytes(data)
    _plt().close(fig)
    b64 = base64.b64encode(data).decode("ascii")
    return f'<img alt="{html.escape(name)}" src="data:image/png;base64,{b64}"/>'


def signals_figure(
    sets: Sequence[Any],
    failures: Sequence[Mapping[str, Any]],
    others: Mapping[str, Sequence[Any]],
    title: str,
) -> Any:
    """Measured vs simulated signals of each bag (rows: bags, columns: measured joints)."""
    plt = _plt()
    meas_cols = [j for j in range(len(sets[0].names)) if any(s.measured[j] for s in sets)]
    fig, axes = plt.subplots(
        len(sets),
        max(1, len(meas_cols)),
        figsize=(5.2 * max(1, len(meas_cols)), 2.6 * len(sets)),
        squeeze=False,
    )
    for r, s in enumerate(sets):
        for c, j in enumerate(meas_cols):
            ax = axes[r][c]
            ax.plot(s.t, s.q_meas[:, j], ".", ms=1.5, color="0.45", label="measured")
            ax.plot(s.t, s.q_sim[:, j], "-", lw=1.1, color="tab:red", label="model")
            for lab, oth in others.items():
                if r < len(oth):
                    ax.plot(oth[r].t, oth[r].q_sim[:, j], "-", lw=1.0, label=lab)
            for w in failures:
                if w.get("experiment") == s.name:
                    ax.axvspan(w["t_start"], w["t_end"], color="tab:orange", alpha=0.15)
            ax.set_title(f"{s.name}: {s.names[j]}", fontsize=8)
            ax.tick_params(labelsize=7)
            if r == len(sets) - 1:
                ax.set_xlabel("t [s]", fontsize=8)
    axes[0][0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=9)
    return fig


def error_figure(
    sets: Sequence[Any], scales: np.ndarray, failures: Sequence[Mapping[str, Any]], title: str
) -> Any:
    """Normalized error over time with the failure windows shaded."""
    from soft_model.sysid.signals import normalized_error, running_rms

    plt = _plt()
    fig, axes = plt.subplots(len(sets), 1, figsize=(10, 2.2 * len(sets)), squeeze=False)
    for r, s in enumerate(sets):
        ax = axes[r][0]
        en = normalized_error(s, scales)
        n = max(3, int(round(1.0 / max(float(np.median(np.diff(s.t))), 1e-6))))
        ax.plot(s.t, en, color="0.6", lw=0.6, label="normalized error")
        ax.plot(s.t, running_rms(en, n), color="tab:red", lw=1.2, label="running RMS (1 s)")
        for w in failures:
            if w.get("experiment") == s.name:
                ax.axvspan(w["t_start"], w["t_end"], color="tab:orange", alpha=0.25)
                ax.text(w["t_start"], ax.get_ylim()[1] * 0.9, "fails", fontsize=7, color="tab:orange")
        ax.set_ylabel("error / signal std", fontsize=8)
        ax.set_title(s.name, fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1][0].set_xlabel("t [s] from the bag's first message", fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    return fig


def regimes_figure(regimes: Sequence[Any], title: str) -> Any:
    """RMS normalized error per bin of each regime variable."""
    plt = _plt()
    regs = [g for g in regimes if len(g.centers) >= 2]
    n = max(1, len(regs))
    cols = min(4, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 2.5 * rows), squeeze=False)
    for k, g in enumerate(regs):
        ax = axes[k // cols][k % cols]
        ax.plot(g.centers, g.err, "o-", color="tab:blue" if not g.finding else "tab:red", ms=3)
        ax.set_title(g.label + (" *" if g.finding else ""), fontsize=8)
        ax.set_xlabel(g.unit, fontsize=7)
        ax.tick_params(labelsize=7)
        ax.set_ylim(bottom=0)
    for k in range(len(regs), rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle(title + " (RMS normalized error per bin; * = finding)", fontsize=9)
    fig.tight_layout()
    return fig


def ranking_figure(cands: Sequence[Any], title: str) -> Any:
    """Bar chart of the held-out error reduction per candidate (significant in red)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 0.35 * max(3, len(cands)) + 0.8))
    names = [c.effect for c in cands][::-1]
    vals = [100 * c.error_reduction for c in cands][::-1]
    colors = ["tab:red" if c.significant else "0.6" for c in cands][::-1]
    ax.barh(names, vals, color=colors)
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("held-out nrmse reduction [%] (red: significant)", fontsize=8)
    ax.tick_params(labelsize=8)
    ax.set_title(title, fontsize=9)
    return fig


def _table(rows: Sequence[Sequence[Any]], head: Sequence[str]) -> str:
    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_report(out_dir: str | Path, result: Mapping[str, Any]) -> Path:
    """Write out_dir/index.html (+ PNGs). ``result`` is what ``diagnose_cli.run`` returns.

    Expected keys: ``models``: list of dicts with ``name``, ``json`` (the CONTRACT JSON), ``sets``
    (SignalSets), ``analysis`` (sysid.analysis.analyze output), ``candidates`` (CandidateResult list),
    ``after`` ({label: SignalSets}) ; ``bags``: list of bag paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    models = result["models"]
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>soft-diagnose report</title>",
        "<style>body{font-family:sans-serif;max-width:1300px;margin:auto;padding:1em}"
        "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;"
        "font-size:13px}img{max-width:100%;border:1px solid #eee;margin:4px 0}"
        ".bad{color:#b00}.ok{color:#070}li{margin:3px 0}</style></head><body>",
        "<h1>soft-diagnose report</h1>",
        f"<p>Bags: {html.escape(', '.join(str(b) for b in result.get('bags', [])))}</p>",
    ]
    # side-by-side table of models
    joint_names = sorted({k for m in models for k in m["json"]["metrics"]["q_rms"]})
    head = ["model", "effects", "nrmse", "tip RMS [mm]", "tip [% L]"] + [f"{j} RMS" for j in joint_names]
    rows = []
    for m in models:
        met = m["json"]["metrics"]
        rows.append(
            [
                m["name"],
                ", ".join(m["json"]["model_effects"]),
                _fmt(met["nrmse"]),
                _fmt(met["tip_rms_mm"]),
                _fmt(met.get("tip_rms_percent")),
            ]
            + [_fmt(met["q_rms"].get(j)) for j in joint_names]
        )
    parts.append("<h2>Models side by side</h2>" + _table(rows, head))
    for k, m in enumerate(models):
        a = m["analysis"]
        parts.append(f"<h2>Model {k + 1}: {html.escape(m['name'])}</h2>")
        parts.append(
            _save(
                signals_figure(
                    m["sets"], a["failures"], m.get("after", {}), f"{m['name']}: measured vs simulated"
                ),
                out,
                f"m{k}_signals",
            )
        )
        parts.append("<h3>Where it fails</h3>")
        if a["failures"]:
            parts.append(
                _table(
                    [
                        [
                            w["experiment"],
                            f"{w['t_start']:.1f}",
                            f"{w['t_end']:.1f}",
                            ", ".join(w["signals"]),
                            w["note"],
                        ]
                        for w in a["failures"]
                    ],
                    ["bag", "t_start [s]", "t_end [s]", "signals", "note"],
                )
            )
        else:
            parts.append(
                "<p class='ok'>No window where the error stands out from its average and the noise.</p>"
            )
        parts.append(
            _save(
                error_figure(m["sets"], a["scales"], a["failures"], f"{m['name']}: error over time"),
                out,
                f"m{k}_error",
            )
        )
        parts.append(
            "<h3>How it fails</h3><ul>"
            + "".join(f"<li>{html.escape(f)}</li>" for f in a["findings"])
            + "</ul>"
            if a["findings"]
            else "<p>No regime or signature stands out.</p>"
        )
        parts.append(
            _save(regimes_figure(a["regimes"], f"{m['name']}: error vs regime"), out, f"m{k}_regimes")
        )
        cands = m.get("candidates") or []
        if cands:
            info = m.get("rank_info", {})
            parts.append(
                f"<h3>Which effect is missing</h3><p>{html.escape(str(info.get('split', '')))}; "
                f"baseline refit held-out nrmse {_fmt(info.get('baseline_nrmse_heldout'))}.</p>"
            )
            parts.append(
                _save(ranking_figure(cands, f"{m['name']}: candidate ranking"), out, f"m{k}_ranking")
            )
            parts.append(
                _table(
                    [
                        [
                            c.effect,
                            f"{100 * c.error_reduction:.1f}%",
                            "yes" if c.significant else "no",
                            c.n_params_added,
                            c.evidence.get("verdict", ""),
                        ]
                        for c in cands
                    ],
                    ["effect", "held-out error reduction", "significant", "extra params", "evidence"],
                )
            )
    parts.append("</body></html>")
    path = out / "index.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
