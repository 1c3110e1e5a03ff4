"""A reproduction's pictures and pages: Figs. 2a-6 of the paper, ``summary.md`` (the README's
table and claims) and ``index.html`` (every figure, the summary table and the claims).

The figures read the tables of :mod:`.aggregate`, selecting rows by their structured fields
(controller, preset, n_uavs, hop_limit), never by label.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import pandas as pd

from cocogames.apps.reproduce.aggregate import lookup
from cocogames.apps.reproduce.plan import HOP_LIMITS, SWARM_SIZES, Experiment
from cocogames.io.files import save_figure, write_text
from cocogames.io.manifest import check_run

__all__ = ["FIG3B_CASES", "fig2a", "fig2b", "fig2b_data", "fig3a", "fig3b", "fig3b_data", "fig4",
           "fig5", "fig6", "write_figures", "markdown_report", "write_index"]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _select(ts, experiment: Experiment, n_uavs: int, hop_limit: int) -> pd.DataFrame:
    """The rows of ``ts`` of one experiment x configuration."""
    if ts.empty:
        return ts
    return ts[(ts["controller"] == experiment.controller) & (ts["preset"] == experiment.preset)
              & (ts["n_uavs"] == n_uavs) & (ts["hop_limit"] == hop_limit)]


def _band(ax, ts, column, label, color):
    g = ts.groupby("t")[column]
    mean, std = g.mean(), g.std().fillna(0.0)
    ax.plot(mean.index, mean.values, color=color, lw=1.8, label=label)
    ax.fill_between(mean.index, mean - std, mean + std, color=color, alpha=0.18, lw=0)


COLORS = {3: "tab:blue", 5: "tab:orange", 8: "tab:red", 1: "tab:purple", 2: "tab:green"}


def fig2a(channel, seed: int = 0):
    """RSS vs distance: expected, and mean ± std of faded samples."""
    from cocogames.models.channel import expected_rss_dbm, sample_fading_db
    plt = _plt()
    d = np.linspace(1, 200, 200)
    rng = np.random.default_rng([seed, 0x2A])
    samples = expected_rss_dbm(d, channel)[None, :] + sample_fading_db(rng, (2000, d.size),
                                                                         channel)
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    ax.plot(d, expected_rss_dbm(d, channel), color="k", lw=1.5, label="expected $\\psi_R$")
    m, s = samples.mean(axis=0), samples.std(axis=0)
    ax.fill_between(d, m - s, m + s, color="tab:blue", alpha=0.25, label="±1 std with fading")
    ax.axhline(channel.sensitivity_dbm, color="tab:red", ls="--", lw=1,
               label=f"sensitivity {channel.sensitivity_dbm:.0f} dBm")
    ax.set_xlabel("distance (m)")
    ax.set_ylabel("RSS (dBm)")
    ax.set_title(f"Fig. 2a · RSS vs distance (fading variance {channel.fading_var_db2:g} dB²)")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def fig2b_data(channel, trials: int = 20, n: int = 8) -> pd.DataFrame:
    """An expanding 8-UAV swarm: reachable nodes and hop count vs average inter-UAV distance,
    one row per distance and fading draw."""
    from cocogames.network import faded_hop_counts
    base = np.random.default_rng([0, 0x2B]).normal(size=(n, 2))
    diffs = base[:, None] - base[None, :]
    mean_d = np.linalg.norm(diffs, axis=-1)[np.triu_indices(n, 1)].mean()
    rows = []
    for target in np.arange(10.0, 151.0, 5.0):
        pos = np.column_stack([base * target / mean_d, np.full(n, 20.0)])
        for seed in range(trials):
            hops = faded_hop_counts(pos, np.random.default_rng([seed, 0x2B, int(target)]),
                                    channel)
            reach = np.isfinite(hops) & ~np.eye(n, dtype=bool)
            rows.append({"distance": target, "seed": seed,
                         "reachable": reach.sum(axis=1).mean() + 1,
                         "hops": hops[reach].mean() if reach.any() else np.nan})
    return pd.DataFrame(rows)


def fig2b(channel, trials: int = 20):
    """Reachable nodes and hop count vs distance (:func:`fig2b_data`), mean ± std."""
    plt = _plt()
    df = fig2b_data(channel, trials)
    g = df.groupby("distance")
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    for col, color, label, axis in (("reachable", "tab:blue", "communicating nodes", ax),
                                    ("hops", "tab:red", "average hop count", ax.twinx())):
        m, s = g[col].mean(), g[col].std()
        axis.plot(m.index, m.values, color=color, lw=1.8, label=label)
        axis.fill_between(m.index, m - s, m + s, color=color, alpha=0.18, lw=0)
        axis.set_ylabel(label + (" (incl. itself)" if col == "reachable" else ""), color=color)
    ax.set_xlabel("average inter-UAV distance (m)")
    ax.set_title("Fig. 2b · expanding 8-UAV swarm, mean ± std over fading draws")
    ax.grid(alpha=0.3)
    return fig


FIG3B_CASES = tuple((m, 1000) for m in (1, 2, 4, 8, 16, 32)) + ((8, 100), (8, 10000))


def fig3b_data(coverage_modes=("expected", "fixed"), repeats: int = 5,
               cases=FIG3B_CASES, solver: str = "fast") -> pd.DataFrame:
    """Time of one UAV's local stage (the game on {i} ∪ N_i, 49 actions): coverage computation
    and mean field separately, median of ``repeats`` after a warm-up; ``cases`` are
    (|N_i|, ROI cells) pairs. Uses the instances of :mod:`cocogames.apps.bench`."""
    from cocogames.apps.bench import local_instance, local_stage_times
    rows = []
    for coverage in coverage_modes:
        for n_nb, cells in cases:
            inst = local_instance(n_nb, cells)
            local_stage_times(*inst, coverage, solver)  # warm-up (compilation, caches)
            times = np.array([local_stage_times(*inst, coverage, solver) for _ in range(repeats)])
            rows.append({"coverage": coverage, "neighbours": n_nb, "cells": inst[2].n_cells,
                         "coverage_ms": 1000 * np.median(times[:, 0]),
                         "mean_field_ms": 1000 * np.median(times[:, 1])})
    return pd.DataFrame(rows)


def fig3b(data: pd.DataFrame):
    """Local-stage times (:func:`fig3b_data`) vs neighbours and vs ROI size."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for coverage, ls in (("expected", "-"), ("fixed", "--")):
        d = data[data["coverage"] == coverage]
        by_nb = d[d["cells"].between(700, 1400)].sort_values("neighbours")
        by_cells = d[d["neighbours"] == 8].sort_values("cells")
        for ax, df, x in ((axes[0], by_nb, "neighbours"), (axes[1], by_cells, "cells")):
            ax.plot(df[x], df["coverage_ms"], ls, marker="o", color="tab:blue",
                    label=f"coverage ({coverage})")
            ax.plot(df[x], df["mean_field_ms"], ls, marker="s", color="tab:red",
                    label=f"mean field ({coverage})")
    axes[0].set_xlabel("neighbours $|N_i|$ (ROI ≈ 1000 cells)")
    axes[1].set_xlabel("ROI size (cells of 100 m², $|N_i|$ = 8)")
    axes[1].set_xscale("log")
    for ax in axes:
        ax.set_ylabel("time of one local stage (ms)")
        ax.set_yscale("log")
        ax.axhline(50, color="k", lw=0.8, ls=":", label="paper: 50 ms")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 3b · one UAV's local stage game (49 actions, fast solver), median of "
                 "5 repeats")
    return fig


def fig3a(ts):
    """CoCo's payoff vs time on the stationary ROI, one panel per swarm size, one band per k."""
    plt = _plt()
    d = ts[(ts["controller"] == "coco") & (ts["preset"] == "stationary")] if len(ts) else ts
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), layout="constrained", sharey=True)
    for ax, n in zip(axes, SWARM_SIZES):
        for k in HOP_LIMITS:
            sub = d[(d["n_uavs"] == n) & (d["hop_limit"] == k)] if len(d) else d
            if len(sub):
                _band(ax, sub, "mean_payoff", f"k = {k}", COLORS[k if k != 3 else 8])
        ax.set_title(f"n = {n} UAVs")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # a panel without runs has no legend
            ax.legend()
    axes[0].set_ylabel("average payoff $M_i$ (dBm)")
    fig.suptitle("Fig. 3a · payoff vs time, stationary ROI, mean ± std over trials")
    return fig


def fig4(root, specs):
    """CoCo's trajectories (seed 0, k = 3) from the run folders of ``specs`` under ``root``."""
    from cocogames.io.plots import plot_trajectory
    from cocogames.sim.result import load_run
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(15, 9.5), layout="constrained")
    for row, preset in enumerate(("stationary", "moving")):
        for col, n in enumerate(SWARM_SIZES):
            ax = axes[row, col]
            spec = next((s for s in specs
                         if s.experiment == Experiment("coco", preset) and s.n_uavs == n
                         and s.hop_limit == 3 and s.seed == 0), None)
            path = spec.path(root) if spec is not None else None
            if path is not None and path.is_dir() and check_run(path, spec.scenario) is None:
                plot_trajectory(load_run(path), ax=ax)
            else:
                ax.text(0.5, 0.5, "run missing", ha="center", transform=ax.transAxes)
    fig.suptitle("Fig. 4 · trajectories and final topology (seed 0, k = 3)")
    return fig


def _rss_panels(ts, panels, title, reference=False):
    """One panel per ``(Experiment, title)``: average UE RSS vs time at k = 3, one band per
    swarm size; with ``reference``, CoCo's mean on the same preset dashed."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 3.8),
                             layout="constrained", sharey=True, squeeze=False)
    for ax, (exp, name) in zip(axes[0], panels):
        for n in SWARM_SIZES:
            sub = _select(ts, exp, n, 3)
            if len(sub):
                _band(ax, sub, "avg_ue_rss_dbm", f"n = {n}", COLORS[n])
            if reference:  # CoCo on the same preset, for comparison
                ref = _select(ts, Experiment("coco", exp.preset), n, 3)
                if len(ref):
                    m = ref.groupby("t")["avg_ue_rss_dbm"].mean()
                    ax.plot(m.index, m.values, ls="--", lw=1.0, color=COLORS[n],
                            label=f"CoCo, n = {n}")
        ax.set_title(name)
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # a panel without runs has no legend
            ax.legend(loc="lower right", fontsize=7, ncol=2 if reference else 1)
    axes[0, 0].set_ylabel("average UE RSS (dBm)")
    fig.suptitle(title)
    return fig


def fig5(ts):
    """CoCo's average UE RSS vs time, stationary and moving."""
    return _rss_panels(ts, [(Experiment("coco", "stationary"), "CoCo · stationary"),
                            (Experiment("coco", "moving"), "CoCo · moving")],
                       "Fig. 5 · average UE RSS, mean ± std over trials")


def fig6(ts):
    """The baselines' average UE RSS vs time, with CoCo's means dashed."""
    return _rss_panels(ts, [(Experiment("disk", "stationary"), "disk · stationary"),
                            (Experiment("disk", "moving"), "disk · moving"),
                            (Experiment("adaptive", "stationary"), "adaptive · stationary")],
                       "Fig. 6 · baselines: average UE RSS, mean ± std over trials "
                       "(dashed: CoCo means)", reference=True)


def write_figures(root, figures, specs, ts, channel, trials, fig3b_cases=FIG3B_CASES
                  ) -> list[str]:
    """Draw each of ``figures`` to ``root/fig<f>.png``; returns the file names written.

    ``specs`` and ``ts`` are the planned runs and their per-stage table (Figs. 3a, 4-6);
    ``channel`` and ``trials`` drive Figs. 2a-2b; ``fig3b_cases`` the local-stage timings.
    """
    plt = _plt()
    made = []
    drawers = {
        "2a": lambda: fig2a(channel),
        "2b": lambda: fig2b(channel, trials),
        "3a": lambda: fig3a(ts),
        "3b": lambda: fig3b(fig3b_data(cases=fig3b_cases)),
        "4": lambda: fig4(root, specs),
        "5": lambda: fig5(ts),
        "6": lambda: fig6(ts),
    }
    for f in figures:
        fig = drawers[f]()
        name = f"fig{f}.png"
        save_figure(Path(root) / name, fig, dpi=110)
        plt.close(fig)
        made.append(name)
    return made


def markdown_report(summary: pd.DataFrame, claims, wall_s: float, figures=None) -> str:
    """The README's reproduction table and claims, as Markdown (or, when no run was needed,
    a line saying so)."""
    if summary.empty:
        asked = f" (asked for: {', '.join(figures)})" if figures else ""
        return (f"No simulation runs were needed{asked}: figures 3a, 4, 5 and 6 run "
                f"simulations, 2a, 2b and 3b do not.\n\nWall time: {wall_s:.0f} s.\n")
    lines = ["| n | scenario | CoCo (k=3) | disk | adaptive |", "|---|---|---|---|---|"]

    def cell(controller, preset, n):
        r = lookup(summary, Experiment(controller, preset), n, 3)
        if r is None:
            return "–"
        return f"{r['final_rss_mean_dbm']:.2f} ± {r['final_rss_std_db']:.2f}"

    for preset in ("stationary", "moving"):
        for n in SWARM_SIZES:
            lines.append(f"| {n} | {preset} | {cell('coco', preset, n)} | "
                         f"{cell('disk', preset, n)} | {cell('adaptive', preset, n)} |")
    lines += ["", "| claim | verdict | evidence |", "|---|---|---|"]
    lines += [f"| {c['claim']} | {c['verdict']} | {c['evidence']} |" for c in claims]
    lines += ["", f"Wall time: {wall_s:.0f} s."]
    return "\n".join(lines) + "\n"


def write_index(root, figure_files, summary: pd.DataFrame, claims, failures, wall_s,
                redone=()) -> None:
    """``index.html``: every figure, the summary table, the claims, the failed runs and the
    runs redone because their earlier output failed its checks."""
    rows = "".join(f"<tr><td>{html.escape(c['claim'])}</td><td>{html.escape(c['verdict'])}</td>"
                   f"<td>{html.escape(c['evidence'])}</td></tr>" for c in claims)
    figs = "".join(f'<figure><img src="{f}" alt="{f}"><figcaption>{f}</figcaption></figure>'
                   for f in figure_files)
    fail = "".join(f"<li>{html.escape(x)}</li>" for x in failures) or "<li>none</li>"
    redo = "".join(f"<li>{html.escape(x)}</li>" for x in redone) or "<li>none</li>"
    table = summary.to_html(index=False, float_format=lambda v: f"{v:.3f}", border=0) \
        if not summary.empty else "<p>no runs</p>"
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>cocogames · paper reproduction</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1400px}} img{{max-width:100%}}
table{{border-collapse:collapse;font-size:13px}}
td,th{{padding:3px 8px;border-bottom:1px solid #ddd}}
figure{{margin:1em 0}}</style></head><body>
<h1>CoCo Games · reproduction of Section V</h1>
<p>Wall time {wall_s:.0f} s. Failed runs:</p><ul>{fail}</ul>
<p>Runs redone (their earlier output failed its checks):</p><ul>{redo}</ul>
<h2>Claims</h2><table><tr><th>claim</th><th>verdict</th><th>evidence</th></tr>{rows}</table>
<h2>Figures</h2>{figs}
<h2>Summary (final values, mean and std over trials)</h2>{table}
</body></html>
"""
    write_text(Path(root) / "index.html", page)


