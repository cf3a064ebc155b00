"""Self-contained interactive HTML report of ``soft-diagnose`` (one file, no network).

``write_report(out_dir, result)`` writes ``out_dir/index.html``: plotly figures with plotly.js
inlined once (zoom, pan, hover; nothing is fetched), in the order a researcher reads them:

1. the verdict (which effect, or what is left and its form) and the models side by side (nrmse
   and RMS per joint, a bar chart when several models are compared: before/after);
2. per model and bag: measured vs simulated signals with the residual under each, the failure
   windows shaded on every panel and listed with a link that zooms all panels to the window;
3. the error against each regime; the findings in words;
4. the candidate ranking with its evidence (verdict, ``ambiguous_with`` and
   ``separating_experiment`` when the ranking gives them);
5. the residual: noise per joint, the test, the generalized-force terms with their reading and the
   ``soft-identify --add-term`` command.

The matplotlib PNGs for papers are still written beside it (``m0_signals.png`` ...) and embedded
at the end of the page. Plotting uses plotly (a maintained library that inlines into one file);
the only hand-written JavaScript is the one-line zoom link (``Plotly.relayout``).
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


# ----------------------------------------------------------------------------------------------
# interactive figures (plotly)
# ----------------------------------------------------------------------------------------------

COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#e377c2")
"""Model colours: the first model red, the others (and the fitted candidate) after it."""


def _div(fig: Any, div_id: str) -> str:
    """The figure as a <div> (plotly.js is inlined once in the page head)."""
    return fig.to_html(full_html=False, include_plotlyjs=False, div_id=div_id, config={"displaylogo": False})


def _decimate(t: np.ndarray, *ys: np.ndarray, max_points: int = 6000) -> tuple[np.ndarray, ...]:
    step = max(1, int(np.ceil(len(t) / max_points)))
    return (t[::step], *(y[::step] for y in ys))


def _smooth(t: np.ndarray, e: np.ndarray, window_s: float) -> np.ndarray:
    """Centred running mean of e (T,) over ``window_s`` (NaN ignored): what the noise hides."""
    n = max(1, int(round(window_s / max(float(np.median(np.diff(t))), 1e-9)))) if len(t) > 1 else 1
    good = np.isfinite(e)
    k = np.ones(n)
    num = np.convolve(np.where(good, e, 0.0), k, mode="same")
    den = np.convolve(good.astype(float), k, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / den


def signals_plot(
    k_set: int,
    sets_by_model: Sequence[tuple[str, Any]],
    failures: Sequence[Mapping[str, Any]],
    residual_of: Any,
) -> Any:
    """One bag: per measured joint a panel of measured vs simulated (every model) and, under it, a
    panel of the residual (measured - first model) with +-2 noise std; failure windows shaded."""
    from plotly.subplots import make_subplots

    name0, s0 = sets_by_model[0]
    joints = [j for j in range(len(s0.names)) if s0.measured[j]]
    titles = []
    for j in joints:
        titles += [f"{s0.names[j]}: measured vs simulated", f"{s0.names[j]}: residual (measured - {name0})"]
    fig = make_subplots(
        rows=2 * len(joints),
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.025,
        subplot_titles=titles,
        row_heights=[3, 2] * len(joints),
    )
    for r, j in enumerate(joints):
        row = 2 * r + 1
        t, ym = _decimate(s0.t, s0.q_meas[:, j])
        fig.add_scatter(
            x=t,
            y=ym,
            mode="markers",
            marker={"size": 2, "color": "#888"},
            name="measured",
            legendgroup="measured",
            showlegend=r == 0,
            row=row,
            col=1,
        )
        for m, (label, s) in enumerate(sets_by_model):
            t, ys = _decimate(s.t, s.q_sim[:, j])
            fig.add_scatter(
                x=t,
                y=ys,
                mode="lines",
                line={"width": 1.3, "color": COLORS[m % len(COLORS)]},
                name=label,
                legendgroup=label,
                showlegend=r == 0,
                row=row,
                col=1,
            )
        err = s0.q_meas[:, j] - s0.q_sim[:, j]
        t, e = _decimate(s0.t, err)
        fig.add_scatter(
            x=t,
            y=e,
            mode="lines",
            line={"width": 0.6, "color": "#f4a3a3"},
            name="residual",
            legendgroup="residual",
            showlegend=r == 0,
            row=row + 1,
            col=1,
        )
        t, es = _decimate(s0.t, _smooth(s0.t, err, 0.2))
        fig.add_scatter(
            x=t,
            y=es,
            mode="lines",
            line={"width": 1.6, "color": "#7f0000"},
            name="residual, 0.2 s mean",
            legendgroup="smooth",
            showlegend=r == 0,
            row=row + 1,
            col=1,
        )
        sigma = residual_of(s0.names[j])
        if sigma is not None:
            for sgn in (1, -1):
                fig.add_hline(
                    y=2 * sgn * sigma, line={"dash": "dot", "width": 1, "color": "#444"}, row=row + 1, col=1
                )
        fig.update_yaxes(title_text=s0.names[j].split("_", 1)[1], row=row, col=1)
    for w in failures:
        if w.get("experiment") == s0.name:
            fig.add_vrect(
                x0=w["t_start"],
                x1=w["t_end"],
                fillcolor="orange",
                opacity=0.18,
                line_width=0,
                row="all",
                col=1,
            )
    fig.update_xaxes(title_text="t [s] from the bag's first message", row=2 * len(joints), col=1)
    fig.update_layout(
        height=260 * len(joints) + 150,
        margin={"t": 110, "b": 40, "l": 60, "r": 20},
        title=f"{s0.name}: measured vs simulated, residual under each (dotted: +-2 noise std; "
        "orange: failure windows)",
        legend={"orientation": "h", "y": 1.025, "yanchor": "bottom", "x": 0.0},
    )
    return fig


def regimes_plot(regimes: Sequence[Any]) -> Any:
    """RMS normalized error per bin of each regime variable (red: a finding)."""
    from plotly.subplots import make_subplots

    regs = [g for g in regimes if len(g.centers) >= 2]
    cols = min(4, max(1, len(regs)))
    rows = max(1, (len(regs) + cols - 1) // cols)
    fig = make_subplots(
        rows=rows, cols=cols, subplot_titles=[g.label + (" *" if g.finding else "") for g in regs]
    )
    for k, g in enumerate(regs):
        fig.add_scatter(
            x=g.centers,
            y=g.err,
            mode="lines+markers",
            showlegend=False,
            line={"color": "#d62728" if g.finding else "#1f77b4"},
            hovertext=[f"{n} samples" for n in g.counts],
            row=k // cols + 1,
            col=k % cols + 1,
        )
        fig.update_xaxes(title_text=g.unit, row=k // cols + 1, col=k % cols + 1)
        fig.update_yaxes(rangemode="tozero", row=k // cols + 1, col=k % cols + 1)
    fig.update_layout(
        height=230 * rows + 60,
        margin={"t": 50, "b": 30},
        title="RMS normalized error per bin of each regime (* and red: a finding)",
    )
    return fig


def ranking_plot(cands: Sequence[Any]) -> Any:
    """Held-out error reduction per candidate (red: significant)."""
    import plotly.graph_objects as go

    c = list(cands)[::-1]
    fig = go.Figure(
        go.Bar(
            x=[100 * x.error_reduction for x in c],
            y=[x.effect for x in c],
            orientation="h",
            marker={"color": ["#d62728" if x.significant else "#999" for x in c]},
            hovertext=[str(x.evidence.get("verdict", "")) for x in c],
        )
    )
    fig.update_layout(
        height=60 + 28 * len(c),
        margin={"t": 40, "b": 40},
        xaxis_title="held-out nrmse reduction [%]",
        title="candidate effects of the library (red: significant)",
    )
    return fig


def terms_plot(terms: Sequence[Any]) -> Any:
    """Held-out error reduction per residual term."""
    import plotly.graph_objects as go

    t = list(terms)[::-1]
    fig = go.Figure(
        go.Bar(
            x=[100 * x.error_reduction for x in t],
            y=[x.label for x in t],
            orientation="h",
            marker={"color": "#9467bd"},
            hovertext=[x.reading for x in t],
        )
    )
    fig.update_layout(
        height=80 + 28 * len(t),
        margin={"t": 40, "b": 40, "l": 220},
        xaxis_title="held-out nrmse reduction [%]",
        title="generalized-force terms (residual)",
    )
    return fig


def compare_plot(models: Sequence[Mapping[str, Any]]) -> Any:
    """nrmse and per-joint normalized RMS of every model (before/after)."""
    import plotly.graph_objects as go

    fig = go.Figure()
    joints = sorted({k for m in models for k in m["json"]["metrics"].get("nrmse_per_joint", {})})
    for i, m in enumerate(models):
        met = m["json"]["metrics"]
        fig.add_bar(
            name=m["name"],
            x=["nrmse"] + joints,
            y=[met["nrmse"]] + [met.get("nrmse_per_joint", {}).get(j) for j in joints],
            marker={"color": COLORS[i % len(COLORS)]},
        )
    fig.update_layout(
        barmode="group",
        height=320,
        margin={"t": 40, "b": 40},
        title="models side by side: error / signal std (lower is better)",
    )
    return fig


# ----------------------------------------------------------------------------------------------
# the page
# ----------------------------------------------------------------------------------------------

STYLE = (
    "body{font-family:sans-serif;max-width:1400px;margin:auto;padding:1em;color:#222}"
    "table{border-collapse:collapse;margin:0.5em 0}"
    "td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px;vertical-align:top}"
    "th{background:#f3f3f3}img{max-width:100%;border:1px solid #eee;margin:4px 0}"
    ".bad{color:#b00}.ok{color:#070}"
    ".box{border:2px solid #999;padding:0.6em 1em;margin:1em 0;background:#fafafa}"
    "nav a{margin-right:1em}code{background:#f3f3f3;padding:1px 4px}li{margin:3px 0}"
)


def _verdict_box(m: Mapping[str, Any]) -> str:
    """What the model lacks, in one box at the top."""
    cands = m.get("candidates") or []
    res = m.get("residual")
    lines = []
    best = next((c for c in cands if c.significant), None)
    if best is not None:
        lines.append(
            f"<b class='bad'>Missing effect: {html.escape(best.effect)}</b> "
            f"(held-out error -{100 * best.error_reduction:.0f}%)."
        )
    elif cands:
        lines.append("No candidate of the library lowers the held-out error significantly.")
    if res is not None:
        if res.explained:
            lines.append("<b class='ok'>What is left is measurement noise</b> (explained).")
        else:
            top = res.terms[0] if res.terms else None
            lines.append(
                "<b class='bad'>Structure is left that no effect of the model explains</b>"
                + (f"; its form: {html.escape(top.reading)}." if top else ".")
            )
    return f"<div class='box'><b>{html.escape(m['name'])}</b>: " + " ".join(lines) + "</div>" if lines else ""


def _failures_html(k: int, failures: Sequence[Mapping[str, Any]], div_of: Mapping[str, str]) -> str:
    if not failures:
        return "<p class='ok'>No window where the error stands out from its average and the noise.</p>"
    rows = []
    for w in failures:
        div = div_of.get(w.get("experiment", ""), "")
        a, b = float(w["t_start"]), float(w["t_end"])
        pad = max(0.5, 0.25 * (b - a))
        link = (
            f"<a href='#{div}' onclick=\"zoomTo('{div}', {a - pad:.3f}, {b + pad:.3f})\">zoom</a>"
            if div
            else ""
        )
        rows.append(
            "<tr>"
            + "".join(
                f"<td>{html.escape(str(x))}</td>"
                for x in (w.get("experiment", ""), f"{a:.1f}", f"{b:.1f}", ", ".join(w["signals"]), w["note"])
            )
            + f"<td>{link}</td></tr>"
        )
    head = "".join(f"<th>{h}</th>" for h in ("bag", "t_start [s]", "t_end [s]", "signals", "note", ""))
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>"


def _candidates_html(cands: Sequence[Any], info: Mapping[str, Any]) -> str:
    rows = []
    for c in cands:
        ev = c.evidence or {}
        verdict = getattr(c, "verdict", None) or ev.get("verdict", "")
        amb = getattr(c, "ambiguous_with", None) or ev.get("ambiguous_with") or []
        sep = getattr(c, "separating_experiment", None) or ev.get("separating_experiment") or ""
        numbers = ", ".join(
            f"{k} {ev[k]:.3g}" for k in ("heldout_t", "p_value", "delta_bic") if isinstance(ev.get(k), float)
        )
        rows.append(
            [
                c.effect,
                f"{100 * c.error_reduction:.1f}%",
                "yes" if c.significant else "no",
                c.n_params_added,
                verdict,
                ", ".join(amb),
                sep,
                numbers,
            ]
        )
    return (
        f"<p>{html.escape(str(info.get('split', '')))}; baseline refit held-out nrmse "
        f"{_fmt(info.get('baseline_nrmse_heldout'))}.</p>"
        + _table(
            rows,
            [
                "effect",
                "held-out error reduction",
                "significant",
                "extra params",
                "verdict",
                "ambiguous with",
                "separating experiment",
                "evidence",
            ],
        )
    )


def _residual_html(res: Any, model_path: str) -> str:
    rows = [
        [
            j.joint,
            f"{j.noise_rms:.3g}",
            f"{j.residual_rms:.3g}",
            f"{j.residual_rms / j.noise_rms:.2f}",
            f"{j.p_value:.2g}",
            "structure left" if j.structured else "noise",
        ]
        for j in res.tests
    ]
    out = [
        f"<p>Test: {html.escape(res.test)}.</p>",
        _table(
            rows, ["joint", "noise RMS (from the data)", "residual RMS", "ratio", "Ljung-Box p", "verdict"]
        ),
    ]
    if res.explained:
        out.append(
            "<p class='ok'><b>explained</b>: the remaining error is indistinguishable from the noise.</p>"
        )
        return "".join(out)
    out.append(
        "<p class='bad'><b>not explained</b>: structure is left. Terms that lower the held-out error "
        f"(model held-out nrmse {res.nrmse_heldout:.4g}):</p>"
    )
    out.append(
        _table(
            [
                [f"{100 * t.error_reduction:.1f}%", t.joint, t.term, f"{t.coefficient:.3g}", t.reading]
                for t in res.terms
            ],
            ["held-out reduction", "joint", "term", "coefficient", "reading"],
        )
    )
    if res.terms:
        out.append(
            f"<p>Try: <code>soft-identify BAGS --model {html.escape(model_path)} --add-term "
            f'"{html.escape(res.terms[0].label)}" --out NEW.yaml</code>, then '
            f"<code>soft-new-effect NAME --from-model NEW.yaml</code>.</p>"
        )
    return "".join(out)


def write_report(out_dir: str | Path, result: Mapping[str, Any]) -> Path:
    """Write out_dir/index.html (one self-contained interactive file) and the PNGs beside it.

    ``result`` is what ``diagnose_cli.run`` returns: ``models``: dicts with ``name``, ``path``,
    ``json`` (the CONTRACT JSON), ``sets`` (SignalSets), ``analysis`` (sysid.analysis.analyze),
    ``candidates`` (CandidateResult list or None), ``rank_info``, ``after`` ({label: SignalSets}),
    ``residual`` (ResidualResult or None); ``bags``: list of bag paths.
    """
    from plotly.offline import get_plotlyjs

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    models = result["models"]
    body: list[str] = [
        "<h1>soft-diagnose report</h1>",
        f"<p>Bags: {html.escape(', '.join(map(str, result.get('bags', []))))}</p>",
    ]
    nav = ["<a href='#summary'>summary</a>"]
    body.append("<h2 id='summary'>Summary</h2>" + "".join(_verdict_box(m) for m in models))
    joint_names = sorted({k for m in models for k in m["json"]["metrics"]["q_rms"]})
    rows = [
        [
            m["name"],
            ", ".join(m["json"]["model_effects"]),
            _fmt(m["json"]["metrics"]["nrmse"]),
            _fmt(m["json"]["metrics"]["tip_rms_mm"]),
            _fmt(m["json"]["metrics"].get("tip_rms_percent")),
        ]
        + [_fmt(m["json"]["metrics"]["q_rms"].get(j)) for j in joint_names]
        for m in models
    ]
    body.append(
        "<h3>Models side by side</h3>"
        + _table(
            rows,
            ["model", "effects", "nrmse", "tip RMS [mm]", "tip [% L]"] + [f"{j} RMS" for j in joint_names],
        )
    )
    if len(models) > 1:
        body.append(_div(compare_plot(models), "compare"))
    pngs: list[str] = []
    for k, m in enumerate(models):
        a = m["analysis"]
        sec = f"m{k}"
        nav.append(f"<a href='#{sec}'>model {k + 1}</a>")
        body.append(f"<h2 id='{sec}'>Model {k + 1}: {html.escape(m['name'])}</h2>")
        res = m.get("residual")
        noise = dict(res.noise_rms) if res is not None else {}
        div_of: dict[str, str] = {}
        body.append(f"<h3 id='{sec}_signals'>Measured vs simulated</h3>")
        for b, s in enumerate(m["sets"]):
            by_model = [(m["name"], s)] + [(lab, o[b]) for lab, o in m.get("after", {}).items() if b < len(o)]
            if k == 0:
                by_model += [(o["name"], o["sets"][b]) for o in models[1:] if b < len(o["sets"])]
            div = f"{sec}_sig{b}"
            div_of[s.name] = div
            body.append(_div(signals_plot(b, by_model, a["failures"], noise.get), div))
        body.append(f"<h3 id='{sec}_fail'>Where it fails</h3>" + _failures_html(k, a["failures"], div_of))
        body.append(
            "<h3>How it fails</h3>"
            + (
                "<ul>" + "".join(f"<li>{html.escape(f)}</li>" for f in a["findings"]) + "</ul>"
                if a["findings"]
                else "<p>No regime or signature stands out.</p>"
            )
        )
        body.append(
            f"<h3 id='{sec}_regimes'>Error against each regime</h3>"
            + _div(regimes_plot(a["regimes"]), f"{sec}_reg")
        )
        cands = m.get("candidates") or []
        if cands:
            body.append(f"<h3 id='{sec}_cands'>Which effect of the library is missing</h3>")
            body.append(
                _div(ranking_plot(cands), f"{sec}_rank") + _candidates_html(cands, m.get("rank_info") or {})
            )
        if res is not None:
            body.append(f"<h3 id='{sec}_residual'>What is left: the residual and its form</h3>")
            if res.terms:
                body.append(_div(terms_plot(res.terms), f"{sec}_terms"))
            body.append(_residual_html(res, str(m.get("path", m["name"]))))
        pngs += _static_figures(k, m, out)
    body.append(
        "<h2 id='png'>Static figures (PNG, also written beside this file, for papers)</h2><details>"
        "<summary>show</summary>" + "".join(pngs) + "</details>"
    )
    nav.append("<a href='#png'>PNG</a>")
    head = (
        "<!doctype html><html><head><meta charset='utf-8'><title>soft-diagnose report</title>"
        f"<style>{STYLE}</style><script type='text/javascript'>{get_plotlyjs()}</script>"
        "<script>function zoomTo(id, a, b) { Plotly.relayout(id, {'xaxis.range': [a, b]}); }</script>"
        "</head><body>"
    )
    page = head + "<nav>" + "".join(nav) + "</nav>" + "\n".join(body) + "</body></html>"
    path = out / "index.html"
    path.write_text(page, encoding="utf-8")
    return path


def _static_figures(k: int, m: Mapping[str, Any], out: Path) -> list[str]:
    """The matplotlib PNGs of one model (written to out/, returned as embedded <img> tags)."""
    a = m["analysis"]
    tags = [
        _save(
            signals_figure(
                m["sets"], a["failures"], m.get("after", {}), f"{m['name']}: measured vs simulated"
            ),
            out,
            f"m{k}_signals",
        ),
        _save(
            error_figure(m["sets"], a["scales"], a["failures"], f"{m['name']}: error over time"),
            out,
            f"m{k}_error",
        ),
        _save(regimes_figure(a["regimes"], f"{m['name']}: error vs regime"), out, f"m{k}_regimes"),
    ]
    if m.get("candidates"):
        tags.append(
            _save(ranking_figure(m["candidates"], f"{m['name']}: candidate ranking"), out, f"m{k}_ranking")
        )
    return tags
